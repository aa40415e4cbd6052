// flashcov evaluate.
#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/evaluate_job.h"
#include "apps/mpi.h"
#include "engine/base/parallel.h"
#include "engine/world/scene.h"

namespace flashcov::cli {

namespace {

constexpr const char* kHelp =
    "usage: flashcov evaluate SCENE.yaml --out DIR [--gradient] [--per-point FILE.csv]\n"
    "                         [--no-occlusion] [--heatmap-field F] [--outputs LIST]\n"
    "                         [--threads N] [--quiet]\n"
    "Coverage of the scene's sensors (engine/README.md). Writes DIR/report.json (results, "
    "identical\n"
    "for any thread count), DIR/run.json (timings, version, the resolved scene) and\n"
    "DIR/coverage.ply (task-point triangles coloured by coverage), DIR/sensors.ply (each\n"
    "sensor's sensing region D_E as a closed mesh), DIR/heatmap.png (top view coloured by the\n"
    "field of output.heatmap.field or --heatmap-field: overview (the default: covered, and\n"
    "why not elsewhere), coverage, covered, k, sensor or reason)\n"
    "and DIR/sensor_<i>.png (what sensor i covers); --per-point writes one CSV row per task\n"
    "point; --gradient adds dH/dq of each sensor to report.json. --outputs LIST (comma-\n"
    "separated; wins over the scene's output.files; default all) picks among report\n"
    "(report.json and run.json, always written), heatmap, sensor_maps, geo (with scene.crs:\n"
    "DIR/heatmap.tif, DIR/heatmap.pgw, DIR/sensors.geojson), coverage_ply and sensors_ply.\n"
    "Nothing is written when any step fails: the folder keeps its old set\n"
    "(README, \"Outputs\").";

}  // namespace

int Evaluate(int argc, char** argv) {
  Args args("evaluate", argc, argv, {"--out", "--per-point", "--heatmap-field", "--outputs"},
            {"--gradient", "--no-occlusion"});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  if (!args.Has("--out")) throw UsageError("flashcov evaluate: --out DIR is required");
  EvaluateJob job;
  job.out_dir = args.Get("--out");
  job.scene_file = args.One("scene file");
  ThreadLimit limit(args.threads());

  Scene scene = LoadScene(job.scene_file);
  if (args.Has("--heatmap-field")) {
    const std::string f = args.Get("--heatmap-field");
    const std::optional<HeatmapField> field = HeatmapFieldFromName(f);
    if (!field)
      throw UsageError(
          "flashcov evaluate: --heatmap-field expects overview, coverage, covered, k, sensor or "
          "reason");
    scene.heatmap.field = *field;
  }
  job.outputs = ChooseOutputs(args, scene, kEvaluateOutputs);
  if (args.Has("--per-point")) job.per_point = std::filesystem::absolute(args.Get("--per-point"));
  job.gradient = args.Has("--gradient");
  job.occlusion = !args.Has("--no-occlusion");
  job.quiet = args.quiet();
  const EvaluateSummary r = RunEvaluateJob(args, job, std::move(scene));

  if (!args.quiet() && MpiRank() == 0) {
    const RunTimings& t = r.timings;
    std::printf(
        "H = %.6g (H_normalized %.4f) over %zu task points, %.6g m²; covered %.2f%% of the area "
        "(%.6g m²) by %zu sensors; %llu rays cast in %.3f s (load %.3f s, BVH %.3f s, images "
        "%.3f s).\n"
        "outputs in %s\n",
        r.H, r.H_normalized, r.task_points, r.total_area, 100 * r.covered_fraction, r.covered_area,
        r.sensors, static_cast<unsigned long long>(r.rays_cast), t.evaluate, t.load, t.bvh,
        t.images, std::filesystem::absolute(job.out_dir).c_str());
  }
  return 0;
}

}  // namespace flashcov::cli
