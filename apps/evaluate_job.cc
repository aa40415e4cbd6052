#include "apps/evaluate_job.h"

#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>

#include "engine/base/atomic_file.h"
#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/images/heatmap.h"
#include "engine/output/output.h"
#include "engine/output/sensor_mesh.h"

namespace flashcov::cli {

namespace {

using Clock = std::chrono::steady_clock;

bool DrawsMaps(const OutputChoice& outputs) {
  return outputs.Wants("heatmap") || outputs.Wants("sensor_maps");
}

// The evaluation of the scene's sensors, and dH/dq with --gradient.
struct Evaluated {
  std::vector<PlacedSensor> placed;
  Evaluation ev;
  std::vector<Vec6> gradient;
  double evaluate_s = 0, gradient_s = 0;
};

Evaluated EvaluateStage(const Session& s, const EvaluateJob& job) {
  Evaluated e;
  const Evaluator evaluator = s.MakeEvaluator();
  e.placed = PlaceSensors(s.scene.sensors, s.world);
  EvaluateOptions eo;
  eo.occlusion = s.scene.app.occlusion_enabled && job.occlusion;
  Progress progress("evaluate", job.quiet);
  eo.progress = [&](double f) { progress.Update(f); };
  SetStep("evaluating");
  auto t0 = Clock::now();
  e.ev = evaluator.Evaluate(e.placed, eo);
  e.evaluate_s = SecondsSince(t0);
  progress.Done();
  if (job.gradient) {
    t0 = Clock::now();
    e.gradient = evaluator.Gradient(e.placed, e.ev.points);
    e.gradient_s = SecondsSince(t0);
  }
  return e;
}

// The per-sensor maps side by side (a map's PNG encoding is serial), a batch of a few per
// thread at a time, added in order: the same bytes for any thread count, and the memory of a
// batch whatever the sensor count. Isolated: a thread waiting inside one map's parallel loops
// takes no other map, so at most one map per thread is being drawn.
void AddSensorMaps(const HeatmapRequest& request, std::size_t n_maps, OutputSet& out) {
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
}

// heatmap.png and sensor_<i>.png from one set of first hits, whose time counts in the first
// map written. Returns the seconds of all the maps.
double AddMaps(const Session& s, const Evaluation& ev, const EvaluateJob& job, OutputSet& out,
               OutputTimes& times) {
  const auto t0 = Clock::now();
  std::unique_ptr<MapHits> hits;
  TimeOutput(times, job.outputs.Wants("heatmap") ? "heatmap" : "sensor_maps",
             [&] { hits = std::make_unique<MapHits>(ComputeMapHits(s.scene, s.world, *s.rays)); });
  HeatmapRequest request(s.scene, s.world, *s.rays, s.scene.sensors, ev);
  request.field = s.scene.heatmap.field;
  request.title = std::filesystem::path(job.scene_file).filename().string();
  request.hits = hits.get();
  if (job.outputs.Wants("heatmap"))
    TimeOutput(times, "heatmap", [&] { out.Add("heatmap.png", RenderHeatmapPng(request)); });
  if (job.outputs.Wants("sensor_maps"))
    TimeOutput(times, "sensor_maps", [&] { AddSensorMaps(request, s.scene.sensors.size(), out); });
  return SecondsSince(t0);
}

// Every chosen output but run.json, in the plan's order, each timed.
OutputTimes AddOutputs(const Session& s, const Evaluated& e, const EvaluateJob& job, OutputSet& out,
                       double& images_s) {
  OutputTimes times;
  const OutputChoice& want = job.outputs;
  TimeOutput(times, "report", [&] {
    out.Add("report.json", ReportJson(s.scene, s.world, s.scene.sensors, e.ev, e.gradient));
  });
  if (want.Wants("coverage_ply"))
    TimeOutput(times, "coverage_ply", [&] {
      out.AddStreamed("coverage.ply",
                      [&](const OutputSet::Sink& sink) { CoveragePly(s.world, e.ev, sink); });
    });
  if (want.Wants("sensors_ply"))
    TimeOutput(times, "sensors_ply", [&] {
      out.AddStreamed("sensors.ply", [&](const OutputSet::Sink& sink) {
        SensorsPly(s.scene, s.scene.sensors, sink);
      });
    });
  images_s = DrawsMaps(want) ? AddMaps(s, e.ev, job, out, times) : 0.0;
  if (job.per_point)
    TimeOutput(times, "per_point", [&] {
      out.AddStreamed(*job.per_point, [&](const OutputSet::Sink& sink) {
        PerPointCsv(s.scene, s.world, e.placed, e.ev, sink);
      });
    });
  return times;
}

}  // namespace

std::vector<std::string> EvaluateFileNames(const OutputChoice& outputs, std::size_t n_sensors) {
  std::vector<std::string> names = {"report.json"};
  if (outputs.Wants("coverage_ply")) names.emplace_back("coverage.ply");
  if (outputs.Wants("sensors_ply")) names.emplace_back("sensors.ply");
  if (outputs.Wants("heatmap")) names.emplace_back("heatmap.png");
  if (outputs.Wants("sensor_maps"))
    for (std::size_t i = 0; i < n_sensors; ++i)
      names.push_back("sensor_" + std::to_string(i) + ".png");
  names.emplace_back("run.json");
  return names;
}

EvaluateSummary RunEvaluateJob(const Args& args, const EvaluateJob& job, Scene scene) {
  // Every output path is checked, and the folder locked, before any work.
  OutputPlan plan = PlanOutputs("evaluate", job.out_dir, scene);
  plan.names = EvaluateFileNames(job.outputs, scene.sensors.size());
  if (job.per_point) plan.external.push_back(*job.per_point);
  CheckOutputPlan(plan);
  OutputSet out(plan);

  SessionOptions so;
  so.threads = args.threads();
  // The maps cast first-hit rays, so they need the BVH even with --no-occlusion (which only
  // sets V = 1 in the evaluation); without maps only occlusion does.
  so.need_rays = DrawsMaps(job.outputs) || (job.occlusion && scene.app.occlusion_enabled);
  SetStep("loading the meshes and building the BVH");
  const std::unique_ptr<Session> s = OpenSession(std::move(scene), so);
  for (const auto& w : s->world.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  // A too-large map is an input error before any work (not an out-of-memory at the end).
  if (DrawsMaps(job.outputs)) (void)ComputeHeatmapLayout(s->scene, s->world);

  const Evaluated e = EvaluateStage(*s, job);

  SetStep("writing the outputs");
  EvaluateSummary sum;
  RunTimings& t = sum.timings;
  t.load = s->load_s, t.bvh = s->bvh_s, t.evaluate = e.evaluate_s, t.gradient = e.gradient_s;
  const auto t0 = Clock::now();
  t.outputs = AddOutputs(*s, e, job, out, t.images);
  t.write = SecondsSince(t0);
  out.Add("run.json", RunJson(args, job.scene_file, s->scene, t));
  out.Commit(FileSha256(job.scene_file));

  sum.H = e.ev.H, sum.H_normalized = e.ev.H_normalized, sum.total_area = e.ev.total_area;
  sum.covered_area = e.ev.covered_area, sum.covered_fraction = e.ev.covered_fraction;
  sum.task_points = s->world.points.size(), sum.sensors = s->scene.sensors.size();
  sum.rays_cast = e.ev.rays_cast;
  return sum;
}

}  // namespace flashcov::cli
