// The scene file (apps/README.md "Scene file") and mesh loading into task points
// (engine/README.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

using test::kBase;

Scene Parse(const std::string& text, SceneLoadOptions o = {}) {
  return ParseScene(text, "s.yaml", ".", o, /*check_mesh_files=*/false);
}

// Expects an InputError whose key starts with `key` and whose message contains `what`.
void ExpectError(const std::string& text, const std::string& key, const std::string& what = "") {
  try {
    Parse(text);
    ADD_FAILURE() << "no error, expected one at " << key;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "s.yaml");
    EXPECT_EQ(e.key().substr(0, key.size()), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
  }
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(Scene, DefaultsAndUnits) {
  const Scene s = Parse(kBase);
  ASSERT_EQ(s.models.size(), 1u);
  EXPECT_NEAR(s.models[0].receiver_fov_azimuth, DegToRad(92), 1e-15);
  EXPECT_NEAR(s.models[0].pulse_width_s, 20e-9, 1e-20);
  EXPECT_DOUBLE_EQ(s.app.decay, 0.01);
  EXPECT_DOUBLE_EQ(s.app.coverage_floor, 1e-12);
  EXPECT_TRUE(s.app.occlusion_enabled);
  EXPECT_FALSE(s.app.occlusion_emitter);
  EXPECT_DOUBLE_EQ(s.app.segment_margin, 1e-4);
  EXPECT_EQ(s.app.view_angle, ViewAngleMode::kBoresight);
  EXPECT_EQ(s.up_axis, UpAxis::kZ);
  EXPECT_DOUBLE_EQ(s.scale, 1.0);
  EXPECT_FALSE(s.origin.has_value());
  EXPECT_DOUBLE_EQ(s.optimize.duration, 90);
  EXPECT_DOUBLE_EQ(s.optimize.k_phi, 1e-5);
  EXPECT_DOUBLE_EQ(s.optimize.max_angular_speed, 0.005);
  EXPECT_EQ(s.heatmap.field, HeatmapField::kOverview);
  ASSERT_EQ(s.sensors.size(), 1u);
  EXPECT_NEAR(s.sensors[0].pose.euler[0], kPi, 1e-15);
}

TEST(Scene, ContractExampleKeysParse) {
  std::string t = kBase;
  t = Replace(t, "  mesh: ground.obj\n",
              "  mesh: [ground.obj, b.ply]\n  up_axis: y\n  scale: 0.01\n  origin: [1, 2, 3]\n"
              "  two_sided: true\n  max_edge: 2\n  relevance:\n"
              "    - {box: [[0, 0, -1], [50, 20, 5]], phi: 0.5}\n");
  t = Replace(t, "    nominal_range: 34\n",
              "    nominal_range: 34\n    emitter_baseline: [0.05, 0, 0]\n"
              "    emitter_rotation_deg: [0, 0, 0]\n    timer_resolution_ns: 20\n"
              "    saturation_range: 0\n    configuration_range: 0\n    center: [0, 0, 9]\n"
              "    depth_render: [8, 1]\n    samples_per_pixel: 1\n");
  t = Replace(t, "  acceptable_view_angle_deg: 60\n",
              "  acceptable_view_angle_deg: 60\n  required_resolution: 4.0\n  decay: 0.02\n"
              "  coverage_floor: 1.0e-12\n  view_angle: ray\n"
              "  occlusion: {enabled: true, emitter: true, segment_margin: 1.0e-4}\n");
  t += "  - {model: vu8, position: [30, 10, 6], look_at: [30, 20, 0], roll_deg: 0,\n"
       "     bounds: {min: [25, 5, 6], max: [35, 15, 6]}, fixed: [eta]}\n"
       "optimize:\n  duration: 90\n  dt: 0.1\n  k_x: 0.5\n  k_phi: 1.0e-5\n"
       "  max_linear_speed: 0.05\n  max_angular_speed: 0.005\n"
       "  bounds: {min: [0, 0, 2], max: [50, 50, 10]}\n  stop: {window: 10, rel_tol: 1.0e-4}\n"
       "  visibility_refresh_steps: 1\n"
       "  random_init: {seed: 1, count: 7, model: vu8, box: {min: [0, 0, 2], max: [12, 12, 4]},\n"
       "                rotation_deg: [180, 0, 0], jitter_deg: 15}\n"
       "  candidates: candidates.yaml\n  target_covered_fraction: 0.95\n  max_sensors: 20\n"
       "  refine: false\n"
       "output:\n  heatmap: {resolution: auto, field: coverage}\n";
  const Scene s = Parse(t);
  EXPECT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.up_axis, UpAxis::kY);
  EXPECT_DOUBLE_EQ(s.scale, 0.01);
  EXPECT_TRUE(s.app.two_sided);
  EXPECT_EQ(s.app.view_angle, ViewAngleMode::kRay);
  EXPECT_TRUE(s.app.occlusion_emitter);
  EXPECT_NEAR(*s.app.required_resolution, 4.0, 0);
  EXPECT_NEAR(s.ranges[0].z_max, 15.45, 5e-3);  // apps/README.md: here z_max = z_h = 15.45 m
  ASSERT_EQ(s.sensors.size(), 2u);
  EXPECT_TRUE(s.sensors[1].fixed[kEta]);
  EXPECT_FALSE(s.sensors[1].fixed[kX]);
  ASSERT_TRUE(s.optimize.random_init.has_value());
  EXPECT_EQ(s.optimize.random_init->count, 7);
  EXPECT_DOUBLE_EQ(*s.optimize.stop_window, 10);
}

// The resolved scene (run.json) and the scene written back (optimized.yaml) print degrees as
// the file gives them, though inside they are radians whose RadToDeg is off in the last digit
// (119.99999999999999 for 120); and the map's default field is the overview.
TEST(Scene, ResolvedAnglesAreTheDegreesAsGiven) {
  std::string t = test::kBase;
  t = test::Sub(t, "receiver_fov_deg: [92, 3]", "receiver_fov_deg: [120, 30]");
  t = test::Sub(t, "emitter_divergence_deg: [100, 3]",
                "emitter_divergence_deg: [124, 34]\n    emitter_rotation_deg: [0.1, 0, 33.3]");
  t = test::Sub(t, "acceptable_view_angle_deg: 60", "acceptable_view_angle_deg: 70");
  t = test::Sub(t, "rotation_deg: [180, 0, 0]", "rotation_deg: [179.9, 0.3, 12.7]");
  const Scene s = Parse(t);
  ASSERT_NE(RadToDeg(s.models[0].receiver_fov_azimuth), 120.0);  // the reason for the test
  auto squash = [](std::string x) {
    x.erase(std::remove_if(x.begin(), x.end(), [](char c) { return c == ' ' || c == '\n'; }),
            x.end());
    return x;
  };
  const std::string json = squash(ResolvedSceneJson(s));
  for (const char* want :
       {"\"receiver_fov_deg\":[120,30]", "\"emitter_divergence_deg\":[124,34]",
        "\"emitter_rotation_deg\":[0.1,0,33.3]", "\"acceptable_view_angle_deg\":70",
        "\"rotation_deg\":[179.9,0.3,12.7]", "\"field\":\"overview\""})
    EXPECT_NE(json.find(want), std::string::npos) << want << " in " << json;
  EXPECT_EQ(json.find("9999999"), std::string::npos) << json;
  const std::string yaml = squash(SceneYaml(s, s.sensors, "."));
  for (const char* want : {"receiver_fov_deg:[120,30]", "emitter_divergence_deg:[124,34]",
                           "acceptable_view_angle_deg:70", "rotation_deg:[179.9,0.3,12.7]"})
    EXPECT_NE(yaml.find(want), std::string::npos) << want << " in " << yaml;
  EXPECT_EQ(yaml.find("9999999"), std::string::npos) << yaml;
  // Read back, the angles are the same radians.
  EXPECT_EQ(s.models[0].receiver_fov_azimuth, DegToRad(120));
}

TEST(Scene, LookAtStraightDownEqualsRotation180) {
  const Mat3 r = LookAtRotation(Vec3(1, 2, 10), Vec3(1, 2, 0), 0);
  EXPECT_TRUE(r.isApprox(RotationFromEuler<double>(Vec3(kPi, 0, 0)), 1e-12));
}

TEST(Scene, LookAtNorthPutsRowsDown) {
  const Mat3 r = LookAtRotation(Vec3(0, 0, 5), Vec3(0, 10, 5), 0);
  EXPECT_TRUE(r.col(2).isApprox(Vec3(0, 1, 0)));   // boresight north
  EXPECT_TRUE(r.col(0).isApprox(Vec3(1, 0, 0)));   // columns run east
  EXPECT_TRUE(r.col(1).isApprox(Vec3(0, 0, -1)));  // rows run downward
  // The equivalent rotation_deg: Rx(−90°) turns +z to +y and +y to −z.
  EXPECT_TRUE(r.isApprox(RotationFromEuler<double>(Vec3(-kPi / 2, 0, 0)), 1e-12));
}

TEST(Scene, LookAtParsedAgreesWithRotationDeg) {
  std::string t = kBase;
  t += "  - {model: vu8, position: [0, 0, 5], look_at: [10, 0, 5], roll_deg: 30}\n";
  const Scene s = Parse(t);
  const Mat3 from_euler = RotationFromEuler<double>(s.sensors[1].pose.euler);
  const Mat3 want = LookAtRotation(Vec3(0, 0, 5), Vec3(10, 0, 5), DegToRad(30));
  EXPECT_TRUE(from_euler.isApprox(want, 1e-12));
  EXPECT_TRUE(from_euler.col(2).isApprox(Vec3(1, 0, 0), 1e-12));
}

TEST(SceneErrors, EachNamesFileAndKey) {
  ExpectError(Replace(kBase, "    pixels: [8, 1]\n", "    pixels: [8, 1]\n    pixel: 3\n"),
              "models.vu8.pixel", "unknown key 'pixel'");
  ExpectError(Replace(kBase, "[92, 3]", "[180, 3]"), "models.vu8.receiver_fov_deg[0]", "(0, 180)");
  ExpectError(Replace(kBase, "[92, 3]", "[0, 3]"), "models.vu8.receiver_fov_deg[0]");
  ExpectError(Replace(kBase, "[8, 1]", "[0, 1]"), "models.vu8.pixels[0]", "positive integer");
  ExpectError(Replace(kBase, "[8, 1]", "[8, -2]"), "models.vu8.pixels[1]");
  ExpectError(Replace(kBase, "nominal_range: 34", "nominal_range: 2"), "models.vu8", "empty");
  ExpectError(
      Replace(kBase, "    nominal_range: 34\n", "    nominal_range: 34\n    center: [0, 0, 50]\n"),
      "models.vu8.center", "inside");
  ExpectError(Replace(kBase, "pulse_width_ns: 20", "pulse_width_ns: abc"),
              "models.vu8.pulse_width_ns", "expected a number");
  ExpectError(Replace(kBase, "pulse_width_ns: 20", "pulse_width_ns: .nan"),
              "models.vu8.pulse_width_ns", "finite");
  ExpectError(Replace(kBase, "nominal_range: 34", "nominal_range: .inf"),
              "models.vu8.nominal_range");
  ExpectError(Replace(kBase, "[92, 3]", "92"), "models.vu8.receiver_fov_deg", "list of 2");
  ExpectError(Replace(kBase, "acceptable_view_angle_deg: 60", "acceptable_view_angle_deg: 0"),
              "application.acceptable_view_angle_deg");
  ExpectError(Replace(kBase, "  acceptable_view_angle_deg: 60\n",
                      "  acceptable_view_angle_deg: 60\n  decay: 0\n"),
              "application.decay");
  ExpectError(Replace(kBase, "  acceptable_view_angle_deg: 60\n", "  decay: 0.01\n"),
              "application.acceptable_view_angle_deg", "required");
  ExpectError(Replace(kBase, "{model: vu8,", "{model: vu9,"), "sensors[0].model",
              "unknown model 'vu9'");
  ExpectError(Replace(kBase, "position: [10, 10, 6]", "position: [10, 10]"), "sensors[0].position");
  ExpectError(
      Replace(kBase, "  - {model: vu8, position: [10, 10, 6], rotation_deg: [180, 0, 0]}\n", ""),
      "sensors", "no sensors");
  ExpectError(std::string(kBase) + "extra: 1\n", "extra", "unknown key");
  ExpectError(
      Replace(kBase, "    nominal_range: 34\n", "    nominal_range: 34\n    nominal_range: 30\n"),
      "models.vu8.nominal_range", "duplicate key");
  ExpectError("scene: [unclosed\n", "line", "malformed YAML");
  ExpectError(
      Replace(kBase, "rotation_deg: [180, 0, 0]", "rotation_deg: [180, 0, 0], look_at: [0, 0, 0]"),
      "sensors[0]", "either");
  // The output section's keys of the whole-job outputs.
  ExpectError(std::string(kBase) + "output:\n  files: [report, maps]\n", "output.files[1]",
              "unknown output 'maps'; known: report, heatmap");
  ExpectError(std::string(kBase) + "output:\n  files: heatmap\n", "output.files", "list");
  ExpectError(std::string(kBase) + "output:\n  coverage_ply: {vertices: shard}\n",
              "output.coverage_ply.vertices", "expected shared or per_face");
  ExpectError(std::string(kBase) + "output:\n  coverage_ply: {colours: 1}\n",
              "output.coverage_ply.colours", "unknown key");
  ExpectError(std::string(kBase) + "output:\n  heatmap: {field: overveiw}\n",
              "output.heatmap.field", "expected overview, coverage");
}

// The 16-bit indices of the evaluator (sensors) and of the task points' φ (relevance boxes).
TEST(SceneErrors, TooManySensorsOrRelevanceBoxes) {
  auto list = [](std::size_t n) {
    std::string l = "[";
    for (std::size_t i = 0; i < n; ++i) l += i ? ",0" : "0";
    return l + "]";
  };
  ExpectError(Replace(kBase, "  mesh: ground.obj\n",
                      "  mesh: ground.obj\n  relevance: " + list(65535) + "\n"),
              "scene.relevance", "at most 65534 boxes, got 65535");
  std::string many = kBase;
  many = many.substr(0, many.find("sensors:")) + "sensors: " + list(65535) + "\n";
  ExpectError(many, "sensors", "more than 65534 sensors");
}

TEST(SceneErrors, ZeroSensorsAllowedForOptimizeInit) {
  SceneLoadOptions o;
  o.allow_no_sensors = true;
  const Scene s = Parse(
      Replace(kBase, "  - {model: vu8, position: [10, 10, 6], rotation_deg: [180, 0, 0]}\n", ""),
      o);
  EXPECT_TRUE(s.sensors.empty());
}

TEST(SceneErrors, MissingMeshFile) {
  const auto dir = test::TempDir("scene");
  try {
    ParseScene(kBase, dir / "s.yaml", dir, {}, true);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key().substr(0, 10), "scene.mesh");
    EXPECT_NE(std::string(e.what()).find("ground.obj"), std::string::npos);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flashcov
