// flashcov optimize: the gradient control law (sensors/README.md, "Saturation of the control law")
// or greedy selection from candidates.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/run_info.h"
#include "engine/base/atomic_file.h"
#include "engine/base/json.h"
#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/images/heatmap.h"
#include "engine/images/plots.h"
#include "engine/optimize/optimizer.h"
#include "engine/output/output.h"
#include "sensors/error.h"

namespace flashcov::cli {

namespace {

constexpr const char* kHelp =
    "usage: flashcov optimize SCENE.yaml --out DIR [--duration S] [--method gradient|greedy]\n"
    "                         [--threads N] [--quiet]\n"
    "gradient (default): moves the sensors along dH/dq with the paper's control law "
    "(sensors/README.md, 'Saturation of the control law'):\n"
    "  K_x, K_phi, dt, speed limits, bounds and fixed components from `optimize:`; starts from\n"
    "  the scene's sensors or `optimize.random_init`. Writes trajectory.csv (one row per step,\n"
    "  the last always with fresh visibility), optimized.yaml (a complete scene with the final\n"
    "  poses), report.json and run.json of the final poses.\n"
    "greedy: picks candidate poses (`optimize.candidates` file or `optimize.candidate_grid`)\n"
    "  one at a time by the covered area they add, until `target_covered_fraction` or\n"
    "  `max_sensors`; writes greedy.csv; with `refine: true` then runs the control law.\n"
    "With `visibility_refresh_steps: K` > 1 visibility is recast only every K steps (an\n"
    "approximation for city-scale runs); the final report is always exact.";

std::string TrajectoryCsv(const std::vector<TrajectoryRow>& rows, std::size_t n_sensors) {
  std::string out = "t,H,H_normalized,covered_fraction";
  for (std::size_t i = 0; i < n_sensors; ++i)
    for (const char* c : kPoseComponentNames) out += std::string(",") + c + "_" + std::to_string(i);
  out += '\n';
  for (const TrajectoryRow& r : rows) {
    out += FormatNumber(r.t) + "," + FormatNumber(r.H) + "," + FormatNumber(r.H_normalized) + "," +
           FormatNumber(r.covered_fraction);
    for (const Pose& p : r.poses) {
      for (int k = 0; k < 3; ++k) out += "," + FormatNumber(p.position[k]);
      for (int k = 0; k < 3; ++k) out += "," + FormatNumber(p.euler[k]);
    }
    out += '\n';
  }
  return out;
}

std::string GreedyCsv(const GreedyResult& g) {
  std::string out = "count,covered_fraction,H,added\n";
  for (const GreedyRow& r : g.rows)
    out += std::to_string(r.count) + "," + FormatNumber(r.covered_fraction) + "," +
           FormatNumber(r.H) + "," + std::to_string(r.added) + "\n";
  return out;
}

// The control law's step count, duration / dt, within kMaxSteps and the memory its
// trajectory (rows in memory and as CSV text) takes.
void CheckSteps(const std::string& scene_file, const Args& args, double duration, double dt,
                std::size_t sensors) {
  const std::string key = args.Has("--duration") ? "--duration" : "optimize.duration";
  const double steps = std::floor(duration / dt + 1e-9);
  char what[160];
  std::snprintf(what, sizeof what, "duration %.6g s with dt %.6g s is %.6g steps", duration, dt,
                steps);
  if (!(steps <= kMaxSteps))
    throw InputError(scene_file, key,
                     std::string(what) + ", more than the limit of " + FormatNumber(kMaxSteps));
  const double row_bytes = 64 + static_cast<double>(sensors) * 6 * (8 + 24);
  RequireMemory(scene_file, key, what, (steps + 1) * row_bytes);
}

}  // namespace

int Optimize(int argc, char** argv) {
  Args args("optimize", argc, argv, {"--out", "--duration", "--method"}, {});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  if (!args.Has("--out")) throw UsageError("flashcov optimize: --out DIR is required");
  const std::string method = args.Maybe("--method").value_or("gradient");
  if (method != "gradient" && method != "greedy")
    throw UsageError("flashcov optimize: --method expects gradient or greedy, got '" + method +
                     "'");
  const std::filesystem::path out_dir = args.Get("--out");
  const std::string scene_file = args.One("scene file");
  ThreadLimit limit(args.threads());

  SessionOptions so;
  so.threads = args.threads();
  so.load.allow_no_sensors = true;
  Scene scene = LoadScene(scene_file, so.load);
  const OptimizeOptions& opt = scene.optimize;
  double duration = opt.duration;
  if (args.Has("--duration")) {
    duration = args.Number("--duration");
    if (duration < 0) throw UsageError("flashcov optimize: --duration must be >= 0");
  }
  // Where the sensors come from (apps/README.md: no sensors only with random_init or candidates).
  std::vector<SensorSpec> candidates;
  if (method == "greedy") {
    if (opt.candidates)
      candidates = LoadCandidates(*opt.candidates, scene);
    else if (opt.candidate_grid)
      candidates = GridCandidates(*opt.candidate_grid, scene);
    else
      throw InputError(scene_file, "optimize.candidates",
                       "greedy needs optimize.candidates or optimize.candidate_grid");
    if (candidates.size() >= 65535)
      throw InputError(scene_file, "optimize.candidates", "more than 65534 candidates");
  } else if (opt.random_init) {
    scene.sensors = RandomInitialSensors(*opt.random_init, scene);
  }
  if (method == "gradient" && scene.sensors.empty())
    throw InputError(scene_file, "sensors", "the scene has no sensors and no optimize.random_init");
  if (method == "gradient" || opt.refine)
    CheckSteps(scene_file, args, duration, opt.dt,
               std::max(scene.sensors.size(), candidates.size()));

  // Every output path is checked, and the folder locked, before any work.
  OutputPlan plan = PlanOutputs("optimize", out_dir, scene);
  plan.names = {"greedy.csv", "trajectory.csv", "history.png", "before.png",
                "after.png",  "optimized.yaml", "report.json", "run.json"};
  CheckOutputPlan(plan);
  OutputSet out(plan);
  SetStep("loading the meshes and building the BVH");
  auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<Session> s = OpenSession(scene, so);
  for (const auto& w : s->world.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const Evaluator evaluator = s->MakeEvaluator();
  SetStep("optimizing");

  (void)ComputeHeatmapLayout(s->scene, s->world);  // a too-large map fails before the work
  std::vector<SensorSpec> start = s->scene.sensors;
  std::vector<SensorSpec> final_sensors = start;
  Evaluation final_ev;
  bool have_final = false;
  // before.png shows the starting configuration (the scene's or random_init's sensors; for
  // greedy, its picks when they are refined, else the scene's own sensors, possibly none).
  std::vector<SensorSpec> before_sensors = start;
  std::optional<Evaluation> before_ev;
  std::vector<std::vector<Vec3>> paths;
  t0 = std::chrono::steady_clock::now();

  if (method == "greedy") {
    Progress progress("greedy", args.quiet());
    const int max_sensors = opt.max_sensors.value_or(static_cast<int>(candidates.size()));
    const GreedyResult g = RunGreedy(
        evaluator, candidates, opt.target_covered_fraction, max_sensors, [&](int n, double f) {
          progress.Update(static_cast<double>(n) / max_sensors,
                          std::to_string(n) + " sensors, covered " +
                              std::to_string(100 * f).substr(0, 5) + "%");
        });
    progress.Done();
    out.Add("greedy.csv", GreedyCsv(g));
    final_sensors.clear();
    for (int c : g.picks) final_sensors.push_back(candidates[static_cast<std::size_t>(c)]);
    if (!args.quiet()) {
      std::printf("greedy: %zu sensors picked", final_sensors.size());
      if (!g.rows.empty())
        std::printf(", covered %.2f%%, H = %.6g", 100 * g.rows.back().covered_fraction,
                    g.rows.back().H);
      std::printf("\n");
    }
    start = final_sensors;
    if (opt.refine) before_sensors = start;
  }

  if (method == "gradient" || (opt.refine && !final_sensors.empty())) {
    GradientRunOptions go;
    go.duration = duration;
    go.visibility_refresh_steps = opt.visibility_refresh_steps;
    go.stop_window = opt.stop_window;
    go.stop_rel_tol = opt.stop_rel_tol;
    Progress progress("optimize", args.quiet());
    go.progress = [&](double t, double total, double H) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "t = %.1f s, H = %.6g", t, H);
      progress.Update(total > 0 ? t / total : 1.0, buf);
    };
    const GradientRunResult r = RunGradientOptimizer(evaluator, start, go);
    progress.Done();
    out.Add("trajectory.csv", TrajectoryCsv(r.trajectory, start.size()));
    std::vector<double> ts, hs, cs;
    for (const TrajectoryRow& row : r.trajectory) {
      ts.push_back(row.t), hs.push_back(row.H), cs.push_back(row.covered_fraction);
    }
    out.Add("history.png",
            HistoryPng(ts, hs, cs, s->scene.file.filename().string() + ": optimization"));
    before_ev = r.initial_evaluation;
    paths.assign(start.size(), {});
    for (const TrajectoryRow& row : r.trajectory)
      for (std::size_t i = 0; i < row.poses.size(); ++i) paths[i].push_back(row.poses[i].position);
    final_sensors = r.final_sensors;
    final_ev = r.final_evaluation;
    have_final = true;
    if (!args.quiet())
      std::printf(
          "optimize: H %.6g -> %.6g (covered %.2f%% -> %.2f%%) in %zu steps%s, %llu rays "
          "(%llu more pairs found hidden by their last blocker, %llu more by its "
          "certificate)\n",
          r.trajectory.front().H, r.trajectory.back().H,
          100 * r.trajectory.front().covered_fraction, 100 * r.trajectory.back().covered_fraction,
          r.trajectory.size() - 1, r.stopped_early ? " (stopped early)" : "",
          static_cast<unsigned long long>(r.rays_cast),
          static_cast<unsigned long long>(r.confirmed),
          static_cast<unsigned long long>(r.certified));
  }
  EvaluateOptions eo;
  eo.occlusion = s->scene.app.occlusion_enabled;  // as evaluate (and the optimizers) do
  if (!have_final) final_ev = evaluator.Evaluate(PlaceSensors(final_sensors, s->world), eo);
  if (!before_ev) before_ev = evaluator.Evaluate(PlaceSensors(before_sensors, s->world), eo);
  const double optimize_s = SecondsSince(t0);

  SetStep("writing the outputs");
  // before.png / after.png: heatmaps of the two configurations, the paths drawn on after.png.
  const MapHits hits = ComputeMapHits(s->scene, s->world, *s->rays);
  {
    HeatmapRequest before(s->scene, s->world, *s->rays, before_sensors, *before_ev);
    before.field = s->scene.heatmap.field;
    before.title = s->scene.file.filename().string() + " before";
    before.hits = &hits;
    out.Add("before.png", RenderHeatmapPng(before));
    HeatmapRequest after(s->scene, s->world, *s->rays, final_sensors, final_ev);
    after.field = s->scene.heatmap.field;
    after.title = s->scene.file.filename().string() + " after";
    after.hits = &hits;
    if (!paths.empty()) after.paths = &paths;
    out.Add("after.png", RenderHeatmapPng(after));
  }

  Scene final_scene = s->scene;
  final_scene.sensors = final_sensors;
  t0 = std::chrono::steady_clock::now();
  out.Add("optimized.yaml", SceneYaml(final_scene, final_sensors, out_dir));
  out.Add("report.json", ReportJson(final_scene, s->world, final_sensors, final_ev, {}));
  RunTimings timings{s->load_s, s->bvh_s, optimize_s, 0, 0};
  timings.write = SecondsSince(t0);
  out.Add("run.json", RunJson(args, scene_file, final_scene, timings));
  out.Commit(FileSha256(scene_file));
  if (!args.quiet())
    std::printf("final: H = %.6g, covered %.2f%% with %zu sensors\noutputs in %s\n", final_ev.H,
                100 * final_ev.covered_fraction, final_sensors.size(),
                std::filesystem::absolute(out_dir).c_str());
  return 0;
}

}  // namespace flashcov::cli
