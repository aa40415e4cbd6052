// flashcov optimize: the gradient control law (sensors/README.md, "Saturation of the control law")
// or greedy selection from candidates.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/job_progress.h"
#include "apps/mpi.h"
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
    "                         [--outputs LIST] [--threads N] [--quiet]\n"
    "gradient (default): moves the sensors along dH/dq with the paper's control law "
    "(sensors/README.md, 'Saturation of the control law'):\n"
    "  K_x, K_phi, dt, speed limits, bounds and fixed components from `optimize:`; starts from\n"
    "  the scene's sensors or `optimize.random_init`. Writes trajectory.csv (one row per step,\n"
    "  the last always with fresh visibility), optimized.yaml (a complete scene with the final\n"
    "  poses), report.json and run.json of the final poses.\n"
    "greedy: picks candidate poses (`optimize.candidates` file or `optimize.candidate_grid`)\n"
    "  one at a time by the covered area (weighted by relevance) they add, until\n"
    "  `target_covered_fraction` of covered_weighted_fraction or `max_sensors`; writes\n"
    "  greedy.csv and greedy.png; with `refine: true` then runs the control law.\n"
    "With `visibility_refresh_steps: K` > 1 visibility is recast only every K steps (an\n"
    "approximation for city-scale runs); the final report is always exact.\n"
    "--outputs LIST (comma-separated; wins over the scene's output.files; default all) picks\n"
    "among report (report.json and run.json, always written), heatmap (before.png,\n"
    "after.png), trajectory (trajectory.csv, history.png, greedy.csv, greedy.png) and\n"
    "optimized_scene (optimized.yaml).";

// The outputs `optimize` writes (apps/README.md, "Choosing outputs").
const std::vector<std::string> kOptimizeOutputs = {"report", "heatmap", "trajectory",
                                                   "optimized_scene"};

// Where the stages put their files: the chosen outputs, the set, the time of each output.
struct Outputs {
  const OutputChoice& choice;
  OutputSet& set;
  OutputTimes& times;
  JobProgress& progress;
};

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
  std::string out = "count,covered_fraction,H,added,covered_weighted_fraction\n";
  for (const GreedyRow& r : g.rows)
    out += std::to_string(r.count) + "," + FormatNumber(r.covered_fraction) + "," +
           FormatNumber(r.H) + "," + std::to_string(r.added) + "," +
           FormatNumber(r.covered_weighted_fraction) + "\n";
  return out;
}

// The control law's step count, duration / dt, within kMaxSteps and the memory its
// trajectory (rows in memory and as CSV text) takes.
void CheckSteps(const std::string& scene_file, const Args& args, double duration, double dt,
                std::size_t sensors) {
  const std::string key = args.Has("--duration") ? "--duration" : "optimize.duration";
  const double steps = ControlSteps(duration, dt);
  char what[160];
  std::snprintf(what, sizeof what, "duration %.6g s with dt %.6g s is %.6g steps", duration, dt,
                steps);
  if (!(steps <= kMaxSteps))
    throw InputError(scene_file, key,
                     std::string(what) + ", more than the limit of " + FormatNumber(kMaxSteps));
  const double row_bytes = 64 + static_cast<double>(sensors) * 6 * (8 + 24);
  RequireMemory(scene_file, key, what, (steps + 1) * row_bytes);
}

// What a run starts from: the parsed scene with its starting sensors (the scene's or
// random_init's), the greedy candidates, the duration of the control law.
struct OptimizeInputs {
  std::string method, scene_file;
  std::filesystem::path out_dir;
  double duration = 0;
  Scene scene;
  std::vector<SensorSpec> candidates;
};

OptimizeInputs ReadInputs(const Args& args, const SessionOptions& so) {
  OptimizeInputs in;
  if (!args.Has("--out")) throw UsageError("flashcov optimize: --out DIR is required");
  in.method = args.Maybe("--method").value_or("gradient");
  if (in.method != "gradient" && in.method != "greedy")
    throw UsageError("flashcov optimize: --method expects gradient or greedy, got '" + in.method +
                     "'");
  in.out_dir = args.Get("--out");
  in.scene_file = args.One("scene file");
  in.scene = LoadScene(in.scene_file, so.load);
  const OptimizeOptions& opt = in.scene.optimize;
  in.duration = opt.duration;
  if (args.Has("--duration")) {
    in.duration = args.Number("--duration");
    if (in.duration < 0) throw UsageError("flashcov optimize: --duration must be >= 0");
  }
  // Where the sensors come from (apps/README.md: no sensors only with random_init or candidates).
  if (in.method == "greedy") {
    if (opt.candidates)
      in.candidates = LoadCandidates(*opt.candidates, in.scene);
    else if (opt.candidate_grid)
      in.candidates = GridCandidates(*opt.candidate_grid, in.scene);
    else
      throw InputError(in.scene_file, "optimize.candidates",
                       "greedy needs optimize.candidates or optimize.candidate_grid");
  } else if (opt.random_init) {
    in.scene.sensors = RandomInitialSensors(*opt.random_init, in.scene);
  }
  if (in.method == "gradient" && in.scene.sensors.empty())
    throw InputError(in.scene_file, "sensors",
                     "the scene has no sensors and no optimize.random_init");
  if (in.method == "gradient" || opt.refine)
    CheckSteps(in.scene_file, args, in.duration, opt.dt,
               std::max(in.scene.sensors.size(), in.candidates.size()));
  return in;
}

// The two configurations the outputs compare. before.png shows the starting configuration
// (the scene's or random_init's sensors; for greedy, its picks when they are refined, else
// the scene's own sensors, possibly none); after.png the final one with the paths.
struct Configurations {
  std::vector<SensorSpec> start, final_sensors, before_sensors;
  std::optional<Evaluation> before_ev, final_ev;
  std::vector<std::vector<Vec3>> paths;
};

// Greedy picks from the candidates: greedy.csv, and the picks as the start of a refinement.
void GreedyStage(const Args& args, const OptimizeInputs& in, const Evaluator& evaluator,
                 const Outputs& out, Configurations& c) {
  const OptimizeOptions& opt = in.scene.optimize;
  JobProgress& progress = out.progress;
  progress.Stage("greedy");
  const int max_sensors = opt.max_sensors.value_or(static_cast<int>(in.candidates.size()));
  const GreedyResult g = RunGreedy(
      evaluator, in.candidates, opt.target_covered_fraction, max_sensors, [&](int n, double f) {
        progress.Update(
            static_cast<double>(n) / max_sensors,
            std::to_string(n) + " sensors, covered " + std::to_string(100 * f).substr(0, 5) + "%");
      });
  if (out.choice.Wants("trajectory"))
    TimeOutput(out.times, "trajectory", [&] {
      out.set.Add("greedy.csv", GreedyCsv(g));
      // greedy.png: H and the covered weighted fraction against the number of sensors.
      std::vector<double> n, hs, cs;
      for (const GreedyRow& row : g.rows)
        n.push_back(row.count), hs.push_back(row.H), cs.push_back(row.covered_weighted_fraction);
      out.set.Add("greedy.png",
                  HistoryPng(n, hs, cs, in.scene.file.filename().string() + ": greedy placement",
                             "sensors picked",
                             in.scene.relevance.empty()
                                 ? "covered fraction (% of the area)"
                                 : "covered weighted fraction (% of the relevance-weighted area)"));
    });
  c.final_sensors.clear();
  for (int pick : g.picks) c.final_sensors.push_back(in.candidates[static_cast<std::size_t>(pick)]);
  if (!args.quiet() && MpiRank() == 0) {
    std::string line = "greedy: " + std::to_string(c.final_sensors.size()) + " sensors picked";
    if (!g.rows.empty()) {
      char buf[96];
      std::snprintf(buf, sizeof buf, ", covered %.2f%% (weighted %.2f%%), H = %.6g",
                    100 * g.rows.back().covered_fraction,
                    100 * g.rows.back().covered_weighted_fraction, g.rows.back().H);
      line += buf;
    }
    progress.Message(line, stdout);
  }
  c.start = c.final_sensors;
  if (opt.refine) c.before_sensors = c.start;
}

// The control law from c.start: trajectory.csv, history.png, the paths, the final poses.
void GradientStage(const Args& args, const OptimizeInputs& in, const Session& s,
                   const Evaluator& evaluator, const Outputs& out, Configurations& c) {
  const OptimizeOptions& opt = in.scene.optimize;
  GradientRunOptions go;
  go.duration = in.duration;
  go.visibility_refresh_steps = opt.visibility_refresh_steps;
  go.stop_window = opt.stop_window;
  go.stop_rel_tol = opt.stop_rel_tol;
  go.keep_initial_points = false;
  JobProgress& progress = out.progress;
  progress.Stage("optimize");
  go.progress = [&](double t, double total, double H) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "t = %.1f s, H = %.6g", t, H);
    progress.Update(total > 0 ? t / total : 1.0, buf);
  };
  GradientRunResult r = RunGradientOptimizer(evaluator, c.start, go);
  if (out.choice.Wants("trajectory"))
    TimeOutput(out.times, "trajectory", [&] {
      out.set.Add("trajectory.csv", TrajectoryCsv(r.trajectory, c.start.size()));
      std::vector<double> ts, hs, cs;
      for (const TrajectoryRow& row : r.trajectory) {
        ts.push_back(row.t), hs.push_back(row.H), cs.push_back(row.covered_fraction);
      }
      out.set.Add("history.png",
                  HistoryPng(ts, hs, cs, s.scene.file.filename().string() + ": optimization"));
    });
  // before.png's evaluation of the start is made again after the run where maps are wanted
  // (the same results): the run does not hold its per-point arrays meanwhile.
  c.before_ev.reset();
  c.paths.assign(c.start.size(), {});
  for (const TrajectoryRow& row : r.trajectory)
    for (std::size_t i = 0; i < row.poses.size(); ++i) c.paths[i].push_back(row.poses[i].position);
  c.final_sensors = r.final_sensors;
  c.final_ev = std::move(r.final_evaluation);  // its per-point arrays, not a copy
  // Under mpirun each rank's cache settles the pairs of its own blocks.
  const std::uint64_t confirmed = MpiSum(r.confirmed), certified = MpiSum(r.certified);
  if (!args.quiet() && MpiRank() == 0) {
    char buf[384];
    std::snprintf(
        buf, sizeof buf,
        "optimize: H %.6g -> %.6g (covered %.2f%% -> %.2f%%) in %zu steps%s, %llu rays "
        "(%llu more pairs found hidden by their last blocker, %llu more by its certificate); "
        "visibility cache %zu pairs, %.1f MiB",
        r.trajectory.front().H, r.trajectory.back().H, 100 * r.trajectory.front().covered_fraction,
        100 * r.trajectory.back().covered_fraction, r.trajectory.size() - 1,
        r.stopped_early ? " (stopped early)" : "", static_cast<unsigned long long>(r.rays_cast),
        static_cast<unsigned long long>(confirmed), static_cast<unsigned long long>(certified),
        r.cache_pairs, static_cast<double>(r.cache_bytes) / (1 << 20));
    progress.Message(buf, stdout);
  }
}

// before.png / after.png: heatmaps of the two configurations, the paths drawn on after.png. A
// world held in parts (`share`): every rank takes part, rank 0 draws (the others stage empty
// files, never committed).
void WriteMaps(const Session& s, const Configurations& c, const MpiShare* share, OutputSet& out) {
  std::optional<MpiMapPeers> peers;
  if (share) peers.emplace(*share);
  const MapPeers* p = peers ? &*peers : nullptr;
  const MapHits hits = ComputeMapHits(s.world, *s.rays, ComputeHeatmapLayout(s.scene, s.world), p);
  HeatmapRequest before(s.scene, s.world, *s.rays, c.before_sensors, *c.before_ev);
  before.field = s.scene.heatmap.field;
  before.title = s.scene.file.filename().string() + " before";
  before.hits = &hits;
  before.peers = p;
  out.Add("before.png", RenderHeatmapPng(before));
  HeatmapRequest after(s.scene, s.world, *s.rays, c.final_sensors, *c.final_ev);
  after.field = s.scene.heatmap.field;
  after.title = s.scene.file.filename().string() + " after";
  after.hits = &hits;
  after.peers = p;
  if (!c.paths.empty()) after.paths = &c.paths;
  out.Add("after.png", RenderHeatmapPng(after));
}

// Under mpirun, boxes (local frame) that hold every ray origin the optimizer's sensors can
// take: a sensor moves at most max_linear_speed × duration (eq. 35: w saturated by norm), its
// emitter lies |baseline| from its position whatever its rotation, and the bounds' clamp keeps
// it in the bounds box; greedy's candidates are where they are (and move as refined).
std::vector<Box> OriginReach(const OptimizeInputs& in, const World& world) {
  const OptimizeOptions& opt = in.scene.optimize;
  const bool moves = in.method == "gradient" || opt.refine;
  const ControlLaw law = ControlLawFrom(opt);
  // A step more than the duration: the step count is rounded (ControlSteps).
  const double travel = moves ? law.max_linear_speed * (in.duration + law.dt) : 0.0;
  double widest = 0;  // the longest baseline of any model (opt.bounds holds any sensor)
  for (const SensorModel& m : in.scene.models) widest = std::max(widest, m.emitter_baseline.norm());
  std::vector<Box> boxes;
  const auto grown = [&](const Box& b, double r) {
    return Box{world.ToLocal(b.min).array() - r, world.ToLocal(b.max).array() + r};
  };
  const auto add = [&](const std::vector<SensorSpec>& sensors) {
    for (const SensorSpec& sp : sensors) {
      const double baseline =
          in.scene.models[static_cast<std::size_t>(sp.model_index)].emitter_baseline.norm();
      const Vec3 p = world.ToLocal(sp.pose.position);
      boxes.push_back({p.array() - (travel + baseline), p.array() + (travel + baseline)});
      if (moves && sp.bounds) boxes.push_back(grown(*sp.bounds, baseline));
    }
  };
  add(in.scene.sensors);
  if (in.method == "greedy") add(in.candidates);
  if (moves && opt.bounds) boxes.push_back(grown(*opt.bounds, widest));
  return boxes;
}

// The files of the chosen outputs, in the order they are written (run.json last). A greedy
// refinement's trajectory.csv and history.png are listed although a greedy run that picks no
// sensor has nothing to refine and writes neither.
std::vector<std::string> OptimizeFileNames(const OutputChoice& choice, const OptimizeInputs& in) {
  std::vector<std::string> names;
  if (choice.Wants("trajectory")) {
    if (in.method == "greedy") names.insert(names.end(), {"greedy.csv", "greedy.png"});
    if (in.method == "gradient" || in.scene.optimize.refine)
      names.insert(names.end(), {"trajectory.csv", "history.png"});
  }
  if (choice.Wants("heatmap")) names.insert(names.end(), {"before.png", "after.png"});
  if (choice.Wants("optimized_scene")) names.emplace_back("optimized.yaml");
  names.insert(names.end(), {"report.json", "run.json"});
  return names;
}

}  // namespace

int Optimize(int argc, char** argv) {
  Args args("optimize", argc, argv, {"--out", "--duration", "--method", "--outputs"}, {});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  SessionOptions so;
  so.threads = args.threads();
  so.load.allow_no_sensors = true;
  ThreadLimit limit(args.threads());
  const OptimizeInputs in = ReadInputs(args, so);
  const OptimizeOptions& opt = in.scene.optimize;
  const OutputChoice choice = ChooseOutputs(args, in.scene, kOptimizeOutputs);
  const bool maps = choice.Wants("heatmap");

  // Every output path is checked, and the folder locked, before any work. Under mpirun every
  // rank runs the whole optimizer on its share of each evaluation (apps/mpi.h); rank 0 writes
  // the outputs, the others stage theirs in a folder of their own that is never committed.
  const bool root = MpiRank() == 0;
  std::optional<OutputPlan> plan;
  std::optional<OutputSet> set_holder;
  MpiStep([&] {
    const std::filesystem::path dir =
        root
            ? in.out_dir
            : std::filesystem::temp_directory_path() /
                  ("flashcov-rank-" + std::to_string(MpiRank()) + "-" + std::to_string(::getpid()));
    plan.emplace(PlanOutputs("optimize", dir, in.scene));
    plan->names = OptimizeFileNames(choice, in);
    CheckOutputPlan(*plan);
    set_holder.emplace(*plan);
  });
  OutputSet& set = *set_holder;
  RunTimings timings;
  JobProgress progress(args.quiet() || !root);
  const Outputs out{choice, set, timings.outputs, progress};
  SetStep("loading the meshes and building the BVH");
  progress.Stage("load");
  so.on_stage = [&](const char* stage) { progress.Stage(stage); };
  std::unique_ptr<Session> s;
  std::unique_ptr<MpiShare> share;
  // Under mpirun, the optimizer holds each rank's part of the world, its halo reaching every ray
  // origin its sensors and candidates can take (MpiChoosePart).
  const bool parts = MpiActive();
  const auto say = [&](const std::string& line) {
    if (root) progress.Message(line);
  };
  MpiStep([&] {
    SessionOptions opened = so;
    if (parts) {
      share = std::make_unique<MpiShare>();
      opened.part =
          MpiChoosePart(*share, [&](const World& whole) { return OriginReach(in, whole); });
      opened.part_share = 1.0;  // the halo of moving sensors may hold much of the world
      s = OpenSession(in.scene, opened);
      s->parts = share.get();
      MpiPartHeld(*s, *share);
      const SetupCombine combine = MpiSetupCombine();
      ReportSetup(*s, args.quiet(), say, &combine);
      return;
    }
    s = OpenSession(in.scene, opened);
    ReportSetup(*s, args.quiet(), say);
  });
  const Evaluator evaluator = s->MakeEvaluator();
  SetStep("optimizing");
  if (maps) (void)ComputeHeatmapLayout(s->scene, s->world);  // a too-large map fails first

  Configurations c;
  c.start = c.final_sensors = c.before_sensors = s->scene.sensors;
  auto t0 = std::chrono::steady_clock::now();
  if (in.method == "greedy") GreedyStage(args, in, evaluator, out, c);
  if (in.method == "gradient" || (opt.refine && !c.final_sensors.empty()))
    GradientStage(args, in, *s, evaluator, out, c);
  EvaluateOptions eo;
  eo.occlusion = s->scene.app.occlusion_enabled;  // as evaluate (and the optimizers) do
  progress.Stage("evaluation");
  if (!c.final_ev) c.final_ev = evaluator.Evaluate(PlaceSensors(c.final_sensors, s->world), eo);
  if (maps && !c.before_ev)
    c.before_ev = evaluator.Evaluate(PlaceSensors(c.before_sensors, s->world), eo);
  timings.load = s->load_s, timings.bvh = s->bvh_s, timings.evaluate = SecondsSince(t0);

  SetStep("writing the outputs");
  t0 = std::chrono::steady_clock::now();
  if (maps) {
    progress.Stage("before and after maps");
    // An agreement after: a rank that fails writing a map stops the others at their next step.
    MpiStep([&] {
      TimeOutput(timings.outputs, "heatmap", [&] { WriteMaps(*s, c, share.get(), set); });
    });
    timings.images = SecondsSince(t0);
  }
  Scene final_scene = s->scene;
  final_scene.sensors = c.final_sensors;
  if (choice.Wants("optimized_scene"))
    TimeOutput(timings.outputs, "optimized_scene", [&] {
      set.Add("optimized.yaml", SceneYaml(final_scene, c.final_sensors, in.out_dir));
    });
  progress.Stage("report");
  TimeOutput(timings.outputs, "report", [&] {
    set.Add("report.json", ReportJson(final_scene, s->world, c.final_sensors, *c.final_ev, {}));
  });
  timings.write = SecondsSince(t0);
  if (share) timings.mpi = share->Json();
  progress.Stage("commit");
  set.Add("run.json", RunJson(args, in.scene_file, final_scene, timings));
  if (root) set.Commit(FileSha256(in.scene_file));
  progress.Finish();
  progress.PrintSummary();
  if (!args.quiet() && root)
    std::printf("final: H = %.6g, covered %.2f%% with %zu sensors\noutputs in %s\n", c.final_ev->H,
                100 * c.final_ev->covered_fraction, c.final_sensors.size(),
                std::filesystem::absolute(in.out_dir).c_str());
  return 0;
}

}  // namespace flashcov::cli
