// The scene file of apps/README.md, parsed with yaml-cpp into value types (SI units inside).
// Every key of apps/README.md's table is known here with its default; an unknown key, a wrong type
// or an out-of-range value is an InputError naming the file, the key path and the problem.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/world/crs.h"
#include "sensors/measure.h"
#include "sensors/model.h"

namespace flashcov {

enum class UpAxis { kZ, kY };

struct Box {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  bool Contains(const Vec3& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

struct RelevanceBox {
  Box box;     // file coordinates (m)
  double phi;  // φ ∈ [0, 1], eq. 29
};

// Where a model's values came from (engine/world/presets.h): the `preset` value as written and
// the file it resolved to; both empty for a model typed into the scene.
struct ModelPreset {
  std::string entry;
  std::filesystem::path file;
};

struct SensorSpec {
  std::string model;
  int model_index = -1;         // into Scene::models
  Pose pose;                    // file (world) coordinates, radians
  std::optional<Box> bounds;    // own workspace bounds (wins over optimize.bounds)
  std::array<bool, 6> fixed{};  // pose components that never move (kX ... kGamma)
};

struct RandomInit {
  std::uint64_t seed = 1;
  int count = 0;
  std::string model;
  Box box;
  Vec3 rotation = Vec3::Zero();  // rad
  double jitter = 0;             // rad
};

// Greedy candidates on a grid (beyond apps/README.md's `candidates` file): every position of the
// box sampled at `step`, with every orientation of `rotations`.
struct CandidateGrid {
  std::string model;
  Box box;
  Vec3 step = Vec3::Ones();     // m; a component may be 0 when the box is flat there
  std::vector<Vec3> rotations;  // rad (given in degrees)
};

// The control law's step count for `duration` (eq. 32-36: steps at dt, 2 dt, ... up to
// duration; 1e-9 absorbs the rounding of duration / dt where duration is a multiple of dt).
inline double ControlSteps(double duration, double dt) {
  return std::floor(duration / dt + 1e-9);
}

// The positions of a candidate grid along one axis of extent `extent` (max − min) at `step`
// > 0: min, min + step, ... ≤ max, with the same slack.
inline double GridPositionsAlong(double extent, double step) {
  return std::floor(extent / step + 1e-9) + 1;
}

// optimize.step_rule: how a gradient step turns ∂H/∂q into a velocity (engine/README.md,
// "Step rules"). kPaper: eq. 33-36 as written; kNormalized: every sensor at its top speed along
// its own gradient; kLineSearch: the normalized direction, its length halved until H rises.
enum class StepRule { kPaper, kNormalized, kLineSearch };
const char* StepRuleName(StepRule r);

struct OptimizeOptions {
  double duration = 90;  // s
  double dt = 0.1;       // s
  double k_x = 0.5;
  double k_phi = 1e-5;
  double max_linear_speed = 0.05;    // m/s
  double max_angular_speed = 0.005;  // rad/s
  std::optional<Box> bounds;
  std::optional<double> stop_window;  // s
  double stop_rel_tol = 1e-4;
  int visibility_refresh_steps = 1;
  StepRule step_rule = StepRule::kPaper;
  std::optional<RandomInit> random_init;
  std::optional<std::filesystem::path> candidates;  // resolved path
  std::string candidates_entry;                     // as written
  std::optional<CandidateGrid> candidate_grid;
  double target_covered_fraction = 0.95;
  std::optional<int> max_sensors;
  bool refine = false;
};

enum class HeatmapField { kOverview, kCoverage, kCovered, kK, kSensor, kReason };

struct HeatmapOptions {
  double resolution = 0;  // m per pixel; 0 = auto (longest side 2048 px)
  HeatmapField field = HeatmapField::kOverview;
};

struct Scene {
  std::filesystem::path file;                 // the scene file as given
  std::vector<std::filesystem::path> meshes;  // resolved mesh paths
  std::vector<std::string> mesh_entries;      // as written in the file
  UpAxis up_axis = UpAxis::kZ;
  double scale = 1.0;
  std::optional<Vec3> origin;  // absent = auto (bounding box centre)
  // scene.crs: the CRS of the file coordinates after scale and up_axis; absent: none (the
  // output `geo` writes nothing).
  std::optional<Crs> crs;
  double max_edge = 0;             // m; 0 = no subdivision
  std::optional<int> citygml_lod;  // 0 … 4: only that LoD of CityGML meshes; absent: highest
  std::vector<RelevanceBox> relevance;
  std::vector<SensorModel> models;         // in file order
  std::vector<ModelPreset> model_presets;  // per model; entry empty without `preset`
  std::vector<DerivedRanges> ranges;       // per model
  std::vector<SensorGeometry> geometry;    // per model
  Application app;
  std::vector<SensorSpec> sensors;
  OptimizeOptions optimize;
  HeatmapOptions heatmap;
  // output.files: the outputs to write (names of engine/base/output_names.h); absent: all.
  std::optional<std::vector<std::string>> output_files;
  // output.coverage_ply.vertices: `shared` writes the mesh's vertices once, with per-face
  // colours and fields (apps/README.md, "coverage.ply"); false: three vertices per face.
  bool coverage_ply_shared_vertices = false;

  int ModelIndex(const std::string& name) const;
  std::string FileName() const { return file.string(); }
};

struct SceneLoadOptions {
  bool allow_no_sensors = false;  // optimize with random_init or candidates (apps/README.md)
};

// Parses and validates a scene file. Mesh files must exist; they are read later (LoadWorld).
Scene LoadScene(const std::filesystem::path& file, const SceneLoadOptions& options = {});
// The same from YAML text (fuzzing, tests); relative paths resolve from `base_dir`.
Scene ParseScene(const std::string& yaml_text, const std::filesystem::path& file_label,
                 const std::filesystem::path& base_dir, const SceneLoadOptions& options = {},
                 bool check_mesh_files = true);

// Parses a candidates file (a `sensors:` list, apps/README.md) against the scene's models.
std::vector<SensorSpec> LoadCandidates(const std::filesystem::path& file, const Scene& scene);

// World rotation of a look_at pose (apps/README.md "look_at"): columns x, y, z of the sensor frame.
Mat3 LookAtRotation(const Vec3& position, const Vec3& look_at, double roll);

// The degrees as a user writes them: the shortest decimal d with DegToRad(d) == rad, which is
// the number in the scene file (120 for DegToRad(120), where RadToDeg gives
// 119.99999999999999); RadToDeg(rad) when no decimal of up to 17 digits maps back exactly.
double DegreesAsWritten(double rad);

const char* HeatmapFieldName(HeatmapField f);
// The field named `name` (coverage, covered, k, sensor, reason), nullopt for another name.
std::optional<HeatmapField> HeatmapFieldFromName(const std::string& name);

// The scene with every default filled in, as JSON (run.json "resolved") or as a complete
// scene YAML (optimized.yaml), with numbers at 17 significant digits.
std::string ResolvedSceneJson(const Scene& scene);
std::string SceneYaml(const Scene& scene, const std::vector<SensorSpec>& sensors,
                      const std::filesystem::path& out_dir);

}  // namespace flashcov
