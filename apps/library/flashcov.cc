// The C++ API (include/flashcov/flashcov.h) over the engine: each call runs in a task arena of
// its own with its cancellation flag (RunInArena), and turns the engine's errors into the API's.
#include "flashcov/flashcov.h"

#include <yaml-cpp/yaml.h>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <cmath>
#include <filesystem>
#include <mutex>

#include "engine/base/cancel.h"
#include "engine/base/json.h"
#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/coverage/setup_check.h"
#include "engine/images/depth.h"
#include "engine/images/heatmap.h"
#include "engine/optimize/optimizer.h"
#include "engine/output/output.h"
#include "engine/world/scene_node.h"
#include "engine/world/scene_yaml.h"
#include "sensors/error.h"

namespace flashcov::api {

namespace detail {

// A scene and what was found at load. `mutex` guards the sensors' poses, which SetPoses
// changes while other calls read them (they take a copy first).
struct SceneState {
  std::string label;
  std::string title;  // the maps' title: the scene file's name, or the label
  std::unique_ptr<Session> session;
  std::string summary;
  std::vector<std::string> warnings;
  mutable std::mutex mutex;
  // The per-point arrays of evaluations that are gone, for the next evaluation to write into
  // (EvaluateOptions::recycle): a loop of evaluations reuses two sets of pages instead of
  // asking the allocator for fresh ones each time, whose high-water mark would creep up.
  mutable std::mutex pool_mutex;
  mutable std::vector<PointResults> pool;
  static constexpr std::size_t kPoolSize = 2;

  // glibc keeps freed memory in its arenas for reuse (one per thread that allocated), and
  // after the first big free it stops returning big blocks at once: a program that loads
  // scene after scene would hold several scenes' worth. The world is freed here, so give the
  // free pages back.
  ~SceneState() {
    session.reset();
#ifdef __GLIBC__
    malloc_trim(0);
#endif
  }

  std::vector<SensorSpec> Sensors() const {
    const std::lock_guard<std::mutex> lock(mutex);
    return session->scene.sensors;
  }
  // A copy of the parsed scene with the current sensors (for calls that read scene.sensors).
  flashcov::Scene SceneNow() const {
    const std::lock_guard<std::mutex> lock(mutex);
    return session->scene;
  }
};

// One evaluation of `sensors` in the world of `scene`.
struct EvaluationState {
  std::shared_ptr<const SceneState> scene;  // null for an empty Evaluation
  std::vector<SensorSpec> sensors;          // file frame
  std::vector<PlacedSensor> placed;         // local frame
  flashcov::Evaluation ev;
  std::vector<Vec6> gradient;               // the engine's (report.json)
  std::vector<PoseGradient> pose_gradient;  // the same numbers, the API's type

  EvaluationState() = default;
  EvaluationState(const EvaluationState&) = delete;
  EvaluationState& operator=(const EvaluationState&) = delete;
  // Nothing can read this evaluation's arrays any more (a numpy view keeps its owner alive):
  // they go to the scene's pool.
  ~EvaluationState() {
    if (!scene) return;
    const std::lock_guard<std::mutex> lock(scene->pool_mutex);
    if (scene->pool.size() < SceneState::kPoolSize) scene->pool.push_back(std::move(ev.points));
  }
};

}  // namespace detail

namespace {

using detail::EvaluationState;
using detail::SceneState;

// The engine's errors as the API's; anything else (a bug, out of memory) passes unchanged.
template <class F>
auto Translated(const F& f) {
  try {
    return f();
  } catch (const flashcov::InputError& e) {
    throw InputError(e.file(), e.key(), e.reason());
  } catch (const flashcov::Cancelled&) {
    throw Cancelled();
  }
}

// f() in the call's own arena with its cancellation flag, its errors translated.
template <class F>
void Run(const CallOptions& call, const F& f) {
  if (call.threads < 0)
    throw InputError("", "threads", "must be a positive number of threads (0: all cores)");
  Translated([&] {
    RunInArena(call.threads, call.cancel ? &call.cancel->flag() : nullptr, f);
    return 0;
  });
}

YAML::Node ToYaml(const Node& n) {
  switch (n.kind()) {
    case Node::Kind::kNull:
      return YAML::Node(YAML::NodeType::Null);
    case Node::Kind::kScalar:
      return YAML::Node(n.scalar());
    case Node::Kind::kList: {
      YAML::Node list(YAML::NodeType::Sequence);
      for (const Node& item : n.items()) list.push_back(ToYaml(item));
      return list;
    }
    case Node::Kind::kMap: {
      YAML::Node map(YAML::NodeType::Map);
      for (const auto& [key, value] : n.entries()) map.force_insert(key, ToYaml(value));
      return map;
    }
  }
  return YAML::Node();
}

Pose PoseOf(const SensorSpec& s) {
  return {s.pose.position.x(),
          s.pose.position.y(),
          s.pose.position.z(),
          DegreesAsWritten(s.pose.euler.x()),
          DegreesAsWritten(s.pose.euler.y()),
          DegreesAsWritten(s.pose.euler.z())};
}

std::vector<Pose> PosesOf(const std::vector<SensorSpec>& sensors) {
  std::vector<Pose> out;
  out.reserve(sensors.size());
  for (const SensorSpec& s : sensors) out.push_back(PoseOf(s));
  return out;
}

// The summary and warnings of `flashcov validate` for a freshly opened scene.
void CheckAtLoad(SceneState& st) {
  const Session& s = *st.session;
  const SetupCheck check = CheckSetup(s.scene, s.world, s.rays.get());
  st.summary = check.Summary();
  st.warnings = s.world.warnings;
  st.warnings.insert(st.warnings.end(), check.warnings.begin(), check.warnings.end());
}

SessionOptions LibrarySessionOptions(const CallOptions& call) {
  SessionOptions so;
  so.load.allow_no_sensors = true;  // optimize may start without (random_init, candidates)
  so.need_rays = true;              // occlusion, depth images and maps
  so.threads = call.threads;
  return so;
}

void RequireSensors(const SceneState& st, const std::vector<SensorSpec>& sensors) {
  if (sensors.empty())
    throw flashcov::InputError(st.label, "sensors",
                               "the scene has no sensors (only optimize with random_init or "
                               "candidates may start without)");
}

// The evaluation of `sensors` as `flashcov evaluate` makes it (occlusion as the scene says).
std::shared_ptr<EvaluationState> EvaluateSensors(const std::shared_ptr<const SceneState>& st,
                                                 std::vector<SensorSpec> sensors,
                                                 const EvaluateOptions& options) {
  auto e = std::make_shared<EvaluationState>();
  e->scene = st;
  e->sensors = std::move(sensors);
  const Session& s = *st->session;
  const Evaluator evaluator = s.MakeEvaluator();
  e->placed = PlaceSensors(e->sensors, s.world);
  flashcov::EvaluateOptions eo;
  eo.occlusion = s.scene.app.occlusion_enabled && options.occlusion;
  PointResults recycled;
  {
    const std::lock_guard<std::mutex> lock(st->pool_mutex);
    if (!st->pool.empty()) {
      recycled = std::move(st->pool.back());
      st->pool.pop_back();
    }
  }
  eo.recycle = &recycled;
  e->ev = evaluator.Evaluate(e->placed, eo);
  if (options.gradient) {
    e->gradient = evaluator.Gradient(e->placed, e->ev.points);
    for (const Vec6& g : e->gradient)
      e->pose_gradient.push_back({g[0], g[1], g[2], g[3], g[4], g[5]});
  }
  return e;
}

const EvaluationState& Empty() {
  static const EvaluationState empty;
  return empty;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* Version() {
  return FLASHCOV_VERSION;
}

InputError::InputError(std::string file, std::string key, std::string reason)
    : std::invalid_argument(flashcov::InputError(file, key, reason).what()),
      file_(std::move(file)),
      key_(std::move(key)),
      reason_(std::move(reason)) {}

Node Node::Scalar(std::string text) {
  Node n;
  n.kind_ = Kind::kScalar;
  n.scalar_ = std::move(text);
  return n;
}
Node Node::Number(double x) {
  if (std::isnan(x)) return Scalar(".nan");
  if (std::isinf(x)) return Scalar(x > 0 ? ".inf" : "-.inf");
  return Scalar(FormatNumber(x));
}
Node Node::Integer(long long x) {
  return Scalar(std::to_string(x));
}
Node Node::Bool(bool b) {
  return Scalar(b ? "true" : "false");
}
Node Node::List(std::vector<Node> items) {
  Node n;
  n.kind_ = Kind::kList;
  n.items_ = std::move(items);
  return n;
}
Node Node::Map(std::vector<std::pair<std::string, Node>> entries) {
  Node n;
  n.kind_ = Kind::kMap;
  n.entries_ = std::move(entries);
  return n;
}
Node& Node::Append(Node item) {
  if (kind_ != Kind::kList) throw std::logic_error("flashcov::api::Node::Append on a non-list");
  items_.push_back(std::move(item));
  return *this;
}
Node& Node::Add(std::string key, Node value) {
  if (kind_ != Kind::kMap) throw std::logic_error("flashcov::api::Node::Add on a non-mapping");
  entries_.emplace_back(std::move(key), std::move(value));
  return *this;
}

namespace {
Node FromYamlNode(const YAML::Node& y) {
  if (y.IsScalar()) return Node::Scalar(y.Scalar());
  if (y.IsSequence()) {
    Node list = Node::List();
    for (const YAML::Node& item : y) list.Append(FromYamlNode(item));
    return list;
  }
  if (y.IsMap()) {
    Node map = Node::Map();
    for (const auto& kv : y) {
      if (!kv.first.IsScalar())
        throw flashcov::InputError("", "line " + std::to_string(kv.first.Mark().line + 1),
                                   "unexpected YAML structure: a key that is not a scalar");
      map.Add(kv.first.Scalar(), FromYamlNode(kv.second));
    }
    return map;
  }
  return Node();
}
}  // namespace

Node Node::FromYaml(const std::string& text, const std::string& label) {
  return Translated([&] {
    try {
      return FromYamlNode(scene_yaml::LoadYaml(text, label));
    } catch (const flashcov::InputError& e) {
      throw flashcov::InputError(label, e.key(), e.reason());
    }
  });
}

std::vector<std::string> ReasonNames() {
  std::vector<std::string> names;
  for (int r = 0; r < kReasonCount; ++r) names.emplace_back(ReasonName(static_cast<Reason>(r)));
  return names;
}

std::string ModelJson(const Node& model, const Node& application, std::optional<double> depth,
                      const std::string& name, const std::string& label) {
  return Translated([&] {
    // Depths beyond the world's coordinate limit make resolutions without meaning (or inf);
    // `flashcov model --depth` has the same range.
    if (depth && !(*depth > 0 && *depth <= scene_yaml::kMaxCoordinate))
      throw flashcov::InputError(label, "depth",
                                 "must lie in (0, 1e7] m, got " + FormatNumber(*depth));
    Node root = Node::Map();
    root.Add("scene", Node::Map({{"mesh", Node::Scalar(label)}}));
    root.Add("models", Node::Map({{name, model}}));
    root.Add("application", application.kind() == Node::Kind::kNull
                                ? Node::Map({{"acceptable_view_angle_deg", Node::Integer(90)}})
                                : application);
    const flashcov::Scene sc =
        ParseSceneNode(ToYaml(root), label, std::filesystem::current_path(),
                       SceneLoadOptions{.allow_no_sensors = true}, /*check_mesh_files=*/false);
    JsonWriter w;
    WriteModelIntrinsics(w, sc.models[0], sc.ranges[0], depth);
    return w.str();
  });
}

// ---------------------------------------------------------------------------------------------
// Evaluation

Evaluation::Evaluation() = default;
Evaluation::Evaluation(std::shared_ptr<const EvaluationState> state) : state_(std::move(state)) {}

namespace {
const EvaluationState& StateOf(const std::shared_ptr<const EvaluationState>& p) {
  return p ? *p : Empty();
}
// The scene of an evaluation, for the calls that need its world.
const SceneState& SceneOf(const EvaluationState& e) {
  if (!e.scene) throw std::logic_error("flashcov::api::Evaluation: an empty evaluation");
  return *e.scene;
}
void RequireSize(std::size_t got, std::size_t want, const char* what) {
  if (got != want)
    throw std::length_error(std::string("flashcov::api::Evaluation::") + what + ": room for " +
                            std::to_string(got) + " values, need " + std::to_string(want));
}
}  // namespace

double Evaluation::H() const {
  return StateOf(state_).ev.H;
}
double Evaluation::H_normalized() const {
  return StateOf(state_).ev.H_normalized;
}
double Evaluation::total_area() const {
  return StateOf(state_).ev.total_area;
}
double Evaluation::weighted_area() const {
  return StateOf(state_).ev.weighted_area;
}
double Evaluation::covered_area() const {
  return StateOf(state_).ev.covered_area;
}
double Evaluation::covered_fraction() const {
  return StateOf(state_).ev.covered_fraction;
}
std::uint64_t Evaluation::rays_cast() const {
  return StateOf(state_).ev.rays_cast;
}
std::vector<double> Evaluation::k_histogram() const {
  return StateOf(state_).ev.k_histogram;
}
std::vector<double> Evaluation::area_by_reason() const {
  const auto& a = StateOf(state_).ev.area_by_reason;
  return {a.begin(), a.end()};
}
std::vector<SensorResult> Evaluation::sensors() const {
  std::vector<SensorResult> out;
  for (const SensorSummary& s : StateOf(state_).ev.sensors)
    out.push_back({s.covered_area, s.cell_area, s.cell_H});
  return out;
}
std::vector<Pose> Evaluation::poses() const {
  return PosesOf(StateOf(state_).sensors);
}
const std::vector<PoseGradient>& Evaluation::gradient() const {
  return StateOf(state_).pose_gradient;
}
std::string Evaluation::ReportJson() const {
  const EvaluationState& e = StateOf(state_);
  const Session& s = *SceneOf(e).session;
  return flashcov::ReportJson(s.scene, s.world, e.sensors, e.ev, e.gradient);
}
std::string Evaluation::PerPointCsv() const {
  const EvaluationState& e = StateOf(state_);
  const Session& s = *SceneOf(e).session;
  return flashcov::PerPointCsv(s.scene, s.world, e.placed, e.ev);
}

std::size_t Evaluation::size() const {
  return StateOf(state_).ev.points.coverage.size();
}
std::span<const double> Evaluation::coverage() const {
  const auto& v = StateOf(state_).ev.points.coverage;
  return {v.data(), v.size()};
}
std::span<const std::uint16_t> Evaluation::k() const {
  const auto& v = StateOf(state_).ev.points.k;
  return {v.data(), v.size()};
}
std::span<const std::uint8_t> Evaluation::reason() const {
  const auto& v = StateOf(state_).ev.points.reason;
  return {v.data(), v.size()};
}
std::span<const double> Evaluation::areas() const {
  const EvaluationState& e = StateOf(state_);
  if (!e.scene) return {};
  const auto& v = e.scene->session->world.points.area;
  return {v.data(), v.size()};
}
void Evaluation::BestSensors(std::span<std::int32_t> out) const {
  const EvaluationState& e = StateOf(state_);
  RequireSize(out.size(), size(), "BestSensors");
  for (std::size_t t = 0; t < out.size(); ++t) out[t] = e.ev.points.Best(t);
}
void Evaluation::Centroids(std::span<double> out) const {
  const EvaluationState& e = StateOf(state_);
  RequireSize(out.size(), 3 * size(), "Centroids");
  if (out.empty()) return;
  const World& w = SceneOf(e).session->world;
  for (std::size_t t = 0; t < size(); ++t) {
    const Vec3 c = w.ToFile(w.points.Centroid(t));
    out[3 * t] = c.x(), out[3 * t + 1] = c.y(), out[3 * t + 2] = c.z();
  }
}
void Evaluation::Normals(std::span<double> out) const {
  const EvaluationState& e = StateOf(state_);
  RequireSize(out.size(), 3 * size(), "Normals");
  if (out.empty()) return;
  const TaskPoints& tp = SceneOf(e).session->world.points;
  for (std::size_t t = 0; t < size(); ++t)
    out[3 * t] = tp.nx[t], out[3 * t + 1] = tp.ny[t], out[3 * t + 2] = tp.nz[t];
}
void Evaluation::InputFaces(std::span<std::uint32_t> mesh, std::span<std::uint64_t> face) const {
  const EvaluationState& e = StateOf(state_);
  RequireSize(mesh.size(), size(), "InputFaces");
  RequireSize(face.size(), size(), "InputFaces");
  if (mesh.empty()) return;
  InputFacesOfPoints(SceneOf(e).session->world, mesh.data(), face.data());
}

// ---------------------------------------------------------------------------------------------
// Scene

Scene::Scene(std::shared_ptr<SceneState> state) : state_(std::move(state)) {}
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;
Scene::~Scene() = default;

Scene Scene::Load(const std::string& file, const CallOptions& call) {
  auto st = std::make_shared<SceneState>();
  st->label = file;
  st->title = std::filesystem::path(file).filename().string();
  Run(call, [&] {
    st->session = OpenSession(file, LibrarySessionOptions(call));
    CheckAtLoad(*st);
  });
  return Scene(std::move(st));
}

namespace {

// The vertex index of faces[i], checked against the vertex count.
std::uint32_t FaceIndex(const std::string& label, std::span<const std::int64_t> faces,
                        std::size_t i, std::size_t n_vertices) {
  const std::int64_t v = faces[i];
  if (v < 0 || static_cast<std::uint64_t>(v) >= n_vertices)
    throw flashcov::InputError(
        label, "faces[" + std::to_string(i / 3) + "][" + std::to_string(i % 3) + "]",
        "vertex index " + std::to_string(v) + " out of range: " + std::to_string(n_vertices) +
            " vertices");
  return static_cast<std::uint32_t>(v);
}

// The arrays as the mesh readers give a mesh (RawMesh), checked.
RawMesh MeshFromArrays(const std::string& label, std::span<const double> vertices,
                       std::span<const std::int64_t> faces) {
  if (vertices.size() % 3 != 0)
    throw flashcov::InputError(label, "vertices", "expected 3 coordinates per vertex");
  if (faces.size() % 3 != 0)
    throw flashcov::InputError(label, "faces", "expected 3 vertex indices per face");
  if (faces.empty()) throw flashcov::InputError(label, "faces", "the mesh has no faces");
  const std::size_t n_vertices = vertices.size() / 3;
  if (n_vertices > 0xFFFFFFF0ull)
    throw flashcov::InputError(label, "vertices", "too many vertices (more than 2^32)");
  RawMesh mesh;
  ReserveLarge(mesh.positions, vertices.size());
  mesh.positions.assign(vertices.begin(), vertices.end());
  ReserveLarge(mesh.triangles, faces.size());
  for (std::size_t i = 0; i < faces.size(); ++i)
    mesh.triangles.push_back(FaceIndex(label, faces, i, n_vertices));
  return mesh;
}

// `root` with scene.mesh naming the arrays (the parser wants a mesh; no file is read).
YAML::Node RootWithArrays(const std::string& label, const Node& root, const std::string& mesh) {
  if (root.kind() != Node::Kind::kMap)
    throw flashcov::InputError(label, "", "expected a mapping with models, application, sensors");
  YAML::Node y = ToYaml(root);
  if (!y["scene"]) y["scene"] = YAML::Node(YAML::NodeType::Map);
  YAML::Node scene = y["scene"];
  if (scene.IsMap() && scene["mesh"])
    throw flashcov::InputError(label, "scene.mesh",
                               "not with vertices and faces: the arrays are the mesh");
  if (scene.IsMap()) scene["mesh"] = mesh;
  return y;
}

}  // namespace

Scene Scene::FromArrays(std::span<const double> vertices, std::span<const std::int64_t> faces,
                        const Node& root, const std::string& label, const CallOptions& call) {
  auto st = std::make_shared<SceneState>();
  st->label = label;
  st->title = label;
  Run(call, [&] {
    const std::string mesh_name = "vertices/faces";
    const YAML::Node y = RootWithArrays(label, root, mesh_name);
    flashcov::Scene scene = ParseSceneNode(y, label, std::filesystem::current_path(),
                                           SceneLoadOptions{.allow_no_sensors = true},
                                           /*check_mesh_files=*/false);
    std::vector<RawMesh> meshes;
    meshes.push_back(MeshFromArrays(label, vertices, faces));
    st->session =
        OpenSession(std::move(scene), std::move(meshes), {mesh_name}, LibrarySessionOptions(call));
    CheckAtLoad(*st);
  });
  return Scene(std::move(st));
}

const std::string& Scene::label() const {
  return state_->label;
}
std::size_t Scene::sensor_count() const {
  const std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->session->scene.sensors.size();
}
std::size_t Scene::task_point_count() const {
  return state_->session->world.points.size();
}
const std::string& Scene::summary() const {
  return state_->summary;
}
const std::vector<std::string>& Scene::warnings() const {
  return state_->warnings;
}

std::vector<Pose> Scene::poses() const {
  return PosesOf(state_->Sensors());
}

void Scene::SetPoses(std::span<const Pose> poses) {
  Translated([&] {
    const std::string& label = state_->label;
    const std::size_t n = sensor_count();
    if (poses.size() != n)
      throw flashcov::InputError(label, "poses_deg",
                                 "expected " + std::to_string(n) + " poses (one per sensor), got " +
                                     std::to_string(poses.size()));
    const std::vector<SensorSpec> current = state_->Sensors();
    std::vector<flashcov::Pose> parsed;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      YAML::Node six(YAML::NodeType::Sequence);
      for (const double x : poses[i]) six.push_back(ToYaml(Node::Number(x)));
      parsed.push_back(ParsePoseNode(six, label, "poses_deg[" + std::to_string(i) + "]"));
      // An angle given as poses() reports it keeps its radians: not every angle (one from
      // look_at) has degrees that convert back to it exactly.
      const Pose now = PoseOf(current[i]);
      for (int k = 0; k < 3; ++k)
        if (poses[i][3 + k] == now[3 + k]) parsed[i].euler[k] = current[i].pose.euler[k];
    }
    const std::lock_guard<std::mutex> lock(state_->mutex);
    for (std::size_t i = 0; i < n; ++i) state_->session->scene.sensors[i].pose = parsed[i];
    return 0;
  });
}

Evaluation Scene::Evaluate(const EvaluateOptions& options, const CallOptions& call) const {
  std::shared_ptr<EvaluationState> e;
  Run(call, [&] {
    std::vector<SensorSpec> sensors = state_->Sensors();
    RequireSensors(*state_, sensors);
    e = EvaluateSensors(state_, std::move(sensors), options);
  });
  return Evaluation(std::move(e));
}

namespace {

std::vector<std::string> TrajectoryColumns(std::size_t n_sensors) {
  std::vector<std::string> columns = {"t", "H", "H_normalized", "covered_fraction"};
  for (std::size_t i = 0; i < n_sensors; ++i)
    for (const char* c : kPoseComponentNames) columns.push_back(c + ("_" + std::to_string(i)));
  return columns;
}

// trajectory.csv's columns (angles in radians, as the file has them).
Table TrajectoryTable(const std::vector<TrajectoryRow>& rows, std::size_t n_sensors) {
  Table t;
  t.columns = TrajectoryColumns(n_sensors);
  t.values.assign(t.columns.size(), {});
  for (const TrajectoryRow& r : rows) {
    std::size_t c = 0;
    for (const double x : {r.t, r.H, r.H_normalized, r.covered_fraction})
      t.values[c++].push_back(x);
    for (const flashcov::Pose& p : r.poses) {
      for (int k = 0; k < 3; ++k) t.values[c++].push_back(p.position[k]);
      for (int k = 0; k < 3; ++k) t.values[c++].push_back(p.euler[k]);
    }
  }
  return t;
}

Table GreedyTable(const GreedyResult& g) {
  Table t;
  t.columns = {"count", "covered_fraction", "H", "added", "covered_weighted_fraction"};
  t.values.assign(5, {});
  for (const GreedyRow& r : g.rows) {
    t.values[0].push_back(r.count);
    t.values[1].push_back(r.covered_fraction);
    t.values[2].push_back(r.H);
    t.values[3].push_back(r.added);
    t.values[4].push_back(r.covered_weighted_fraction);
  }
  return t;
}

// `flashcov optimize`'s check of the control law's steps: within kMaxSteps, and the memory of
// the trajectory.
void CheckSteps(const std::string& label, bool given, double duration, double dt,
                std::size_t sensors) {
  const std::string key = given ? "duration" : "optimize.duration";
  const double steps = ControlSteps(duration, dt);
  char what[160];
  std::snprintf(what, sizeof what, "duration %.6g s with dt %.6g s is %.6g steps", duration, dt,
                steps);
  if (!(steps <= kMaxSteps))
    throw flashcov::InputError(
        label, key, std::string(what) + ", more than the limit of " + FormatNumber(kMaxSteps));
  const double row_bytes = 64 + static_cast<double>(sensors) * 6 * (8 + 24);
  RequireMemory(label, key, what, (steps + 1) * row_bytes);
}

}  // namespace

OptimizeResult Scene::Optimize(const OptimizeOptions& options, const CallOptions& call) const {
  OptimizeResult result;
  std::shared_ptr<EvaluationState> final_state;
  Run(call, [&] {
    const SceneState& st = *state_;
    const std::string& label = st.label;
    const Session& s = *st.session;
    const flashcov::OptimizeOptions& opt = s.scene.optimize;
    if (options.method != "gradient" && options.method != "greedy")
      throw flashcov::InputError(
          label, "method", "expected gradient or greedy, got " + scene_yaml::Quote(options.method));
    const bool greedy = options.method == "greedy";
    const double duration = options.duration.value_or(opt.duration);
    if (!(duration >= 0))
      throw flashcov::InputError(label, "duration", "must be >= 0, got " + FormatNumber(duration));
    // Where the sensors come from, as `flashcov optimize` decides it.
    std::vector<SensorSpec> start = st.Sensors(), candidates;
    if (greedy) {
      if (opt.candidates)
        candidates = LoadCandidates(*opt.candidates, s.scene);
      else if (opt.candidate_grid)
        candidates = GridCandidates(*opt.candidate_grid, s.scene);
      else
        throw flashcov::InputError(label, "optimize.candidates",
                                   "greedy needs optimize.candidates or optimize.candidate_grid");
    } else if (opt.random_init) {
      start = RandomInitialSensors(*opt.random_init, s.scene);
    }
    if (!greedy && start.empty())
      throw flashcov::InputError(label, "sensors",
                                 "the scene has no sensors and no optimize.random_init");
    if (!greedy || opt.refine)
      CheckSteps(label, options.duration.has_value(), duration, opt.dt,
                 std::max(start.size(), candidates.size()));

    const Evaluator evaluator = s.MakeEvaluator();
    std::vector<SensorSpec> final_sensors = start;
    std::optional<flashcov::Evaluation> final_ev;
    if (greedy) {
      const int max_sensors = opt.max_sensors.value_or(static_cast<int>(candidates.size()));
      const GreedyResult g =
          RunGreedy(evaluator, candidates, opt.target_covered_fraction, max_sensors);
      result.greedy = GreedyTable(g);
      final_sensors.clear();
      for (const int pick : g.picks)
        final_sensors.push_back(candidates[static_cast<std::size_t>(pick)]);
      start = final_sensors;
    }
    if (!greedy || (opt.refine && !final_sensors.empty())) {
      GradientRunOptions go;
      go.duration = duration;
      go.visibility_refresh_steps = opt.visibility_refresh_steps;
      go.stop_window = opt.stop_window;
      go.stop_rel_tol = opt.stop_rel_tol;
      GradientRunResult r = RunGradientOptimizer(evaluator, start, go);
      result.trajectory = TrajectoryTable(r.trajectory, start.size());
      result.stopped_early = r.stopped_early;
      final_sensors = std::move(r.final_sensors);
      final_ev = std::move(r.final_evaluation);
    }
    if (final_ev) {
      final_state = std::make_shared<EvaluationState>();
      final_state->scene = state_;
      final_state->sensors = final_sensors;
      final_state->placed = PlaceSensors(final_sensors, s.world);
      final_state->ev = std::move(*final_ev);
    } else {
      final_state = EvaluateSensors(state_, final_sensors, {});
    }
    result.poses = PosesOf(final_sensors);
  });
  result.evaluation = Evaluation(std::move(final_state));
  return result;
}

DepthImage Scene::Depth(int sensor, const CallOptions& call) const {
  DepthImage out;
  Run(call, [&] {
    const flashcov::Scene scene = state_->SceneNow();
    const auto count = static_cast<long long>(scene.sensors.size());
    if (sensor < 0 || sensor >= count)
      throw flashcov::InputError(state_->label, "sensor",
                                 "sensor " + std::to_string(sensor) +
                                     " does not exist: the scene has " + std::to_string(count) +
                                     " sensor(s), indices 0 to " + std::to_string(count - 1));
    const Session& s = *state_->session;
    const flashcov::DepthImage image = RenderDepth(scene, s.world, *s.rays, sensor);
    out.width = image.width;
    out.height = image.height;
    out.range.assign(image.range.begin(), image.range.end());
    out.info_json = DepthJson(scene, image);
  });
  return out;
}

Image Scene::Heatmap(const HeatmapOptions& options, const CallOptions& call) const {
  Image out;
  Run(call, [&] {
    const SceneState& st = *state_;
    const Session& s = *st.session;
    HeatmapField field = s.scene.heatmap.field;
    if (!options.field.empty()) {
      const std::optional<HeatmapField> f = HeatmapFieldFromName(options.field);
      if (!f)
        throw flashcov::InputError(
            st.label, "field",
            "expected overview, coverage, covered, k, sensor or reason, got " +
                scene_yaml::Quote(options.field));
      field = *f;
    }
    std::shared_ptr<const EvaluationState> e =
        options.evaluation ? options.evaluation->state_ : nullptr;
    if (e && e->scene.get() != state_.get())
      throw flashcov::InputError(st.label, "evaluation", "is an evaluation of another scene");
    if (!e) {
      std::vector<SensorSpec> sensors = st.Sensors();
      RequireSensors(st, sensors);
      (void)ComputeHeatmapLayout(s.scene, s.world);  // a too-large map fails before any work
      e = EvaluateSensors(state_, std::move(sensors), {});
    }
    const auto count = static_cast<int>(e->sensors.size());
    if (options.sensor >= count || options.sensor < -1)
      throw flashcov::InputError(st.label, "sensor",
                                 "sensor " + std::to_string(options.sensor) +
                                     " does not exist: the scene has " + std::to_string(count) +
                                     " sensor(s)");
    HeatmapRequest request(s.scene, s.world, *s.rays, e->sensors, e->ev);
    request.field = field;
    request.title = st.title;
    request.only_sensor = options.sensor;
    request.keep_rgb = true;
    HeatmapImage image = RenderHeatmap(request);
    out.width = image.layout.image_width;
    out.height = image.layout.image_height;
    out.rgb = std::move(image.rgb);
    out.png = std::move(image.png);
  });
  return out;
}

}  // namespace flashcov::api
