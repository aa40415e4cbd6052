#include "engine/scene.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "engine/json.h"
#include "sensors/error.h"

namespace flashcov {
namespace fs = std::filesystem;

namespace {

// A YAML node with its key path, so every error names file, key and line.
class Cursor {
 public:
  Cursor(const std::string& file, YAML::Node node, std::string path)
      : file_(file), node_(std::move(node)), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  const YAML::Node& node() const { return node_; }
  bool IsMap() const { return node_.IsMap(); }
  bool IsSequence() const { return node_.IsSequence(); }
  bool IsScalar() const { return node_.IsScalar(); }
  std::size_t size() const { return node_.size(); }

  [[noreturn]] void Fail(const std::string& reason) const {
    std::string key = path_;
    if (node_.Mark().line >= 0) key += " (line " + std::to_string(node_.Mark().line + 1) + ")";
    throw InputError(file_, key, reason);
  }

  bool Has(const char* key) const { return node_.IsMap() && node_[key]; }
  Cursor Get(const char* key) const {
    return Cursor(file_, node_[key], path_.empty() ? std::string(key) : path_ + "." + key);
  }
  Cursor At(std::size_t i) const {
    return Cursor(file_, node_[i], path_ + "[" + std::to_string(i) + "]");
  }
  Cursor Required(const char* key) const {
    if (!Has(key)) {
      std::string where = path_.empty() ? std::string(key) : path_ + "." + key;
      throw InputError(file_, where, "required key is missing");
    }
    return Get(key);
  }

  void ExpectMap() const {
    if (!node_.IsMap()) Fail("expected a mapping (key: value pairs)");
  }
  // Rejects any key not in `allowed` (a typo must not fall back to a default).
  void AllowOnly(std::initializer_list<const char*> allowed) const {
    ExpectMap();
    std::set<std::string> seen;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!seen.insert(k).second)
        Cursor(file_, kv.first, path_.empty() ? k : path_ + "." + k)
            .Fail("duplicate key '" + k + "'");
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Cursor(file_, kv.first, path_.empty() ? k : path_ + "." + k)
            .Fail("unknown key '" + k + "' (known keys: " + list + ")");
      }
    }
  }

  std::string Str() const {
    if (!node_.IsScalar()) Fail("expected a string");
    return node_.Scalar();
  }
  double Number() const {
    if (!node_.IsScalar()) Fail("expected a number");
    double x;
    try {
      x = node_.as<double>();
    } catch (const YAML::Exception&) {
      Fail("expected a number, got '" + node_.Scalar() + "'");
    }
    if (!std::isfinite(x)) Fail("must be a finite number, got '" + node_.Scalar() + "'");
    return x;
  }
  long long Integer() const {
    const double x = Number();
    if (x != std::floor(x) || std::abs(x) > 1e15)
      Fail("expected an integer, got '" + node_.Scalar() + "'");
    return static_cast<long long>(x);
  }
  bool Bool() const {
    if (!node_.IsScalar()) Fail("expected true or false");
    try {
      return node_.as<bool>();
    } catch (const YAML::Exception&) {
      Fail("expected true or false, got '" + node_.Scalar() + "'");
    }
  }
  std::vector<double> Numbers(std::size_t n) const {
    if (!node_.IsSequence() || node_.size() != n)
      Fail("expected a list of " + std::to_string(n) + " numbers");
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = At(i).Number();
    return v;
  }
  Vec3 Vector3() const {
    const auto v = Numbers(3);
    return {v[0], v[1], v[2]};
  }

 private:
  const std::string& file_;
  YAML::Node node_;
  std::string path_;
};

double PositiveNumber(const Cursor& c) {
  const double x = c.Number();
  if (x <= 0) c.Fail("must be positive, got " + c.node().Scalar());
  return x;
}

int PositiveInt(const Cursor& c) {
  const long long x = c.Integer();
  if (x <= 0 || x > 1'000'000) c.Fail("must be a positive integer, got " + c.node().Scalar());
  return static_cast<int>(x);
}

Box ParseBox(const Cursor& c) {
  Box b;
  if (c.IsSequence()) {  // [[x0, y0, z0], [x1, y1, z1]]
    if (c.size() != 2) c.Fail("expected [[min x, y, z], [max x, y, z]]");
    b.min = c.At(0).Vector3();
    b.max = c.At(1).Vector3();
  } else {
    c.AllowOnly({"min", "max"});
    b.min = c.Required("min").Vector3();
    b.max = c.Required("max").Vector3();
  }
  for (int k = 0; k < 3; ++k)
    if (b.min[k] > b.max[k]) c.Fail("box min exceeds max in component " + std::to_string(k));
  return b;
}

SensorModel ParseModel(const Cursor& c, const std::string& name) {
  c.AllowOnly({"receiver_fov_deg", "emitter_divergence_deg", "emitter_baseline",
               "emitter_rotation_deg", "pixels", "pulse_width_ns", "timer_resolution_ns",
               "nominal_range", "saturation_range", "configuration_range", "center", "depth_render",
               "samples_per_pixel"});
  SensorModel m;
  m.name = name;
  const auto fov = c.Required("receiver_fov_deg").Numbers(2);
  m.receiver_fov_azimuth = DegToRad(fov[0]);
  m.receiver_fov_elevation = DegToRad(fov[1]);
  if (c.Has("emitter_divergence_deg")) {
    const auto div = c.Get("emitter_divergence_deg").Numbers(2);
    m.emitter_divergence = std::array<double, 2>{DegToRad(div[0]), DegToRad(div[1])};
  }
  if (c.Has("emitter_baseline")) m.emitter_baseline = c.Get("emitter_baseline").Vector3();
  if (c.Has("emitter_rotation_deg"))
    m.emitter_rotation = c.Get("emitter_rotation_deg").Vector3() * (kPi / 180.0);
  const Cursor px = c.Required("pixels");
  if (!px.IsSequence() || px.size() != 2) px.Fail("expected [w, h], two positive integers");
  m.width_px = PositiveInt(px.At(0));
  m.height_px = PositiveInt(px.At(1));
  m.pulse_width_s = NsToSeconds(PositiveNumber(c.Required("pulse_width_ns")));
  if (c.Has("timer_resolution_ns"))
    m.timer_resolution_s = NsToSeconds(PositiveNumber(c.Get("timer_resolution_ns")));
  m.nominal_range = PositiveNumber(c.Required("nominal_range"));
  if (c.Has("saturation_range")) m.saturation_range = c.Get("saturation_range").Number();
  if (c.Has("configuration_range")) m.configuration_range = c.Get("configuration_range").Number();
  if (c.Has("center")) m.center = c.Get("center").Vector3();
  if (c.Has("depth_render")) {
    const Cursor dr = c.Get("depth_render");
    if (!dr.IsSequence() || dr.size() != 2) dr.Fail("expected [W, H], two positive integers");
    m.render_width_px = PositiveInt(dr.At(0));
    m.render_height_px = PositiveInt(dr.At(1));
  }
  if (c.Has("samples_per_pixel")) m.samples_per_pixel = PositiveInt(c.Get("samples_per_pixel"));
  return m;
}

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
      c.Get("view_angle").Fail("expected boresight or ray, got '" + v + "'");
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
    if (!found) c.At(i).Fail("unknown pose component '" + s + "' (x, y, z, eta, omega, gamma)");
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
    for (const auto& m : scene.models) names += (names.empty() ? "" : ", ") + m.name;
    c.Get("model").Fail("unknown model '" + s.model + "' (models: " + names + ")");
  }
  s.pose.position = c.Required("position").Vector3();
  s.pose.euler = Vec3::Zero();
  if (c.Has("rotation_deg") && c.Has("look_at"))
    c.Fail("give either rotation_deg or look_at, not both");
  if (c.Has("roll_deg") && !c.Has("look_at")) c.Get("roll_deg").Fail("roll_deg needs look_at");
  if (c.Has("rotation_deg")) s.pose.euler = c.Get("rotation_deg").Vector3() * (kPi / 180.0);
  if (c.Has("look_at")) {
    const Vec3 target = c.Get("look_at").Vector3();
    if ((target - s.pose.position).norm() == 0)
      c.Get("look_at").Fail("look_at equals the position");
    const double roll = c.Has("roll_deg") ? DegToRad(c.Get("roll_deg").Number()) : 0.0;
    s.pose.euler = EulerFromRotation(LookAtRotation(s.pose.position, target, roll));
  }
  if (c.Has("bounds")) s.bounds = ParseBox(c.Get("bounds"));
  if (c.Has("fixed")) s.fixed = ParseFixed(c.Get("fixed"));
  return s;
}

void ParseOptimize(const Cursor& c, Scene& scene, const fs::path& base_dir) {
  c.AllowOnly({"duration", "dt", "k_x", "k_phi", "max_linear_speed", "max_angular_speed", "bounds",
               "stop", "visibility_refresh_steps", "random_init", "candidates", "candidate_grid",
               "target_covered_fraction", "max_sensors", "refine"});
  OptimizeOptions& o = scene.optimize;
  if (c.Has("duration")) o.duration = PositiveNumber(c.Get("duration"));
  if (c.Has("dt")) o.dt = PositiveNumber(c.Get("dt"));
  if (c.Has("k_x")) o.k_x = c.Get("k_x").Number();
  if (c.Has("k_phi")) o.k_phi = c.Get("k_phi").Number();
  if (c.Has("max_linear_speed")) o.max_linear_speed = PositiveNumber(c.Get("max_linear_speed"));
  if (c.Has("max_angular_speed")) o.max_angular_speed = PositiveNumber(c.Get("max_angular_speed"));
  if (c.Has("bounds")) o.bounds = ParseBox(c.Get("bounds"));
  if (c.Has("stop")) {
    const Cursor s = c.Get("stop");
    s.AllowOnly({"window", "rel_tol"});
    o.stop_window = PositiveNumber(s.Required("window"));
    if (s.Has("rel_tol")) o.stop_rel_tol = PositiveNumber(s.Get("rel_tol"));
  }
  if (c.Has("visibility_refresh_steps"))
    o.visibility_refresh_steps = PositiveInt(c.Get("visibility_refresh_steps"));
  if (c.Has("random_init")) {
    const Cursor r = c.Get("random_init");
    r.AllowOnly({"seed", "count", "model", "box", "rotation_deg", "jitter_deg"});
    RandomInit ri;
    if (r.Has("seed")) {
      const long long seed = r.Get("seed").Integer();
      if (seed < 0) r.Get("seed").Fail("must be a non-negative integer");
      ri.seed = static_cast<std::uint64_t>(seed);
    }
    ri.count = PositiveInt(r.Required("count"));
    ri.model = r.Required("model").Str();
    if (scene.ModelIndex(ri.model) < 0) r.Get("model").Fail("unknown model '" + ri.model + "'");
    ri.box = ParseBox(r.Required("box"));
    if (r.Has("rotation_deg")) ri.rotation = r.Get("rotation_deg").Vector3() * (kPi / 180.0);
    if (r.Has("jitter_deg")) {
      ri.jitter = DegToRad(r.Get("jitter_deg").Number());
      if (ri.jitter < 0) r.Get("jitter_deg").Fail("must be >= 0");
    }
    o.random_init = ri;
  }
  if (c.Has("candidates")) {
    o.candidates_entry = c.Get("candidates").Str();
    o.candidates = base_dir / o.candidates_entry;
  }
  if (c.Has("candidate_grid")) {
    const Cursor g = c.Get("candidate_grid");
    g.AllowOnly({"model", "box", "step", "rotations_deg"});
    CandidateGrid grid;
    grid.model = g.Required("model").Str();
    if (scene.ModelIndex(grid.model) < 0) g.Get("model").Fail("unknown model '" + grid.model + "'");
    grid.box = ParseBox(g.Required("box"));
    grid.step = g.Required("step").Vector3();
    for (int k = 0; k < 3; ++k) {
      if (grid.step[k] < 0) g.Get("step").Fail("steps must be >= 0");
      if (grid.step[k] == 0 && grid.box.max[k] > grid.box.min[k])
        g.Get("step").Fail("a zero step needs a flat box in that component");
      if (grid.step[k] > 0 && (grid.box.max[k] - grid.box.min[k]) / grid.step[k] > 10000)
        g.Get("step").Fail("too many grid positions");
    }
    const Cursor r = g.Required("rotations_deg");
    if (!r.IsSequence() || r.size() == 0)
      r.Fail("expected a non-empty list of [eta, omega, gamma]");
    for (std::size_t i = 0; i < r.size(); ++i)
      grid.rotations.push_back(r.At(i).Vector3() * (kPi / 180.0));
    o.candidate_grid = grid;
  }
  if (c.Has("target_covered_fraction")) {
    o.target_covered_fraction = c.Get("target_covered_fraction").Number();
    if (o.target_covered_fraction <= 0 || o.target_covered_fraction > 1)
      c.Get("target_covered_fraction").Fail("must lie in (0, 1]");
  }
  if (c.Has("max_sensors")) o.max_sensors = PositiveInt(c.Get("max_sensors"));
  if (c.Has("refine")) o.refine = c.Get("refine").Bool();
  if (o.k_x < 0) c.Get("k_x").Fail("must be >= 0");
  if (o.k_phi < 0) c.Get("k_phi").Fail("must be >= 0");
}

void ParseOutput(const Cursor& c, Scene& scene) {
  c.AllowOnly({"heatmap"});
  if (!c.Has("heatmap")) return;
  const Cursor h = c.Get("heatmap");
  h.AllowOnly({"resolution", "field"});
  if (h.Has("resolution")) {
    const Cursor r = h.Get("resolution");
    if (r.IsScalar() && r.node().Scalar() == "auto")
      scene.heatmap.resolution = 0;
    else
      scene.heatmap.resolution = PositiveNumber(r);
  }
  if (h.Has("field")) {
    const std::string f = h.Get("field").Str();
    const std::optional<HeatmapField> field = HeatmapFieldFromName(f);
    if (!field)
      h.Get("field").Fail("expected coverage, covered, k, sensor or reason, got '" + f + "'");
    scene.heatmap.field = *field;
  }
}

void ParseSceneSection(const Cursor& c, Scene& scene, const fs::path& base_dir, bool check_files) {
  c.AllowOnly({"mesh", "up_axis", "scale", "origin", "two_sided", "max_edge", "relevance"});
  const Cursor mesh = c.Required("mesh");
  std::vector<Cursor> entries;
  if (mesh.IsSequence()) {
    if (mesh.size() == 0) mesh.Fail("the mesh list is empty");
    for (std::size_t i = 0; i < mesh.size(); ++i) entries.push_back(mesh.At(i));
  } else {
    entries.push_back(mesh);
  }
  for (const Cursor& e : entries) {
    const std::string name = e.Str();
    const fs::path p = fs::path(name).is_absolute() ? fs::path(name) : base_dir / name;
    std::error_code ec;
    if (check_files && !fs::is_regular_file(p, ec))
      e.Fail("mesh file '" + p.string() + "' does not exist or is not a file");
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
      c.Get("up_axis").Fail("expected z or y, got '" + u + "'");
  }
  if (c.Has("scale")) scene.scale = PositiveNumber(c.Get("scale"));
  if (c.Has("origin")) {
    const Cursor o = c.Get("origin");
    if (o.IsScalar() && o.node().Scalar() == "auto")
      scene.origin.reset();
    else
      scene.origin = o.Vector3();
  }
  if (c.Has("two_sided")) scene.app.two_sided = c.Get("two_sided").Bool();
  if (c.Has("max_edge")) {
    scene.max_edge = c.Get("max_edge").Number();
    if (scene.max_edge < 0) c.Get("max_edge").Fail("must be >= 0 (0 = no subdivision)");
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

const char* HeatmapFieldName(HeatmapField f) {
  switch (f) {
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
  return "coverage";
}

std::optional<HeatmapField> HeatmapFieldFromName(const std::string& name) {
  for (HeatmapField v : {HeatmapField::kCoverage, HeatmapField::kCovered, HeatmapField::kK,
                         HeatmapField::kSensor, HeatmapField::kReason})
    if (name == HeatmapFieldName(v)) return v;
  return std::nullopt;
}

Mat3 LookAtRotation(const Vec3& position, const Vec3& look_at, double roll) {
  // CONTRACT: z = normalize(look_at − position); x = normalize(z × Ẑ), or X̂ when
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
Scene ParseSceneUnchecked(const std::string& text, const fs::path& file_label,
                          const fs::path& base_dir, const SceneLoadOptions& options,
                          bool check_mesh_files);
}  // namespace

Scene ParseScene(const std::string& text, const fs::path& file_label, const fs::path& base_dir,
                 const SceneLoadOptions& options, bool check_mesh_files) {
  try {
    return ParseSceneUnchecked(text, file_label, base_dir, options, check_mesh_files);
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp throws beyond the checks above (a mapping used as a key, ...).
    throw InputError(file_label.string(), "line " + std::to_string(e.mark.line + 1),
                     "unexpected YAML structure: " + e.msg);
  }
}

namespace {
Scene ParseSceneUnchecked(const std::string& text, const fs::path& file_label,
                          const fs::path& base_dir, const SceneLoadOptions& options,
                          bool check_mesh_files) {
  const std::string file = file_label.string();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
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
  for (const auto& kv : models.node()) {
    const std::string name = kv.first.as<std::string>();
    scene.models.push_back(ParseModel(models.Get(name.c_str()), name));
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
    if (s.size() > 65534) s.Fail("more than 65534 sensors");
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
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "cannot open the scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  fs::path base = file.parent_path();
  if (base.empty()) base = ".";
  return ParseScene(ss.str(), file, base, options);
}

std::vector<SensorSpec> LoadCandidates(const fs::path& file, const Scene& scene) {
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(name, "", "cannot open the candidates file");
  std::stringstream ss;
  ss << in.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(ss.str());
  } catch (const YAML::Exception& e) {
    throw InputError(name, "line " + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
  const Cursor top(name, root, "");
  top.AllowOnly({"sensors"});
  const Cursor s = top.Required("sensors");
  if (!s.IsSequence() || s.size() == 0) s.Fail("expected a non-empty list of candidate poses");
  std::vector<SensorSpec> out;
  for (std::size_t i = 0; i < s.size(); ++i) out.push_back(ParseSensor(s.At(i), scene));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writing scenes back out.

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

std::string YamlVec(const Vec3& v, double factor = 1.0) {
  std::string out("[");  // built by appends: g++ 12 warns falsely on "literal" + string&&
  for (int k = 0; k < 3; ++k) {
    if (k) out += ", ";
    out += YamlNum(v[k] * factor);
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
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string ResolvedSceneJson(const Scene& sc) {
  JsonWriter w;
  w.BeginObject();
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
  w.Key("two_sided").Bool(sc.app.two_sided);
  w.Key("max_edge").Number(sc.max_edge);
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
  w.Key("models").BeginObject();
  for (std::size_t i = 0; i < sc.models.size(); ++i) {
    const SensorModel& m = sc.models[i];
    const DerivedRanges& d = sc.ranges[i];
    w.Key(m.name).BeginObject();
    const double fov[2] = {RadToDeg(m.receiver_fov_azimuth), RadToDeg(m.receiver_fov_elevation)};
    w.Key("receiver_fov_deg").NumberArray(fov, 2);
    if (m.emitter_divergence) {
      const double div[2] = {RadToDeg((*m.emitter_divergence)[0]),
                             RadToDeg((*m.emitter_divergence)[1])};
      w.Key("emitter_divergence_deg").NumberArray(div, 2);
    } else {
      w.Key("emitter_divergence_deg").Null();
    }
    w.Key("emitter_baseline").NumberArray(m.emitter_baseline.data(), 3);
    const Vec3 er = m.emitter_rotation * (180.0 / kPi);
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
  const Application& a = sc.app;
  w.Key("application").BeginObject();
  w.Key("required_resolution").NumberOrNull(a.required_resolution.value_or(kInf));
  w.Key("acceptable_view_angle_deg").Number(RadToDeg(a.acceptable_view_angle));
  w.Key("decay").Number(a.decay);
  w.Key("coverage_floor").Number(a.coverage_floor);
  w.Key("view_angle").String(a.view_angle == ViewAngleMode::kBoresight ? "boresight" : "ray");
  w.Key("occlusion").BeginObject();
  w.Key("enabled").Bool(a.occlusion_enabled);
  w.Key("emitter").Bool(a.occlusion_emitter);
  w.Key("segment_margin").Number(a.segment_margin);
  w.EndObject();
  w.EndObject();
  w.Key("sensors").BeginArray();
  for (const SensorSpec& s : sc.sensors) {
    w.BeginObject();
    w.Key("model").String(s.model);
    w.Key("position").NumberArray(s.pose.position.data(), 3);
    const Vec3 deg = s.pose.euler * (180.0 / kPi);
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
  w.Key("target_covered_fraction").Number(o.target_covered_fraction);
  if (o.max_sensors)
    w.Key("max_sensors").Int(*o.max_sensors);
  else
    w.Key("max_sensors").Null();
  w.Key("refine").Bool(o.refine);
  w.EndObject();
  w.Key("output").BeginObject().Key("heatmap").BeginObject();
  if (sc.heatmap.resolution > 0)
    w.Key("resolution").Number(sc.heatmap.resolution);
  else
    w.Key("resolution").String("auto");
  w.Key("field").String(HeatmapFieldName(sc.heatmap.field));
  w.EndObject().EndObject();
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
  y << "  two_sided: " << (sc.app.two_sided ? "true" : "false") << "\n";
  y << "  max_edge: " << YamlNum(sc.max_edge) << "\n";
  if (!sc.relevance.empty()) {
    y << "  relevance:\n";
    for (const auto& r : sc.relevance)
      y << "    - {box: " << YamlBox(r.box) << ", phi: " << YamlNum(r.phi) << "}\n";
  }
  y << "models:\n";
  for (std::size_t i = 0; i < sc.models.size(); ++i) {
    const SensorModel& m = sc.models[i];
    y << "  " << YamlQuote(m.name) << ":\n";
    y << "    receiver_fov_deg: [" << YamlNum(RadToDeg(m.receiver_fov_azimuth)) << ", "
      << YamlNum(RadToDeg(m.receiver_fov_elevation)) << "]\n";
    if (m.emitter_divergence)
      y << "    emitter_divergence_deg: [" << YamlNum(RadToDeg((*m.emitter_divergence)[0])) << ", "
        << YamlNum(RadToDeg((*m.emitter_divergence)[1])) << "]\n";
    y << "    emitter_baseline: " << YamlVec(m.emitter_baseline) << "\n";
    y << "    emitter_rotation_deg: " << YamlVec(m.emitter_rotation, 180.0 / kPi) << "\n";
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
  y << "  acceptable_view_angle_deg: " << YamlNum(RadToDeg(a.acceptable_view_angle)) << "\n";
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
      << ", rotation_deg: " << YamlVec(s.pose.euler, 180.0 / kPi);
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
  y << "output:\n  heatmap: {resolution: "
    << (sc.heatmap.resolution > 0 ? YamlNum(sc.heatmap.resolution) : std::string("auto"))
    << ", field: " << HeatmapFieldName(sc.heatmap.field) << "}\n";
  return y.str();
}

}  // namespace flashcov
