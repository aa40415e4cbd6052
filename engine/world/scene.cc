#include "engine/world/scene.h"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "engine/base/json.h"
#include "engine/base/limits.h"
#include "engine/base/output_names.h"
#include "engine/world/presets.h"
#include "engine/world/scene_node.h"
#include "engine/world/scene_yaml.h"
#include "sensors/error.h"

namespace flashcov {
namespace fs = std::filesystem;
using namespace scene_yaml;  // NOLINT: the parser is written in its helpers

namespace {

// scene.citygml_lod: CityGML's levels of detail are 0 … 4.
constexpr long long kMaxCityGmlLod = 4;

Box ParseBox(const Cursor& c) {
  Box b;
  if (c.IsSequence()) {  // [[x0, y0, z0], [x1, y1, z1]]
    if (c.size() != 2) c.Fail("expected [[min x, y, z], [max x, y, z]]");
    b.min = c.At(0).Position();
    b.max = c.At(1).Position();
  } else {
    c.AllowOnly({"min", "max"});
    b.min = c.Required("min").Position();
    b.max = c.Required("max").Position();
  }
  const Cursor max = c.IsSequence() ? c.At(1) : c.Get("max");
  for (int k = 0; k < 3; ++k)
    if (b.min[k] > b.max[k])
      max.At(static_cast<std::size_t>(k))
          .Fail("box min exceeds max in component " + std::to_string(k) + " (" + Num(b.min[k]) +
                " > " + Num(b.max[k]) + ")");
  return b;
}

}  // namespace

void scene_yaml::ApplyModelKeys(const Cursor& c, SensorModel& m) {
  if (c.Has("receiver_fov_deg")) {
    const auto fov = c.Get("receiver_fov_deg").Numbers(2);
    m.receiver_fov_azimuth = DegToRad(fov[0]);
    m.receiver_fov_elevation = DegToRad(fov[1]);
  }
  if (c.Has("emitter_divergence_deg")) {
    const auto div = c.Get("emitter_divergence_deg").Numbers(2);
    m.emitter_divergence = std::array<double, 2>{DegToRad(div[0]), DegToRad(div[1])};
  }
  if (c.Has("emitter_baseline")) m.emitter_baseline = c.Get("emitter_baseline").Position();
  if (c.Has("emitter_rotation_deg")) m.emitter_rotation = c.Get("emitter_rotation_deg").AnglesDeg();
  if (c.Has("pixels")) {
    const Cursor px = c.Get("pixels");
    if (!px.IsSequence() || px.size() != 2) px.Fail("expected [w, h], two positive integers");
    m.width_px = PositiveInt(px.At(0));
    m.height_px = PositiveInt(px.At(1));
  }
  if (c.Has("pulse_width_ns"))
    m.pulse_width_s = NsToSeconds(PositiveNumber(c.Get("pulse_width_ns")));
  if (c.Has("timer_resolution_ns"))
    m.timer_resolution_s = NsToSeconds(PositiveNumber(c.Get("timer_resolution_ns")));
  if (c.Has("nominal_range")) m.nominal_range = PositiveLength(c.Get("nominal_range"));
  if (c.Has("saturation_range")) m.saturation_range = c.Get("saturation_range").Number();
  if (c.Has("configuration_range")) m.configuration_range = c.Get("configuration_range").Number();
  if (c.Has("center")) m.center = c.Get("center").Position();
  if (c.Has("depth_render")) {
    const Cursor dr = c.Get("depth_render");
    if (!dr.IsSequence() || dr.size() != 2) dr.Fail("expected [W, H], two positive integers");
    m.render_width_px = PositiveInt(dr.At(0));
    m.render_height_px = PositiveInt(dr.At(1));
  }
  if (c.Has("samples_per_pixel")) m.samples_per_pixel = PositiveInt(c.Get("samples_per_pixel"));
}

SensorModel scene_yaml::ParseModel(const Cursor& c, const std::string& name) {
  c.AllowOnly(kModelKeys);
  for (const char* key : {"receiver_fov_deg", "pixels", "pulse_width_ns", "nominal_range"})
    (void)c.Required(key);
  SensorModel m;
  m.name = name;
  ApplyModelKeys(c, m);
  return m;
}

namespace {

// A `models.M` entry of a scene: the model keys, or `preset` (an id of PresetDirectories, or a
// file path relative to the scene) with any model keys replacing the preset's.
SensorModel ParseSceneModel(const Cursor& c, const std::string& name, const fs::path& base_dir,
                            std::string& preset_entry, fs::path& preset_file) {
  if (!c.Has("preset")) return ParseModel(c, name);
  std::vector<const char*> allowed(kModelKeys.begin(), kModelKeys.end());
  allowed.push_back("preset");
  c.AllowOnly(allowed);
  const Cursor pc = c.Get("preset");
  preset_entry = pc.Name();
  if (IsPresetPath(preset_entry)) {
    const fs::path p(preset_entry);
    preset_file = p.is_absolute() ? p : base_dir / p;
    std::error_code ec;
    if (!fs::is_regular_file(preset_file, ec))
      pc.Fail("preset file " + Quote(preset_file.string(), kMaxQuotedPathChars) +
              " does not exist or is not a file");
  } else {
    preset_file = FindPresetFile(preset_entry);
    if (preset_file.empty())
      pc.Fail("unknown preset " + Quote(preset_entry) + " (known: " + PresetIdList() +
              "; `flashcov sensors` lists them; a value with '/' or ending in .yaml is a file)");
  }
  SensorModel m = LoadPreset(preset_file).model;
  m.name = name;
  ApplyModelKeys(c, m);
  return m;
}

}  // namespace

namespace {

void ParseApplication(const Cursor& c, Application& app) {
  c.AllowOnly({"required_resolution", "acceptable_view_angle_deg", "decay", "coverage_floor",
               "view_angle", "occlusion"});
  if (c.Has("required_resolution")) app.required_resolution = c.Get("required_resolution").Number();
  app.acceptable_view_angle = DegToRad(c.Required("acceptable_view_angle_deg").Number());
  if (c.Has("decay")) app.decay = c.Get("decay").Number();
  if (c.Has("coverage_floor")) app.coverage_floor = c.Get("coverage_floor").Number();
  if (c.Has("view_angle")) {
    const std::string v = c.Get("view_angle").Str();
    if (v == "boresight")
      app.view_angle = ViewAngleMode::kBoresight;
    else if (v == "ray")
      app.view_angle = ViewAngleMode::kRay;
    else
      c.Get("view_angle").Fail("expected boresight or ray, got " + Quote(v));
  }
  if (c.Has("occlusion")) {
    const Cursor o = c.Get("occlusion");
    o.AllowOnly({"enabled", "emitter", "segment_margin"});
    if (o.Has("enabled")) app.occlusion_enabled = o.Get("enabled").Bool();
    if (o.Has("emitter")) app.occlusion_emitter = o.Get("emitter").Bool();
    if (o.Has("segment_margin")) app.segment_margin = o.Get("segment_margin").Number();
  }
}

std::array<bool, 6> ParseFixed(const Cursor& c) {
  std::array<bool, 6> fixed{};
  if (!c.IsSequence()) c.Fail("expected a list of pose components (x, y, z, eta, omega, gamma)");
  for (std::size_t i = 0; i < c.size(); ++i) {
    const std::string s = c.At(i).Str();
    bool found = false;
    for (int k = 0; k < 6; ++k)
      if (s == kPoseComponentNames[k]) fixed[k] = found = true;
    if (!found)
      c.At(i).Fail("unknown pose component " + Quote(s) + " (x, y, z, eta, omega, gamma)");
  }
  return fixed;
}

SensorSpec ParseSensor(const Cursor& c, const Scene& scene) {
  c.AllowOnly({"model", "position", "rotation_deg", "look_at", "roll_deg", "bounds", "fixed"});
  SensorSpec s;
  s.model = c.Required("model").Str();
  s.model_index = scene.ModelIndex(s.model);
  if (s.model_index < 0) {
    std::string names;
    for (const auto& m : scene.models) names += (names.empty() ? "" : ", ") + Printable(m.name);
    c.Get("model").Fail("unknown model " + Quote(s.model) + " (models: " + names + ")");
  }
  s.pose.position = c.Required("position").Position();
  s.pose.euler = Vec3::Zero();
  if (c.Has("rotation_deg") && c.Has("look_at"))
    c.Fail("give either rotation_deg or look_at, not both");
  if (c.Has("roll_deg") && !c.Has("look_at")) c.Get("roll_deg").Fail("roll_deg needs look_at");
  if (c.Has("rotation_deg")) s.pose.euler = c.Get("rotation_deg").AnglesDeg();
  if (c.Has("look_at")) {
    const Vec3 target = c.Get("look_at").Position();
    if ((target - s.pose.position).norm() == 0)
      c.Get("look_at").Fail("look_at equals the position");
    const double roll = c.Has("roll_deg") ? c.Get("roll_deg").AngleDeg() : 0.0;
    const Mat3 r = LookAtRotation(s.pose.position, target, roll);
    // A direction too short to normalize (its square underflows) makes no rotation.
    if (!r.allFinite() || !(std::abs(r.determinant() - 1) < 1e-9) ||
        !(r.transpose() * r).isIdentity(1e-9))
      c.Get("look_at").Fail("look_at is too close to the position to give a direction");
    s.pose.euler = EulerFromRotation(r);
  }
  if (c.Has("bounds")) s.bounds = ParseBox(c.Get("bounds"));
  if (c.Has("fixed")) s.fixed = ParseFixed(c.Get("fixed"));
  return s;
}

// Greedy candidates on a grid: at most kMaxSensors poses (positions times rotations), counted
// as GridCandidates (engine/optimize/optimizer.cc) makes them.
CandidateGrid ParseCandidateGrid(const Cursor& g, const Scene& scene) {
  g.AllowOnly({"model", "box", "step", "rotations_deg"});
  CandidateGrid grid;
  grid.model = g.Required("model").Str();
  if (scene.ModelIndex(grid.model) < 0) g.Get("model").Fail("unknown model " + Quote(grid.model));
  grid.box = ParseBox(g.Required("box"));
  grid.step = g.Required("step").Vector3();
  double positions = 1;
  for (int k = 0; k < 3; ++k) {
    if (grid.step[k] < 0) g.Get("step").Fail("steps must be >= 0");
    if (grid.step[k] == 0 && grid.box.max[k] > grid.box.min[k])
      g.Get("step").Fail("a zero step needs a flat box in that component");
    const double extent = grid.box.max[k] - grid.box.min[k];
    if (grid.step[k] > 0 && extent / grid.step[k] > 10000)
      g.Get("step").Fail("too many grid positions");
    if (grid.step[k] > 0) positions *= GridPositionsAlong(extent, grid.step[k]);
  }
  const Cursor r = g.Required("rotations_deg");
  if (!r.IsSequence() || r.size() == 0) r.Fail("expected a non-empty list of [eta, omega, gamma]");
  const double total = positions * static_cast<double>(r.size());
  if (total > static_cast<double>(kMaxSensors))
    g.Fail(Num(positions) + " positions times " + std::to_string(r.size()) + " rotations make " +
           Num(total) + " candidates, over the limit of " + std::to_string(kMaxSensors) +
           " sensors");
  for (std::size_t i = 0; i < r.size(); ++i) grid.rotations.push_back(r.At(i).AnglesDeg());
  return grid;
}

void ParseOptimize(const Cursor& c, Scene& scene, const fs::path& base_dir) {
  c.AllowOnly({"duration", "dt", "k_x", "k_phi", "max_linear_speed", "max_angular_speed", "bounds",
               "stop", "visibility_refresh_steps", "step_rule", "random_init", "candidates",
               "candidate_grid", "target_covered_fraction", "max_sensors", "refine"});
  OptimizeOptions& o = scene.optimize;
  if (c.Has("duration")) o.duration = PositiveNumber(c.Get("duration"));
  if (c.Has("dt")) o.dt = PositiveNumber(c.Get("dt"));
  // The control law's steps (the optimizer counts them in an int, and each is an evaluation).
  const double steps = ControlSteps(o.duration, o.dt);
  if (!(steps <= kMaxSteps)) {
    const std::string reason = "duration " + Num(o.duration) + " s at optimize.dt " + Num(o.dt) +
                               " s makes " + Num(steps) + " steps, over the limit of " +
                               Num(kMaxSteps);
    if (c.Has("duration")) c.Get("duration").Fail(reason);
    throw InputError(c.file(), "optimize.duration", reason);
  }
  for (const char* key : {"k_x", "k_phi"}) {
    if (!c.Has(key)) continue;
    const double gain = c.Get(key).Number();
    if (gain < 0 || gain > kMaxGain)
      c.Get(key).Fail("must lie in [0, " + Num(kMaxGain) + "], got " + Num(gain));
    (key[2] == 'x' ? o.k_x : o.k_phi) = gain;
  }
  // A step moves a sensor at most max_linear_speed dt (eq. 35) and turns it at most
  // max_angular_speed dt about each axis (eq. 36): within the world and the angle limit.
  if (c.Has("max_linear_speed")) {
    o.max_linear_speed = PositiveNumber(c.Get("max_linear_speed"));
    if (steps >= 1 && o.max_linear_speed * o.dt > kMaxCoordinate)
      c.Get("max_linear_speed")
          .Fail("moves a sensor more than " + Num(kMaxCoordinate) + " m in one step of " +
                Num(o.dt) + " s");
  }
  if (c.Has("max_angular_speed")) {
    o.max_angular_speed = PositiveNumber(c.Get("max_angular_speed"));
    if (steps >= 1 && RadToDeg(o.max_angular_speed * o.dt) > kMaxAngleDeg)
      c.Get("max_angular_speed")
          .Fail("turns a sensor more than " + Num(kMaxAngleDeg) + " degrees in one step of " +
                Num(o.dt) + " s");
  }
  if (c.Has("bounds")) o.bounds = ParseBox(c.Get("bounds"));
  if (c.Has("stop")) {
    const Cursor s = c.Get("stop");
    s.AllowOnly({"window", "rel_tol"});
    o.stop_window = PositiveNumber(s.Required("window"));
    if (s.Has("rel_tol")) o.stop_rel_tol = PositiveNumber(s.Get("rel_tol"));
  }
  if (c.Has("visibility_refresh_steps"))
    o.visibility_refresh_steps = PositiveInt(c.Get("visibility_refresh_steps"));
  if (c.Has("step_rule")) {
    const std::string rule = c.Get("step_rule").Str();
    if (rule == "paper")
      o.step_rule = StepRule::kPaper;
    else if (rule == "normalized")
      o.step_rule = StepRule::kNormalized;
    else if (rule == "line_search")
      o.step_rule = StepRule::kLineSearch;
    else
      c.Get("step_rule").Fail("expected paper, normalized or line_search, got " + Quote(rule));
    // A line search compares exact values of H: no step may reuse stale visibility.
    if (o.step_rule == StepRule::kLineSearch && o.visibility_refresh_steps != 1)
      c.Get("step_rule")
          .Fail("line_search needs optimize.visibility_refresh_steps 1, got " +
                std::to_string(o.visibility_refresh_steps));
  }
  if (c.Has("random_init")) {
    const Cursor r = c.Get("random_init");
    r.AllowOnly({"seed", "count", "model", "box", "rotation_deg", "jitter_deg"});
    RandomInit ri;
    if (r.Has("seed")) {
      const long long seed = r.Get("seed").Integer();
      if (seed < 0) r.Get("seed").Fail("must be a non-negative integer");
      ri.seed = static_cast<std::uint64_t>(seed);
    }
    ri.count = PositiveInt(r.Required("count"), kMaxSensors);
    ri.model = r.Required("model").Str();
    if (scene.ModelIndex(ri.model) < 0) r.Get("model").Fail("unknown model " + Quote(ri.model));
    ri.box = ParseBox(r.Required("box"));
    if (r.Has("rotation_deg")) ri.rotation = r.Get("rotation_deg").AnglesDeg();
    if (r.Has("jitter_deg")) {
      ri.jitter = r.Get("jitter_deg").AngleDeg();
      if (ri.jitter < 0) r.Get("jitter_deg").Fail("must be >= 0");
    }
    o.random_init = ri;
  }
  if (c.Has("candidates")) {
    o.candidates_entry = c.Get("candidates").Name();
    o.candidates = base_dir / o.candidates_entry;
  }
  if (c.Has("candidate_grid"))
    o.candidate_grid = ParseCandidateGrid(c.Get("candidate_grid"), scene);
  if (c.Has("target_covered_fraction")) {
    o.target_covered_fraction = c.Get("target_covered_fraction").Number();
    if (o.target_covered_fraction <= 0 || o.target_covered_fraction > 1)
      c.Get("target_covered_fraction").Fail("must lie in (0, 1]");
  }
  if (c.Has("max_sensors")) o.max_sensors = PositiveInt(c.Get("max_sensors"), kMaxSensors);
  if (c.Has("refine")) o.refine = c.Get("refine").Bool();
}

void ParseOutput(const Cursor& c, Scene& scene) {
  c.AllowOnly({"heatmap", "files", "coverage_ply"});
  if (c.Has("files")) {
    const Cursor f = c.Get("files");
    if (!f.IsSequence()) f.Fail("expected a list of output names (" + OutputNameList() + ")");
    std::vector<std::string> names;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::string n = f.At(i).Str();
      if (!IsOutputName(n))
        f.At(i).Fail("unknown output " + Quote(n) + "; known: " + OutputNameList());
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    }
    scene.output_files = std::move(names);
  }
  if (c.Has("coverage_ply")) {
    const Cursor p = c.Get("coverage_ply");
    p.AllowOnly({"vertices"});
    if (p.Has("vertices")) {
      const std::string v = p.Get("vertices").Str();
      if (v != "shared" && v != "per_face")
        p.Get("vertices").Fail("expected shared or per_face, got " + Quote(v));
      scene.coverage_ply_shared_vertices = v == "shared";
    }
  }
  if (!c.Has("heatmap")) return;
  const Cursor h = c.Get("heatmap");
  h.AllowOnly({"resolution", "field"});
  if (h.Has("resolution")) {
    const Cursor r = h.Get("resolution");
    if (r.IsScalar() && r.node().Scalar() == "auto")
      scene.heatmap.resolution = 0;
    else
      scene.heatmap.resolution = PositiveLength(r);
  }
  if (h.Has("field")) {
    const std::string f = h.Get("field").Str();
    const std::optional<HeatmapField> field = HeatmapFieldFromName(f);
    if (!field)
      h.Get("field").Fail("expected overview, coverage, covered, k, sensor or reason, got " +
                          Quote(f));
    scene.heatmap.field = *field;
  }
}

// scene.crs: an EPSG code (EPSG:25832, or the number) or a WKT, checked by ParseCrs (crs.h).
Crs ParseCrsKey(const Cursor& c) {
  if (!c.IsScalar()) c.Fail("expected an EPSG code (EPSG:25832) or a WKT string");
  const std::string text = c.node().Scalar();
  const bool line_breaks_and_tabs_only = std::all_of(text.begin(), text.end(), [](char ch) {
    return ch == '\n' || ch == '\r' || ch == '\t' || !HasControlCharacter(std::string_view(&ch, 1));
  });
  if (!line_breaks_and_tabs_only) c.Fail("contains a control character: " + Quote(text));
  std::string reason;
  std::optional<Crs> crs = ParseCrs(text, reason);
  if (!crs) c.Fail(reason);
  return *crs;
}

void ParseSceneSection(const Cursor& c, Scene& scene, const fs::path& base_dir, bool check_files) {
  c.AllowOnly({"mesh", "up_axis", "scale", "origin", "crs", "two_sided", "max_edge", "relevance",
               "citygml_lod"});
  const Cursor mesh = c.Required("mesh");
  std::vector<Cursor> entries;
  if (mesh.IsSequence()) {
    if (mesh.size() == 0) mesh.Fail("the mesh list is empty");
    for (std::size_t i = 0; i < mesh.size(); ++i) entries.push_back(mesh.At(i));
  } else {
    entries.push_back(mesh);
  }
  for (const Cursor& e : entries) {
    const std::string name = e.Name();
    const fs::path p = fs::path(name).is_absolute() ? fs::path(name) : base_dir / name;
    std::error_code ec;
    if (check_files && !fs::is_regular_file(p, ec))
      e.Fail("mesh file " + Quote(p.string(), kMaxQuotedPathChars) +
             " does not exist or is not a file");
    scene.mesh_entries.push_back(name);
    scene.meshes.push_back(p);
  }
  if (c.Has("up_axis")) {
    const std::string u = c.Get("up_axis").Str();
    if (u == "z" || u == "Z")
      scene.up_axis = UpAxis::kZ;
    else if (u == "y" || u == "Y")
      scene.up_axis = UpAxis::kY;
    else
      c.Get("up_axis").Fail("expected z or y, got " + Quote(u));
  }
  if (c.Has("scale")) {
    scene.scale = PositiveNumber(c.Get("scale"));
    if (scene.scale < kMinScale || scene.scale > kMaxScale)
      c.Get("scale").Fail("must lie in [" + Num(kMinScale) + ", " + Num(kMaxScale) + "], got " +
                          Num(scene.scale));
  }
  if (c.Has("origin")) {
    const Cursor o = c.Get("origin");
    if (o.IsScalar() && o.node().Scalar() == "auto")
      scene.origin.reset();
    else
      scene.origin = o.Position();
  }
  if (c.Has("crs")) scene.crs = ParseCrsKey(c.Get("crs"));
  if (c.Has("two_sided")) scene.app.two_sided = c.Get("two_sided").Bool();
  if (c.Has("max_edge")) {
    scene.max_edge = c.Get("max_edge").Number();
    if (scene.max_edge < 0) c.Get("max_edge").Fail("must be >= 0 (0 = no subdivision)");
  }
  if (c.Has("citygml_lod")) {
    const Cursor l = c.Get("citygml_lod");
    const std::string expected =
        "expected highest or a level of detail from 0 to " + std::to_string(kMaxCityGmlLod);
    if (!l.IsScalar()) l.Fail(expected);
    if (l.node().Scalar() == "highest") {
      scene.citygml_lod.reset();
    } else {
      long long lod = -1;
      try {
        lod = l.Integer();
      } catch (const InputError&) {
      }
      if (lod < 0 || lod > kMaxCityGmlLod) l.Fail(expected + ", got " + Quote(l.node().Scalar()));
      scene.citygml_lod = static_cast<int>(lod);
    }
  }
  if (c.Has("relevance")) {
    const Cursor r = c.Get("relevance");
    if (!r.IsSequence()) r.Fail("expected a list of {box, phi}");
    if (r.size() >= 0xFFFF) r.Fail("at most 65534 boxes, got " + std::to_string(r.size()));
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Cursor e = r.At(i);
      e.AllowOnly({"box", "phi"});
      RelevanceBox rb;
      rb.box = ParseBox(e.Required("box"));
      rb.phi = e.Required("phi").Number();
      if (rb.phi < 0 || rb.phi > 1) e.Get("phi").Fail("must lie in [0, 1]");
      scene.relevance.push_back(rb);
    }
  }
}

}  // namespace

int Scene::ModelIndex(const std::string& name) const {
  for (std::size_t i = 0; i < models.size(); ++i)
    if (models[i].name == name) return static_cast<int>(i);
  return -1;
}

const char* StepRuleName(StepRule r) {
  switch (r) {
    case StepRule::kPaper:
      return "paper";
    case StepRule::kNormalized:
      return "normalized";
    case StepRule::kLineSearch:
      return "line_search";
  }
  return "paper";
}

const char* HeatmapFieldName(HeatmapField f) {
  switch (f) {
    case HeatmapField::kOverview:
      return "overview";
    case HeatmapField::kCoverage:
      return "coverage";
    case HeatmapField::kCovered:
      return "covered";
    case HeatmapField::kK:
      return "k";
    case HeatmapField::kSensor:
      return "sensor";
    case HeatmapField::kReason:
      return "reason";
  }
  return "overview";
}

std::optional<HeatmapField> HeatmapFieldFromName(const std::string& name) {
  for (HeatmapField v : {HeatmapField::kOverview, HeatmapField::kCoverage, HeatmapField::kCovered,
                         HeatmapField::kK, HeatmapField::kSensor, HeatmapField::kReason})
    if (name == HeatmapFieldName(v)) return v;
  return std::nullopt;
}

Mat3 LookAtRotation(const Vec3& position, const Vec3& look_at, double roll) {
  // apps/README.md: z = normalize(look_at − position); x = normalize(z × Ẑ), or X̂ when
  // ‖z × Ẑ‖ < 1e-9; y = z × x; then a rotation by roll about z.
  const Vec3 z = (look_at - position).normalized();
  Vec3 x = z.cross(Vec3::UnitZ());
  x = x.norm() < 1e-9 ? Vec3::UnitX() : x.normalized();
  const Vec3 y = z.cross(x);
  Mat3 r;
  r.col(0) = std::cos(roll) * x + std::sin(roll) * y;
  r.col(1) = -std::sin(roll) * x + std::cos(roll) * y;
  r.col(2) = z;
  return r;
}

namespace {

Scene ParseSceneRoot(const YAML::Node& root, const fs::path& file_label, const fs::path& base_dir,
                     const SceneLoadOptions& options, bool check_mesh_files);

}  // namespace

// The YAML tree of `text`; malformed YAML, and nesting beyond yaml-cpp's recursion guard
// (which it reports as "bad file"), are InputErrors naming `file` and the line.
YAML::Node scene_yaml::LoadYaml(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::DeepRecursion& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1),
                     "malformed YAML: nested deeper than " + std::to_string(e.depth()) + " levels");
  } catch (const YAML::Exception& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
}

// The bytes of a scene or candidates file (`what`): a regular file (a directory, FIFO or
// device is refused by name before it is opened: /dev/zero would read for ever, a FIFO
// block) of at most kMaxYamlFileBytes.
std::string scene_yaml::ReadYamlFile(const fs::path& path, const std::string& what) {
  const std::string name = path.string();
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status))
    throw InputError(name, "", "cannot open the " + what + " file (no such file)");
  if (!fs::is_regular_file(status))
    throw InputError(name, "",
                     "the " + what + " file is not a regular file" +
                         (fs::is_directory(status) ? " (a directory)" : ""));
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(name, "", "cannot read the size of the " + what + " file");
  if (size > kMaxYamlFileBytes)
    throw InputError(name, "",
                     "the " + what + " file is " + FormatBytes(static_cast<double>(size)) +
                         ", over the limit of " +
                         FormatBytes(static_cast<double>(kMaxYamlFileBytes)));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(name, "", "cannot open the " + what + " file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

std::vector<SensorSpec> ParseCandidates(const std::string& text, const std::string& name,
                                        const Scene& scene) {
  const YAML::Node root = LoadYaml(text, name);
  const Cursor top(name, root, "");
  if (!root.IsMap()) throw InputError(name, "", "expected a mapping with a sensors list");
  top.AllowOnly({"sensors"});
  const Cursor s = top.Required("sensors");
  if (!s.IsSequence() || s.size() == 0) s.Fail("expected a non-empty list of candidate poses");
  if (s.size() > kMaxSensors)
    s.Fail(std::to_string(s.size()) + " candidates, over the limit of " +
           std::to_string(kMaxSensors) + " sensors");
  std::vector<SensorSpec> out;
  for (std::size_t i = 0; i < s.size(); ++i) out.push_back(ParseSensor(s.At(i), scene));
  return out;
}

}  // namespace

namespace {

// Anything yaml-cpp throws beyond the parser's checks (a mapping used as a key, ...) as an
// InputError naming the file (and the line, where the tree came from text).
template <class F>
auto WithYamlErrors(const fs::path& file_label, const F& f) {
  try {
    return f();
  } catch (const YAML::Exception& e) {
    throw InputError(file_label.string(),
                     e.mark.line >= 0 ? "line " + std::to_string(e.mark.line + 1) : "",
                     "unexpected YAML structure: " + e.msg);
  }
}

}  // namespace

Scene ParseScene(const std::string& text, const fs::path& file_label, const fs::path& base_dir,
                 const SceneLoadOptions& options, bool check_mesh_files) {
  return WithYamlErrors(file_label, [&] {
    return ParseSceneRoot(LoadYaml(text, file_label.string()), file_label, base_dir, options,
                          check_mesh_files);
  });
}

Scene ParseSceneNode(const YAML::Node& root, const fs::path& file_label, const fs::path& base_dir,
                     const SceneLoadOptions& options, bool check_mesh_files) {
  return WithYamlErrors(file_label, [&] {
    return ParseSceneRoot(root, file_label, base_dir, options, check_mesh_files);
  });
}

Pose ParsePoseNode(const YAML::Node& six, const std::string& file, const std::string& path) {
  return WithYamlErrors(file, [&] {
    const Cursor c(file, six, path);
    if (!c.IsSequence() || c.size() != 6)
      c.Fail("expected 6 numbers: x, y, z (m), eta, omega, gamma (deg)");
    Pose pose;
    for (int k = 0; k < 3; ++k) {
      pose.position[k] = c.At(static_cast<std::size_t>(k))
                             .Bounded(kMaxCoordinate, "m of the origin (the world's extent)");
      pose.euler[k] = c.At(static_cast<std::size_t>(k) + 3).AngleDeg();
    }
    return pose;
  });
}

namespace {
Scene ParseSceneRoot(const YAML::Node& root, const fs::path& file_label, const fs::path& base_dir,
                     const SceneLoadOptions& options, bool check_mesh_files) {
  const std::string file = file_label.string();
  Scene scene;
  scene.file = file_label;
  const Cursor top(file, root, "");
  if (!root.IsMap())
    throw InputError(file, "", "expected a mapping with scene, models, application, sensors");
  top.AllowOnly({"scene", "models", "application", "sensors", "optimize", "output"});

  ParseSceneSection(top.Required("scene"), scene, base_dir, check_mesh_files);

  const Cursor models = top.Required("models");
  models.ExpectMap();
  if (models.size() == 0) models.Fail("at least one sensor model is required");
  for (const auto& [name, model] : models.NamedEntries()) {
    std::string entry;
    fs::path preset_file;
    scene.models.push_back(ParseSceneModel(model, name, base_dir, entry, preset_file));
    scene.model_presets.push_back({entry, preset_file});
  }

  ParseApplication(top.Required("application"), scene.app);
  ValidateApplication(scene.app, file);
  for (const SensorModel& m : scene.models) {
    ValidateModel(m, scene.app, file, "models." + m.name);  // every model, also unused ones
    scene.ranges.push_back(DeriveRanges(m, scene.app));
    scene.geometry.push_back(MakeSensorGeometry(m, scene.ranges.back(), scene.app));
  }

  if (top.Has("optimize")) ParseOptimize(top.Get("optimize"), scene, base_dir);
  if (top.Has("output")) ParseOutput(top.Get("output"), scene);

  if (top.Has("sensors") && !top.Get("sensors").node().IsNull()) {
    const Cursor s = top.Get("sensors");
    if (!s.IsSequence()) s.Fail("expected a list of sensors");
    if (s.size() > kMaxSensors)
      s.Fail("more than " + std::to_string(kMaxSensors) + " sensors (got " +
             std::to_string(s.size()) + ")");
    for (std::size_t i = 0; i < s.size(); ++i) scene.sensors.push_back(ParseSensor(s.At(i), scene));
  }
  if (scene.sensors.empty() && !options.allow_no_sensors)
    throw InputError(file, "sensors",
                     "the scene has no sensors (only optimize with random_init or candidates "
                     "may start without)");
  return scene;
}
}  // namespace

Scene LoadScene(const fs::path& file, const SceneLoadOptions& options) {
  const std::string text = ReadYamlFile(file, "scene");
  fs::path base = file.parent_path();
  if (base.empty()) base = ".";
  return ParseScene(text, file, base, options);
}

std::vector<SensorSpec> LoadCandidates(const fs::path& file, const Scene& scene) {
  const std::string name = file.string();
  const std::string text = ReadYamlFile(file, "candidates");
  try {
    return ParseCandidates(text, name, scene);
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp throws beyond the checks (a mapping used as a key, ...).
    throw InputError(name, "line " + std::to_string(e.mark.line + 1),
                     "unexpected YAML structure: " + e.msg);
  }
}

// ---------------------------------------------------------------------------------------------
// Writing scenes back out.

double DegreesAsWritten(double rad) {
  const double approx = RadToDeg(rad);
  if (!std::isfinite(approx)) return approx;
  for (int digits = 1; digits <= 17; ++digits) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.*g", digits, approx);
    const double d = std::strtod(buf, nullptr);
    if (DegToRad(d) == rad) return d;
  }
  return approx;
}

namespace {

void WriteBox(JsonWriter& w, const Box& b) {
  w.BeginObject();
  w.Key("min").NumberArray(b.min.data(), 3);
  w.Key("max").NumberArray(b.max.data(), 3);
  w.EndObject();
}

std::string YamlNum(double x) {
  return FormatNumber(x);
}

double Degrees(double rad) {
  return DegreesAsWritten(rad);
}

Vec3 Degrees(const Vec3& rad) {
  return {Degrees(rad[0]), Degrees(rad[1]), Degrees(rad[2])};
}

std::string YamlVec(const Vec3& v) {
  std::string out("[");  // built by appends: g++ 12 warns falsely on "literal" + string&&
  for (int k = 0; k < 3; ++k) {
    if (k) out += ", ";
    out += YamlNum(v[k]);
  }
  out += ']';
  return out;
}

std::string YamlBox(const Box& b) {
  return "{min: " + YamlVec(b.min) + ", max: " + YamlVec(b.max) + "}";
}

std::string YamlQuote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t') {  // a WKT over several lines (scene.crs)
      out += c == '\n' ? "\\n" : c == '\r' ? "\\r" : "\\t";
      continue;
    }
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

namespace {

// The scene section: meshes, axes, scale, origin, max_edge, relevance.
void WriteResolvedScene(JsonWriter& w, const Scene& sc) {
  w.Key("scene").BeginObject();
  w.Key("mesh").BeginArray();
  for (const auto& m : sc.meshes) w.String(m.string());
  w.EndArray();
  w.Key("up_axis").String(sc.up_axis == UpAxis::kZ ? "z" : "y");
  w.Key("scale").Number(sc.scale);
  if (sc.origin)
    w.Key("origin").NumberArray(sc.origin->data(), 3);
  else
    w.Key("origin").String("auto");
  if (sc.crs)
    w.Key("crs").String(sc.crs->entry);
  else
    w.Key("crs").Null();
  w.Key("two_sided").Bool(sc.app.two_sided);
  w.Key("max_edge").Number(sc.max_edge);
  if (sc.citygml_lod)
    w.Key("citygml_lod").Int(*sc.citygml_lod);
  else
    w.Key("citygml_lod").String("highest");
  w.Key("relevance").BeginArray();
  for (const auto& r : sc.relevance) {
    w.BeginObject();
    w.Key("box");
    WriteBox(w, r.box);
    w.Key("phi").Number(r.phi);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
}

// Every model with its derived center and defaults filled in.
void WriteResolvedModels(JsonWriter& w, const Scene& sc) {
  w.Key("models").BeginObject();
  for (std::size_t i = 0; i < sc.models.size(); ++i) {
    const SensorModel& m = sc.models[i];
    const DerivedRanges& d = sc.ranges[i];
    w.Key(m.name).BeginObject();
    if (i < sc.model_presets.size() && !sc.model_presets[i].entry.empty())
      w.Key("preset").String(sc.model_presets[i].entry);
    const double fov[2] = {Degrees(m.receiver_fov_azimuth), Degrees(m.receiver_fov_elevation)};
    w.Key("receiver_fov_deg").NumberArray(fov, 2);
    if (m.emitter_divergence) {
      const double div[2] = {Degrees((*m.emitter_divergence)[0]),
                             Degrees((*m.emitter_divergence)[1])};
      w.Key("emitter_divergence_deg").NumberArray(div, 2);
    } else {
      w.Key("emitter_divergence_deg").Null();
    }
    w.Key("emitter_baseline").NumberArray(m.emitter_baseline.data(), 3);
    const Vec3 er = Degrees(m.emitter_rotation);
    w.Key("emitter_rotation_deg").NumberArray(er.data(), 3);
    w.Key("pixels").BeginArray().Int(m.width_px).Int(m.height_px).EndArray();
    w.Key("pulse_width_ns").Number(m.pulse_width_s * 1e9);
    w.Key("timer_resolution_ns").Number(m.timer_resolution_s.value_or(m.pulse_width_s) * 1e9);
    w.Key("nominal_range").Number(m.nominal_range);
    w.Key("saturation_range").Number(m.saturation_range);
    w.Key("configuration_range").Number(m.configuration_range);
    w.Key("center").NumberArray(d.center.data(), 3);
    w.Key("depth_render")
        .BeginArray()
        .Int(m.render_width_px ? m.render_width_px : m.width_px)
        .Int(m.render_height_px ? m.render_height_px : m.height_px)
        .EndArray();
    w.Key("samples_per_pixel").Int(m.samples_per_pixel);
    w.EndObject();
  }
  w.EndObject();
}

// The application section, occlusion included.
void WriteResolvedApplication(JsonWriter& w, const Scene& sc) {
  const Application& a = sc.app;
  w.Key("application").BeginObject();
  w.Key("required_resolution").NumberOrNull(a.required_resolution.value_or(kInf));
  w.Key("acceptable_view_angle_deg").Number(Degrees(a.acceptable_view_angle));
  w.Key("decay").Number(a.decay);
  w.Key("coverage_floor").Number(a.coverage_floor);
  w.Key("view_angle").String(a.view_angle == ViewAngleMode::kBoresight ? "boresight" : "ray");
  w.Key("occlusion").BeginObject();
  w.Key("enabled").Bool(a.occlusion_enabled);
  w.Key("emitter").Bool(a.occlusion_emitter);
  w.Key("segment_margin").Number(a.segment_margin);
  w.EndObject();
  w.EndObject();
}

// The sensors with their poses in degrees.
void WriteResolvedSensors(JsonWriter& w, const Scene& sc) {
  w.Key("sensors").BeginArray();
  for (const SensorSpec& s : sc.sensors) {
    w.BeginObject();
    w.Key("model").String(s.model);
    w.Key("position").NumberArray(s.pose.position.data(), 3);
    const Vec3 deg = Degrees(s.pose.euler);
    w.Key("rotation_deg").NumberArray(deg.data(), 3);
    if (s.bounds) {
      w.Key("bounds");
      WriteBox(w, *s.bounds);
    }
    w.Key("fixed").BeginArray();
    for (int k = 0; k < 6; ++k)
      if (s.fixed[k]) w.String(kPoseComponentNames[k]);
    w.EndArray();
    w.EndObject();
  }
  w.EndArray();
}

// The optimize section.
void WriteResolvedOptimize(JsonWriter& w, const Scene& sc) {
  const OptimizeOptions& o = sc.optimize;
  w.Key("optimize").BeginObject();
  w.Key("duration").Number(o.duration);
  w.Key("dt").Number(o.dt);
  w.Key("k_x").Number(o.k_x);
  w.Key("k_phi").Number(o.k_phi);
  w.Key("max_linear_speed").Number(o.max_linear_speed);
  w.Key("max_angular_speed").Number(o.max_angular_speed);
  if (o.bounds) {
    w.Key("bounds");
    WriteBox(w, *o.bounds);
  } else {
    w.Key("bounds").Null();
  }
  if (o.stop_window) {
    w.Key("stop")
        .BeginObject()
        .Key("window")
        .Number(*o.stop_window)
        .Key("rel_tol")
        .Number(o.stop_rel_tol)
        .EndObject();
  } else {
    w.Key("stop").Null();
  }
  w.Key("visibility_refresh_steps").Int(o.visibility_refresh_steps);
  w.Key("step_rule").String(StepRuleName(o.step_rule));
  w.Key("target_covered_fraction").Number(o.target_covered_fraction);
  if (o.max_sensors)
    w.Key("max_sensors").Int(*o.max_sensors);
  else
    w.Key("max_sensors").Null();
  w.Key("refine").Bool(o.refine);
  w.EndObject();
}

// The output section.
void WriteResolvedOutput(JsonWriter& w, const Scene& sc) {
  w.Key("output").BeginObject().Key("heatmap").BeginObject();
  if (sc.heatmap.resolution > 0)
    w.Key("resolution").Number(sc.heatmap.resolution);
  else
    w.Key("resolution").String("auto");
  w.Key("field").String(HeatmapFieldName(sc.heatmap.field));
  w.EndObject();
  if (sc.output_files) {
    w.Key("files").BeginArray();
    for (const std::string& n : *sc.output_files) w.String(n);
    w.EndArray();
  } else {
    w.Key("files").String("all");
  }
  w.Key("coverage_ply").BeginObject();
  w.Key("vertices").String(sc.coverage_ply_shared_vertices ? "shared" : "per_face");
  w.EndObject().EndObject();
}

}  // namespace

std::string ResolvedSceneJson(const Scene& sc) {
  JsonWriter w;
  w.BeginObject();
  WriteResolvedScene(w, sc);
  WriteResolvedModels(w, sc);
  WriteResolvedApplication(w, sc);
  WriteResolvedSensors(w, sc);
  WriteResolvedOptimize(w, sc);
  WriteResolvedOutput(w, sc);
  w.EndObject();
  return w.str();
}

std::string SceneYaml(const Scene& sc, const std::vector<SensorSpec>& sensors,
                      const fs::path& out_dir) {
  std::ostringstream y;
  y << "# Written by flashcov: a complete scene, every default filled in.\n";
  y << "scene:\n  mesh:\n";
  const fs::path out_abs = fs::absolute(out_dir);
  for (const auto& m : sc.meshes) {
    std::error_code ec;
    fs::path rel = fs::relative(fs::absolute(m), out_abs, ec);
    if (ec || rel.empty()) rel = fs::absolute(m);
    y << "    - " << YamlQuote(rel.string()) << "\n";
  }
  y << "  up_axis: " << (sc.up_axis == UpAxis::kZ ? "z" : "y") << "\n";
  y << "  scale: " << YamlNum(sc.scale) << "\n";
  y << "  origin: " << (sc.origin ? YamlVec(*sc.origin) : std::string("auto")) << "\n";
  if (sc.crs) y << "  crs: " << YamlQuote(sc.crs->entry) << "\n";
  y << "  two_sided: " << (sc.app.two_sided ? "true" : "false") << "\n";
  y << "  max_edge: " << YamlNum(sc.max_edge) << "\n";
  y << "  citygml_lod: " << (sc.citygml_lod ? std::to_string(*sc.citygml_lod) : "highest") << "\n";
  if (!sc.relevance.empty()) {
    y << "  relevance:\n";
    for (const auto& r : sc.relevance)
      y << "    - {box: " << YamlBox(r.box) << ", phi: " << YamlNum(r.phi) << "}\n";
  }
  y << "models:\n";
  for (std::size_t i = 0; i < sc.models.size(); ++i) {
    const SensorModel& m = sc.models[i];
    y << "  " << YamlQuote(m.name) << ":\n";
    if (i < sc.model_presets.size() && !sc.model_presets[i].entry.empty())
      y << "    # the values of preset " << YamlQuote(sc.model_presets[i].entry)
        << ", written out\n";
    y << "    receiver_fov_deg: [" << YamlNum(Degrees(m.receiver_fov_azimuth)) << ", "
      << YamlNum(Degrees(m.receiver_fov_elevation)) << "]\n";
    if (m.emitter_divergence)
      y << "    emitter_divergence_deg: [" << YamlNum(Degrees((*m.emitter_divergence)[0])) << ", "
        << YamlNum(Degrees((*m.emitter_divergence)[1])) << "]\n";
    y << "    emitter_baseline: " << YamlVec(m.emitter_baseline) << "\n";
    y << "    emitter_rotation_deg: " << YamlVec(Degrees(m.emitter_rotation)) << "\n";
    y << "    pixels: [" << m.width_px << ", " << m.height_px << "]\n";
    y << "    pulse_width_ns: " << YamlNum(m.pulse_width_s * 1e9) << "\n";
    y << "    timer_resolution_ns: "
      << YamlNum(m.timer_resolution_s.value_or(m.pulse_width_s) * 1e9) << "\n";
    y << "    nominal_range: " << YamlNum(m.nominal_range) << "\n";
    y << "    saturation_range: " << YamlNum(m.saturation_range) << "\n";
    y << "    configuration_range: " << YamlNum(m.configuration_range) << "\n";
    if (m.center) y << "    center: " << YamlVec(*m.center) << "\n";
    if (m.render_width_px)
      y << "    depth_render: [" << m.render_width_px << ", " << m.render_height_px << "]\n";
    y << "    samples_per_pixel: " << m.samples_per_pixel << "\n";
  }
  const Application& a = sc.app;
  y << "application:\n";
  if (a.required_resolution)
    y << "  required_resolution: " << YamlNum(*a.required_resolution) << "\n";
  y << "  acceptable_view_angle_deg: " << YamlNum(Degrees(a.acceptable_view_angle)) << "\n";
  y << "  decay: " << YamlNum(a.decay) << "\n";
  y << "  coverage_floor: " << YamlNum(a.coverage_floor) << "\n";
  y << "  view_angle: " << (a.view_angle == ViewAngleMode::kBoresight ? "boresight" : "ray")
    << "\n";
  y << "  occlusion: {enabled: " << (a.occlusion_enabled ? "true" : "false")
    << ", emitter: " << (a.occlusion_emitter ? "true" : "false")
    << ", segment_margin: " << YamlNum(a.segment_margin) << "}\n";
  y << "sensors:\n";
  for (const SensorSpec& s : sensors) {
    y << "  - {model: " << YamlQuote(s.model) << ", position: " << YamlVec(s.pose.position)
      << ", rotation_deg: " << YamlVec(Degrees(s.pose.euler));
    if (s.bounds) y << ", bounds: " << YamlBox(*s.bounds);
    std::string fixed;
    for (int k = 0; k < 6; ++k)
      if (s.fixed[k]) fixed += std::string(fixed.empty() ? "" : ", ") + kPoseComponentNames[k];
    if (!fixed.empty()) y << ", fixed: [" << fixed << "]";
    y << "}\n";
  }
  const OptimizeOptions& o = sc.optimize;
  y << "optimize:\n";
  y << "  duration: " << YamlNum(o.duration) << "\n  dt: " << YamlNum(o.dt) << "\n";
  y << "  k_x: " << YamlNum(o.k_x) << "\n  k_phi: " << YamlNum(o.k_phi) << "\n";
  y << "  max_linear_speed: " << YamlNum(o.max_linear_speed) << "\n";
  y << "  max_angular_speed: " << YamlNum(o.max_angular_speed) << "\n";
  if (o.bounds) y << "  bounds: " << YamlBox(*o.bounds) << "\n";
  if (o.stop_window)
    y << "  stop: {window: " << YamlNum(*o.stop_window) << ", rel_tol: " << YamlNum(o.stop_rel_tol)
      << "}\n";
  y << "  visibility_refresh_steps: " << o.visibility_refresh_steps << "\n";
  y << "  step_rule: " << StepRuleName(o.step_rule) << "\n";
  y << "output:\n  heatmap: {resolution: "
    << (sc.heatmap.resolution > 0 ? YamlNum(sc.heatmap.resolution) : std::string("auto"))
    << ", field: " << HeatmapFieldName(sc.heatmap.field) << "}\n";
  if (sc.output_files) {
    y << "  files: [";
    for (std::size_t i = 0; i < sc.output_files->size(); ++i)
      y << (i ? ", " : "") << (*sc.output_files)[i];
    y << "]\n";
  }
  if (sc.coverage_ply_shared_vertices) y << "  coverage_ply: {vertices: shared}\n";
  return y.str();
}

}  // namespace flashcov
