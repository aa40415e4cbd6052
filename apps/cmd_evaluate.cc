// flashcov evaluate.
#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/run_info.h"
#include "engine/base/atomic_file.h"
#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/images/heatmap.h"
#include "engine/output/output.h"
#include "engine/output/sensor_mesh.h"
#include "sensors/error.h"

namespace flashcov::cli {

namespace {

constexpr const char* kHelp =
    "usage: flashcov evaluate SCENE.yaml --out DIR [--gradient] [--per-point FILE.csv]\n"
    "                         [--no-occlusion] [--heatmap-field F] [--threads N] [--quiet]\n"
    "Coverage of the scene's sensors (engine/README.md). Writes DIR/report.json (results, "
    "identical\n"
    "for any thread count), DIR/run.json (timings, version, the resolved scene) and\n"
    "DIR/coverage.ply (task-point triangles coloured by coverage), DIR/sensors.ply (each\n"
    "sensor's sensing region D_E as a closed mesh), DIR/heatmap.png (top view coloured by the\n"
    "field of output.heatmap.field or --heatmap-field: coverage, covered, k, sensor or reason)\n"
    "and DIR/sensor_<i>.png (what sensor i covers); --per-point writes one CSV row per task\n"
    "point; --gradient adds dH/dq of each sensor to report.json. Nothing is written when any\n"
    "step fails: the folder keeps its old set (README, \"Outputs\").";

}  // namespace

int Evaluate(int argc, char** argv) {
  Args args("evaluate", argc, argv, {"--out", "--per-point", "--heatmap-field"},
            {"--gradient", "--no-occlusion"});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  if (!args.Has("--out")) throw UsageError("flashcov evaluate: --out DIR is required");
  const std::filesystem::path out_dir = args.Get("--out");
  const std::string scene_file = args.One("scene file");
  ThreadLimit limit(args.threads());

  SessionOptions so;
  so.threads = args.threads();
  // The images cast first-hit rays, so the BVH is built even with --no-occlusion (which only
  // sets V = 1 in the evaluation below).
  so.need_rays = true;
  Scene scene = LoadScene(scene_file, so.load);
  if (args.Has("--heatmap-field")) {
    const std::string f = args.Get("--heatmap-field");
    const std::optional<HeatmapField> field = HeatmapFieldFromName(f);
    if (!field)
      throw UsageError(
          "flashcov evaluate: --heatmap-field expects coverage, covered, k, sensor or reason");
    scene.heatmap.field = *field;
  }
  // Every output path is checked, and the folder locked, before any work.
  OutputPlan plan = PlanOutputs("evaluate", out_dir, scene);
  plan.names = {"report.json", "coverage.ply", "sensors.ply", "heatmap.png"};
  for (std::size_t i = 0; i < scene.sensors.size(); ++i)
    plan.names.push_back("sensor_" + std::to_string(i) + ".png");
  plan.names.push_back("run.json");
  if (args.Has("--per-point"))
    plan.external.push_back(std::filesystem::absolute(args.Get("--per-point")));
  CheckOutputPlan(plan);
  OutputSet out(plan);
  SetStep("loading the meshes and building the BVH");
  std::unique_ptr<Session> s = OpenSession(std::move(scene), so);
  for (const auto& w : s->world.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  // A too-large map is an input error before any work (not an out-of-memory at the end).
  (void)ComputeHeatmapLayout(s->scene, s->world);

  const Evaluator evaluator = s->MakeEvaluator();
  const std::vector<PlacedSensor> placed = PlaceSensors(s->scene.sensors, s->world);
  EvaluateOptions eo;
  eo.occlusion = s->scene.app.occlusion_enabled && !args.Has("--no-occlusion");
  Progress progress("evaluate", args.quiet());
  eo.progress = [&](double f) { progress.Update(f); };
  SetStep("evaluating");
  auto t0 = std::chrono::steady_clock::now();
  const Evaluation ev = evaluator.Evaluate(placed, eo);
  const double evaluate_s = SecondsSince(t0);
  progress.Done();

  std::vector<Vec6> gradient;
  double gradient_s = 0;
  if (args.Has("--gradient")) {
    t0 = std::chrono::steady_clock::now();
    gradient = evaluator.Gradient(placed, ev.points);
    gradient_s = SecondsSince(t0);
  }

  SetStep("writing the outputs");
  t0 = std::chrono::steady_clock::now();
  out.Add("report.json", ReportJson(s->scene, s->world, s->scene.sensors, ev, gradient));
  out.AddStreamed("coverage.ply", [&](const OutputSet::Sink& sink) {
    CoveragePly(s->world, ev, sink, {.shared_vertices = s->scene.coverage_ply_shared_vertices});
  });
  out.AddStreamed("sensors.ply", [&](const OutputSet::Sink& sink) {
    SensorsPly(s->scene, s->scene.sensors, sink);
  });
  // Maps: one set of first hits for all of them.
  const auto t_images = std::chrono::steady_clock::now();
  const MapHits hits = ComputeMapHits(s->scene, s->world, *s->rays);
  HeatmapRequest request(s->scene, s->world, *s->rays, s->scene.sensors, ev);
  request.field = s->scene.heatmap.field;
  request.title = std::filesystem::path(scene_file).filename().string();
  request.hits = &hits;
  out.Add("heatmap.png", RenderHeatmapPng(request));
  // The per-sensor maps side by side (a map's PNG encoding is serial), a batch of a few per
  // thread at a time, added in order: the same bytes for any thread count, and the memory of
  // a batch whatever the sensor count. Isolated: a thread waiting inside one map's parallel
  // loops takes no other map, so at most one map per thread is being drawn.
  const std::size_t n_maps = s->scene.sensors.size();
  const std::size_t batch =
      4 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  std::vector<std::string> sensor_png(std::min(batch, n_maps));
  for (std::size_t first = 0; first < n_maps; first += batch) {
    const std::size_t count = std::min(batch, n_maps - first);
    ParallelForBlocks(count, [&](std::size_t b) {
      HeatmapRequest one = request;
      one.only_sensor = static_cast<int>(first + b);
      tbb::this_task_arena::isolate([&] { sensor_png[b] = RenderHeatmapPng(one); });
    });
    for (std::size_t b = 0; b < count; ++b) {
      out.Add("sensor_" + std::to_string(first + b) + ".png", sensor_png[b]);
      std::string().swap(sensor_png[b]);
    }
  }
  const double images_s = SecondsSince(t_images);
  if (args.Has("--per-point"))
    out.AddStreamed(plan.external[0], [&](const OutputSet::Sink& sink) {
      PerPointCsv(s->scene, s->world, placed, ev, sink);
    });
  RunTimings timings{s->load_s, s->bvh_s, evaluate_s, gradient_s, SecondsSince(t0), images_s};
  out.Add("run.json", RunJson(args, scene_file, s->scene, timings));
  out.Commit(FileSha256(scene_file));

  if (!args.quiet()) {
    std::printf(
        "H = %.6g (H_normalized %.4f) over %zu task points, %.6g m²; covered %.2f%% of the area "
        "(%.6g m²) by %zu sensors; %llu rays cast in %.3f s (load %.3f s, BVH %.3f s, images "
        "%.3f s).\n"
        "outputs in %s\n",
        ev.H, ev.H_normalized, s->world.points.size(), ev.total_area, 100 * ev.covered_fraction,
        ev.covered_area, s->scene.sensors.size(), static_cast<unsigned long long>(ev.rays_cast),
        evaluate_s, s->load_s, s->bvh_s, images_s, std::filesystem::absolute(out_dir).c_str());
  }
  return 0;
}

}  // namespace flashcov::cli
