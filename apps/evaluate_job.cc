#include "apps/evaluate_job.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>

#include "apps/job_progress.h"
#include "apps/mpi.h"
#include "engine/base/atomic_file.h"
#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/geo/geo.h"
#include "engine/images/heatmap.h"
#include "engine/images/viewer.h"
#include "engine/output/output.h"
#include "engine/output/sensor_mesh.h"

namespace flashcov::cli {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kNoViewerPage =
    "viewer: this flashcov was built without node, so it has no viewer.html to write "
    "(apps/viewer/README.md)";

bool DrawsMaps(const OutputChoice& outputs) {
  return outputs.Wants("heatmap") || outputs.Wants("sensor_maps");
}

// `geo` is written when chosen and the scene has a CRS; without one it writes nothing.
bool WritesGeo(const Scene& scene, const OutputChoice& outputs) {
  return outputs.Wants("geo") && scene.crs.has_value();
}

// Whether a chosen output reads the map's first hits (the maps and geo).
bool CastsMapRays(const Scene& scene, const OutputChoice& outputs) {
  return DrawsMaps(outputs) || WritesGeo(scene, outputs);
}

// The map's first hits, cast once, when the first output that reads them asks: heatmap.png,
// the sensor maps and geo's files share them. With `peers`, of a world held in parts (every
// rank asks at the same step).
class SharedMapHits {
 public:
  explicit SharedMapHits(const Session& s, const MapPeers* peers = nullptr)
      : s_(s), peers_(peers) {}
  // The hits; `cast_s` gets the seconds spent casting them in this call (0 if cast before).
  const MapHits& Get(double& cast_s) {
    cast_s = 0;
    if (!hits_) {
      const auto t0 = Clock::now();
      hits_ = ComputeMapHits(s_.world, *s_.rays, ComputeHeatmapLayout(s_.scene, s_.world), peers_);
      cast_s = SecondsSince(t0);
    }
    return *hits_;
  }

 private:
  const Session& s_;
  const MapPeers* peers_;
  std::optional<MapHits> hits_;
};

// The evaluation of the scene's sensors, and dH/dq with --gradient.
struct Evaluated {
  std::vector<PlacedSensor> placed;
  Evaluation ev;
  std::vector<Vec6> gradient;
  double evaluate_s = 0, gradient_s = 0;
};

// A rank holding a part of the world evaluates it, with the whole world's sums (Session::parts).
Evaluated EvaluateStage(const Session& s, const EvaluateJob& job, JobProgress& progress) {
  Evaluated e;
  const Evaluator evaluator = s.MakeEvaluator();
  e.placed = PlaceSensors(s.scene.sensors, s.world);
  EvaluateOptions eo;
  eo.occlusion = s.scene.app.occlusion_enabled && job.occlusion;
  progress.Stage("evaluation");
  eo.progress = progress.Fn();
  SetStep("evaluating");
  auto t0 = Clock::now();
  e.ev = evaluator.Evaluate(e.placed, eo);
  e.evaluate_s = SecondsSince(t0);
  if (job.gradient) {
    progress.Stage("gradient");
    t0 = Clock::now();
    e.gradient = evaluator.Gradient(e.placed, e.ev.points);
    e.gradient_s = SecondsSince(t0);
  }
  return e;
}

// heatmap.png and sensor_<i>.png (RenderMaps: one set of first hits and footprints, the maps
// side by side). Returns the seconds of all the maps. A world held in parts (`peers`, which
// `hits` shares): every rank takes part, rank 0 (the one with `out`) writes.
double AddMaps(const Session& s, const Evaluation& ev, const EvaluateJob& job, SharedMapHits& hits,
               const MapPeers* peers, OutputSet* out, OutputTimes& times, JobProgress& progress) {
  const auto t0 = Clock::now();
  HeatmapRequest request(s.scene, s.world, *s.rays, s.scene.sensors, ev);
  request.field = s.scene.heatmap.field;
  request.title = std::filesystem::path(job.scene_file).filename().string();
  request.peers = peers;
  const bool heatmap = job.outputs.Wants("heatmap"), sensor_maps = job.outputs.Wants("sensor_maps");
  const std::size_t n = s.scene.sensors.size();
  progress.Stage(heatmap ? "heatmap" : "sensor maps");
  double rays_s = 0;
  request.hits = &hits.Get(rays_s);
  const MapTimes mt = RenderMaps(
      request, heatmap, sensor_maps,
      [&](const std::string& name, std::string png) { out->Add(name, png); },
      [&](const std::string& name, std::size_t done, std::size_t total) {
        if (name == "heatmap.png") {
          if (sensor_maps) progress.Stage("sensor maps");
          return;
        }
        const std::size_t maps_done = done - (total - n);
        progress.Update(static_cast<double>(maps_done) / static_cast<double>(n),
                        std::to_string(maps_done) + "/" + std::to_string(n));
      });
  // The rays count for heatmap.png when there is one (as RenderMaps counts what it shares).
  if (heatmap) times.emplace_back("heatmap", rays_s + mt.heatmap_s);
  if (sensor_maps) times.emplace_back("sensor_maps", (heatmap ? 0 : rays_s) + mt.sensor_maps_s);
  return SecondsSince(t0);
}

// heatmap.tif, heatmap.pgw and sensors.geojson on the map's first hits (engine/geo/geo.h). A
// world held in parts (`peers`): every rank takes part in heatmap.tif, rank 0 (the one with
// `out`) writes.
void AddGeo(const Session& s, const Evaluation& ev, SharedMapHits& hits, const MapPeers* peers,
            OutputSet* out, JobProgress& progress) {
  progress.Stage("geo");
  double rays_s = 0;
  const MapHits& h = hits.Get(rays_s);
  std::string tif = HeatmapGeoTiff(s.scene, s.world, h, ev, peers);
  if (!out) return;
  out->Add("heatmap.tif", tif);
  out->Add("heatmap.pgw", HeatmapWorldFile(s.world, h.layout));
  out->Add("sensors.geojson", SensorsGeoJson(s.scene, s.world, ev, h));
}

// Every chosen output but run.json, in the plan's order, each timed. `whole`: coverage.ply and
// the per-point CSV too (a world held in parts streams them from every rank after).
OutputTimes AddOutputs(const Session& s, const Evaluated& e, const EvaluateJob& job,
                       const std::filesystem::path& viewer_page, OutputSet& out, double& images_s,
                       JobProgress& progress, bool whole) {
  OutputTimes times;
  const OutputChoice& want = job.outputs;
  progress.Stage("report");
  std::string report_json;
  TimeOutput(times, "report", [&] {
    report_json = ReportJson(s.scene, s.world, s.scene.sensors, e.ev, e.gradient);
    out.Add("report.json", report_json);
  });
  if (want.Wants("coverage_ply") && whole)
    TimeOutput(times, "coverage_ply", [&] {
      progress.Stage("coverage.ply");
      out.AddStreamed("coverage.ply", [&](const OutputSet::Sink& sink) {
        CoveragePly(s.world, e.ev, sink, {.shared_vertices = s.scene.coverage_ply_shared_vertices},
                    progress.Fn());
      });
    });
  if (want.Wants("sensors_ply"))
    TimeOutput(times, "sensors_ply", [&] {
      progress.Stage("sensors.ply");
      out.AddStreamed("sensors.ply", [&](const OutputSet::Sink& sink) {
        SensorsPly(s.scene, s.scene.sensors, sink);
      });
    });
  if (want.Wants("sensors_csv"))
    TimeOutput(times, "sensors_csv",
               [&] { out.Add("sensors.csv", SensorsCsv(s.scene.sensors, e.ev, e.gradient)); });
  SharedMapHits hits(s);
  images_s =
      DrawsMaps(want) && whole ? AddMaps(s, e.ev, job, hits, nullptr, &out, times, progress) : 0.0;
  if (WritesGeo(s.scene, want) && whole)
    TimeOutput(times, "geo", [&] { AddGeo(s, e.ev, hits, nullptr, &out, progress); });
  if (!viewer_page.empty())
    TimeOutput(times, "viewer", [&] {
      progress.Stage("viewer");
      out.Add("viewer.html", ReadViewerPage(viewer_page));
      out.AddStreamed("viewer_data.js", [&](const OutputSet::Sink& sink) {
        ViewerDataJs({s.scene, s.world, s.scene.sensors, e.ev, report_json,
                      std::filesystem::path(job.scene_file).filename().string()},
                     sink);
      });
    });
  if (job.per_point && whole)
    TimeOutput(times, "per_point", [&] {
      progress.Stage("CSV");
      out.AddStreamed(*job.per_point, [&](const OutputSet::Sink& sink) {
        PerPointCsv(s.scene, s.world, e.placed, e.ev, sink, progress.Fn());
      });
    });
  return times;
}

// The maps, the geo files, coverage.ply and the per-point CSV of a world held in parts: every
// rank sends its pixels or records (RenderMaps and HeatmapGeoTiff with MpiMapPeers,
// MpiCoveragePly, MpiPerPointCsv), rank 0 (the one with `out`) writes them.
void StreamPartOutputs(const Session& s, const MpiShare& share, const Evaluated& e,
                       const EvaluateJob& job, OutputSet* out, OutputTimes& times, double& images_s,
                       JobProgress& progress) {
  const MpiMapPeers peers(share);
  SharedMapHits hits(s, &peers);
  if (DrawsMaps(job.outputs)) images_s = AddMaps(s, e.ev, job, hits, &peers, out, times, progress);
  if (WritesGeo(s.scene, job.outputs))
    TimeOutput(times, "geo", [&] { AddGeo(s, e.ev, hits, &peers, out, progress); });
  const auto stream = [&](const char* key, const char* stage, const std::string& name,
                          const auto& write) {
    if (!out) return write(nullptr, ProgressFn{});
    TimeOutput(times, key, [&] {
      progress.Stage(stage);
      out->AddStreamed(name, [&](const OutputSet::Sink& sink) { write(&sink, progress.Fn()); });
    });
  };
  if (job.outputs.Wants("coverage_ply"))
    stream("coverage_ply", "coverage.ply", "coverage.ply",
           [&](const OutputSet::Sink* sink, const ProgressFn& fn) {
             MpiCoveragePly(s, e.ev, sink, fn);
           });
  if (job.per_point)
    stream("per_point", "CSV", *job.per_point,
           [&](const OutputSet::Sink* sink, const ProgressFn& fn) {
             MpiPerPointCsv(s, e.placed, e.ev, sink, fn);
           });
}

}  // namespace

std::vector<std::string> EvaluateFileNames(const OutputChoice& outputs, std::size_t n_sensors,
                                           bool georeferenced) {
  std::vector<std::string> names = {"report.json"};
  if (outputs.Wants("coverage_ply")) names.emplace_back("coverage.ply");
  if (outputs.Wants("sensors_ply")) names.emplace_back("sensors.ply");
  if (outputs.Wants("sensors_csv")) names.emplace_back("sensors.csv");
  if (outputs.Wants("heatmap")) names.emplace_back("heatmap.png");
  if (outputs.Wants("sensor_maps"))
    for (std::size_t i = 0; i < n_sensors; ++i)
      names.push_back("sensor_" + std::to_string(i) + ".png");
  if (outputs.Wants("geo") && georeferenced)
    names.insert(names.end(), {"heatmap.tif", "heatmap.pgw", "sensors.geojson"});
  if (outputs.Wants("viewer")) names.insert(names.end(), {"viewer.html", "viewer_data.js"});
  names.emplace_back("run.json");
  return names;
}

EvaluateSummary RunEvaluateJob(const Args& args, const EvaluateJob& job, Scene scene) {
  // Under mpirun rank 0 writes the outputs, and every rank takes its share of the work
  // (apps/mpi.h): each step that can fail on one rank is agreed on before the next.
  const bool mpi = MpiActive(), root = MpiRank() == 0;
  // Every output path is checked, and the folder locked, before any work.
  // The viewer's page is built only where the build found node (apps/viewer/README.md).
  const std::filesystem::path viewer_page =
      job.outputs.Wants("viewer") ? FindViewerPage() : std::filesystem::path();
  const bool no_viewer = job.outputs.Wants("viewer") && viewer_page.empty();
  std::optional<OutputPlan> plan;
  std::optional<OutputSet> out_set;
  MpiStep([&] {
    if (!root) return;
    if (no_viewer && job.outputs.Listed()) throw UsageError(kNoViewerPage);
    plan.emplace(PlanOutputs("evaluate", job.out_dir, scene));
    plan->names = EvaluateFileNames(job.outputs, scene.sensors.size(), scene.crs.has_value());
    if (job.per_point) plan->external.push_back(*job.per_point);
    if (no_viewer)
      std::erase_if(plan->names, [](const std::string& n) {
        return n == "viewer.html" || n == "viewer_data.js";
      });
    CheckOutputPlan(*plan);
    out_set.emplace(*plan);
  });

  JobProgress progress(job.quiet || !root);
  if (root && no_viewer) progress.Message(std::string(kNoViewerPage) + "; not written");
  if (root && job.outputs.Wants("geo") && !scene.crs && job.outputs.Listed())
    progress.Message(
        "geo: the scene has no scene.crs; heatmap.tif, heatmap.pgw and sensors.geojson are not "
        "written");
  progress.Stage("load");
  SessionOptions so;
  so.threads = args.threads();
  so.on_stage = [&](const char* stage) { progress.Stage(stage); };
  // The maps (and geo) cast first-hit rays, so they need the BVH even with --no-occlusion (which
  // only sets V = 1 in the evaluation); without them only occlusion does.
  so.need_rays = CastsMapRays(scene, job.outputs) || (job.occlusion && scene.app.occlusion_enabled);
  SetStep("loading the meshes and building the BVH");
  std::unique_ptr<Session> s;
  std::unique_ptr<MpiShare> share;
  // Under mpirun, each rank holds only its part of the world where the outputs allow it
  // (MpiHoldsParts), and the whole world otherwise.
  const bool parts = MpiHoldsParts(job.outputs, scene);
  const auto say = [&](const std::string& line) {
    if (root) progress.Message(line);
  };
  MpiStep([&] {
    SessionOptions opened = so;
    if (parts) {
      share = std::make_unique<MpiShare>();
      opened.part = MpiChoosePart(*share);
      // A rank holds about 1 / N of the points and its halo (a quarter more at most on the
      // 10 M city: data/bench/README.md, "mpirun"); half as much again leaves room.
      opened.part_share = std::min(1.0, 1.5 / MpiSize());
      s = OpenSession(std::move(scene), opened);
      s->parts = share.get();
      MpiPartHeld(*s, *share);
      const SetupCombine combine = MpiSetupCombine();
      ReportSetup(*s, job.quiet, say, &combine);
      if (CastsMapRays(s->scene, job.outputs)) (void)ComputeHeatmapLayout(s->scene, s->world);
      return;
    }
    if (mpi) opened.need_rays = false;  // built below where this rank needs it
    s = OpenSession(std::move(scene), opened);
    if (mpi) {
      share = ShareSession(*s, PlaceSensors(s->scene.sensors, s->world));
      MpiBuildRays(*s, *share, so);
    }
    if (root) ReportSetup(*s, job.quiet, say);
    // A too-large map is an input error before any work (not an out-of-memory at the end).
    if (CastsMapRays(s->scene, job.outputs)) (void)ComputeHeatmapLayout(s->scene, s->world);
  });

  Evaluated e;
  if (parts)
    MpiStep([&] { e = EvaluateStage(*s, job, progress); });
  else
    e = EvaluateStage(*s, job, progress);

  SetStep("writing the outputs");
  EvaluateSummary sum;
  RunTimings& t = sum.timings;
  t.load = s->load_s, t.bvh = s->bvh_s, t.evaluate = e.evaluate_s, t.gradient = e.gradient_s;
  const auto t0 = Clock::now();
  if (root) t.outputs = AddOutputs(*s, e, job, viewer_page, *out_set, t.images, progress, !parts);
  if (parts)
    MpiStep([&] {
      StreamPartOutputs(*s, *share, e, job, root ? &*out_set : nullptr, t.outputs, t.images,
                        progress);
    });
  t.write = SecondsSince(t0);
  if (share) t.mpi = share->Json();
  if (root) {
    progress.Stage("commit");
    out_set->Add("run.json", RunJson(args, job.scene_file, s->scene, t));
    out_set->Commit(FileSha256(job.scene_file));
  }
  progress.Finish();
  progress.PrintSummary();

  sum.H = e.ev.H, sum.H_normalized = e.ev.H_normalized, sum.total_area = e.ev.total_area;
  sum.covered_area = e.ev.covered_area, sum.covered_fraction = e.ev.covered_fraction;
  sum.task_points = s->world.part ? s->world.part->total_points : s->world.points.size();
  sum.sensors = s->scene.sensors.size();
  sum.rays_cast = e.ev.rays_cast;
  return sum;
}

}  // namespace flashcov::cli
