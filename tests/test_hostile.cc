// Hostile input end to end: every scene key and input file either runs (where the value is
// allowed) or fails with exit 2 and one line naming the file and the key, writing nothing and
// changing no input. Never exit 1, a signal, a hang.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <map>
#include <set>
#include <thread>

#include "engine/coverage/session.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {
namespace fs = std::filesystem;

struct Case {
  std::string cls;      // what kind of hostility
  std::string name;     // the case within its class
  std::string yaml;     // the scene (written to scene.yaml unless `scene_path` is set)
  std::string command;  // validate, evaluate, optimize, depth (its extra arguments follow)
  int exit = 2;
  std::string expect;      // a substring of stderr's first line (exit 2)
  std::string scene_path;  // a scene path other than the written scene.yaml
  std::string candidates;  // text of candidates.yaml (written when not empty)
};

// Every numeric value of the base scene is a placeholder {key} with its valid default.
const std::map<std::string, std::string> kDefaults = {
    {"scene.scale", "1"},
    {"scene.origin[0]", "10"},
    {"scene.max_edge", "0"},
    {"scene.relevance[0].box.min[0]", "0"},
    {"scene.relevance[0].box.max[0]", "5"},
    {"scene.relevance[0].phi", "0.5"},
    {"models.wide.receiver_fov_deg[0]", "90"},
    {"models.wide.receiver_fov_deg[1]", "60"},
    {"models.wide.emitter_divergence_deg[0]", "100"},
    {"models.wide.emitter_divergence_deg[1]", "70"},
    {"models.wide.emitter_baseline[0]", "0"},
    {"models.wide.emitter_rotation_deg[0]", "0"},
    {"models.wide.pixels[0]", "64"},
    {"models.wide.pixels[1]", "32"},
    {"models.wide.pulse_width_ns", "10"},
    {"models.wide.timer_resolution_ns", "10"},
    {"models.wide.nominal_range", "15"},
    {"models.wide.saturation_range", "0"},
    {"models.wide.configuration_range", "0"},
    {"models.wide.center[2]", "8"},
    {"models.wide.depth_render[0]", "16"},
    {"models.wide.depth_render[1]", "8"},
    {"models.wide.samples_per_pixel", "1"},
    {"application.required_resolution", "4"},
    {"application.acceptable_view_angle_deg", "70"},
    {"application.decay", "0.01"},
    {"application.coverage_floor", "1e-12"},
    {"application.occlusion.segment_margin", "1e-4"},
    {"sensors[0].position[0]", "5"},
    {"sensors[0].rotation_deg[0]", "180"},
    {"sensors[0].bounds.min[0]", "0"},
    {"sensors[0].bounds.max[0]", "20"},
    {"sensors[1].position[2]", "7"},
    {"sensors[1].look_at[0]", "14"},
    {"sensors[1].roll_deg", "10"},
    {"optimize.duration", "0.2"},
    {"optimize.dt", "0.1"},
    {"optimize.k_x", "0.5"},
    {"optimize.k_phi", "1e-5"},
    {"optimize.max_linear_speed", "0.05"},
    {"optimize.max_angular_speed", "0.005"},
    {"optimize.bounds.min[0]", "0"},
    {"optimize.bounds.max[0]", "20"},
    {"optimize.stop.window", "10"},
    {"optimize.stop.rel_tol", "1e-4"},
    {"optimize.visibility_refresh_steps", "1"},
    {"optimize.random_init.seed", "1"},
    {"optimize.random_init.count", "3"},
    {"optimize.random_init.box.min[0]", "0"},
    {"optimize.random_init.rotation_deg[0]", "180"},
    {"optimize.random_init.jitter_deg", "15"},
    {"optimize.candidate_grid.box.max[0]", "20"},
    {"optimize.candidate_grid.step[0]", "10"},
    {"optimize.candidate_grid.rotations_deg[0][0]", "180"},
    {"optimize.target_covered_fraction", "0.95"},
    {"optimize.max_sensors", "2"},
    {"output.heatmap.resolution", "0.5"},
};

const char* const kTemplate = R"(scene:
  mesh: city.obj
  scale: {scene.scale}
  origin: [{scene.origin[0]}, 10, 0]
  max_edge: {scene.max_edge}
  relevance:
    - {box: {min: [{scene.relevance[0].box.min[0]}, 0, -1], max: [{scene.relevance[0].box.max[0]}, 5, 1]}, phi: {scene.relevance[0].phi}}
models:
  wide:
    receiver_fov_deg: [{models.wide.receiver_fov_deg[0]}, {models.wide.receiver_fov_deg[1]}]
    emitter_divergence_deg: [{models.wide.emitter_divergence_deg[0]}, {models.wide.emitter_divergence_deg[1]}]
    emitter_baseline: [{models.wide.emitter_baseline[0]}, 0, 0]
    emitter_rotation_deg: [{models.wide.emitter_rotation_deg[0]}, 0, 0]
    pixels: [{models.wide.pixels[0]}, {models.wide.pixels[1]}]
    pulse_width_ns: {models.wide.pulse_width_ns}
    timer_resolution_ns: {models.wide.timer_resolution_ns}
    nominal_range: {models.wide.nominal_range}
    saturation_range: {models.wide.saturation_range}
    configuration_range: {models.wide.configuration_range}
    center: [0, 0, {models.wide.center[2]}]
    depth_render: [{models.wide.depth_render[0]}, {models.wide.depth_render[1]}]
    samples_per_pixel: {models.wide.samples_per_pixel}
application:
  required_resolution: {application.required_resolution}
  acceptable_view_angle_deg: {application.acceptable_view_angle_deg}
  decay: {application.decay}
  coverage_floor: {application.coverage_floor}
  occlusion: {enabled: true, segment_margin: {application.occlusion.segment_margin}}
sensors:
  - {model: wide, position: [{sensors[0].position[0]}, 5, 6], rotation_deg: [{sensors[0].rotation_deg[0]}, 0, 0], bounds: {min: [{sensors[0].bounds.min[0]}, 0, 2], max: [{sensors[0].bounds.max[0]}, 20, 8]}}
  - {model: wide, position: [14, 8, {sensors[1].position[2]}], look_at: [{sensors[1].look_at[0]}, 14, 0], roll_deg: {sensors[1].roll_deg}}
optimize:
  duration: {optimize.duration}
  dt: {optimize.dt}
  k_x: {optimize.k_x}
  k_phi: {optimize.k_phi}
  max_linear_speed: {optimize.max_linear_speed}
  max_angular_speed: {optimize.max_angular_speed}
  bounds: {min: [{optimize.bounds.min[0]}, 0, 2], max: [{optimize.bounds.max[0]}, 20, 8]}
  stop: {window: {optimize.stop.window}, rel_tol: {optimize.stop.rel_tol}}
  visibility_refresh_steps: {optimize.visibility_refresh_steps}
  random_init: {seed: {optimize.random_init.seed}, count: {optimize.random_init.count}, model: wide, box: {min: [{optimize.random_init.box.min[0]}, 0, 5], max: [20, 20, 6]}, rotation_deg: [{optimize.random_init.rotation_deg[0]}, 0, 0], jitter_deg: {optimize.random_init.jitter_deg}}
  candidate_grid: {model: wide, box: {min: [0, 0, 6], max: [{optimize.candidate_grid.box.max[0]}, 20, 6]}, step: [{optimize.candidate_grid.step[0]}, 10, 0], rotations_deg: [[{optimize.candidate_grid.rotations_deg[0][0]}, 0, 0]]}
  target_covered_fraction: {optimize.target_covered_fraction}
  max_sensors: {optimize.max_sensors}
output:
  heatmap: {resolution: {output.heatmap.resolution}, field: coverage}
)";

// The template with `key` set to `value` and every other placeholder to its default.
std::string SceneWith(const std::string& key = "", const std::string& value = "") {
  std::string s = kTemplate;
  for (const auto& [k, v] : kDefaults) {
    const std::string token = "{" + k + "}";
    for (std::size_t at; (at = s.find(token)) != std::string::npos;)
      s.replace(at, token.size(), k == key ? value : v);
  }
  return s;
}

const char* const kCandidatesTemplate =
    "sensors:\n"
    "  - {model: wide, position: [{position}, 5, 6], rotation_deg: [{rotation}, 0, 0]}\n";

const std::vector<std::string> kExtremes = {"0",     "-1",   "1e300",    "-1e300", ".inf",
                                            "-.inf", ".nan", "4.9e-324", "1e20",   "2147483648"};

// The (key, value) pairs that are allowed, with why: all other extremes must be refused.
const std::map<std::string, std::set<std::string>> kAllowed = {
    // Origin and box corners at 0, -1 are ordinary coordinates; a flat relevance box is fine.
    {"scene.origin[0]", {"0", "-1", "4.9e-324"}},
    {"scene.relevance[0].box.min[0]", {"0", "-1", "4.9e-324"}},
    {"scene.relevance[0].box.max[0]", {"0", "4.9e-324"}},
    {"sensors[0].bounds.min[0]", {"0", "-1", "4.9e-324"}},
    {"optimize.bounds.min[0]", {"0", "-1", "4.9e-324"}},
    {"optimize.bounds.max[0]", {"0", "4.9e-324"}},  // flat: x is fixed
    {"sensors[0].bounds.max[0]", {"0", "4.9e-324"}},
    {"optimize.random_init.box.min[0]", {"0", "-1", "4.9e-324"}},
    // max_edge 0 is no subdivision, and so is one longer than every edge.
    {"scene.max_edge", {"0", "1e300", "1e20", "2147483648"}},
    {"scene.relevance[0].phi", {"0", "4.9e-324"}},  // φ ∈ [0, 1]
    // A baseline of -1 m and 0 are geometry; a rotation by 0, -1 degrees too.
    {"models.wide.emitter_baseline[0]", {"0", "-1", "4.9e-324"}},
    {"models.wide.emitter_rotation_deg[0]", {"0", "-1", "4.9e-324"}},
    {"sensors[0].rotation_deg[0]", {"0", "-1", "4.9e-324"}},
    {"sensors[1].roll_deg", {"0", "-1", "4.9e-324"}},
    {"optimize.random_init.rotation_deg[0]", {"0", "-1", "4.9e-324"}},
    {"optimize.candidate_grid.rotations_deg[0][0]", {"0", "-1", "4.9e-324"}},
    {"optimize.random_init.jitter_deg", {"0", "4.9e-324"}},
    {"sensors[0].position[0]", {"0", "-1", "4.9e-324"}},
    {"sensors[1].look_at[0]", {"0", "-1", "4.9e-324"}},
    {"sensors[1].position[2]", {"0", "-1", "4.9e-324"}},
    {"models.wide.saturation_range", {"0", "4.9e-324"}},
    {"models.wide.configuration_range", {"0", "4.9e-324"}},
    // A resolution that is never reached: z_max = nominal_range.
    {"application.required_resolution", {"1e300", "1e20", "2147483648"}},
    // μ: any positive decay is a model (C = 1 or C = 0 beyond the first metre).
    {"application.decay", {"1e300", "4.9e-324", "1e20", "2147483648"}},
    {"application.coverage_floor", {"0", "4.9e-324"}},
    {"application.occlusion.segment_margin", {"0", "4.9e-324"}},
    // Gains: 0 freezes a part of the pose; the largest gains saturate at the speed limits.
    {"optimize.k_x", {"0", "4.9e-324", "1e20", "2147483648"}},
    {"optimize.k_phi", {"0", "4.9e-324", "1e20", "2147483648"}},
    // dt longer than duration: no step.
    {"optimize.dt", {"1e300", "1e20", "2147483648"}},
    {"optimize.duration", {"4.9e-324"}},  // zero steps
    {"optimize.max_linear_speed", {"4.9e-324"}},
    {"optimize.max_angular_speed", {"4.9e-324"}},
    {"optimize.stop.window", {"1e300", "4.9e-324", "1e20", "2147483648"}},
    {"optimize.stop.rel_tol", {"1e300", "4.9e-324", "1e20", "2147483648"}},
    {"optimize.random_init.seed", {"0", "2147483648"}},  // integers up to 2^53
    {"optimize.target_covered_fraction", {"4.9e-324"}},
    // A step longer than the box: one position.
    {"optimize.candidate_grid.step[0]", {"1e300", "1e20", "2147483648"}},
    {"optimize.candidate_grid.box.max[0]", {"0", "4.9e-324"}},
    {"output.heatmap.resolution", {}},
};

// The keys validate cannot judge (the heat map's layout is made by evaluate).
const std::set<std::string> kEvaluateKeys = {"output.heatmap.resolution"};

std::vector<Case> NumericCases() {
  std::vector<Case> cases;
  for (const auto& [key, unused] : kDefaults) {
    for (const std::string& v : kExtremes) {
      Case c;
      c.cls = "numeric";
      c.name = key + " = " + v;
      c.yaml = SceneWith(key, v);
      c.command = kEvaluateKeys.count(key) ? "evaluate" : "validate";
      const auto allowed = kAllowed.find(key);
      c.exit = allowed != kAllowed.end() && allowed->second.count(v) ? 0 : 2;
      c.expect = key;
      cases.push_back(c);
    }
  }
  for (const char* key : {"position", "rotation"}) {
    for (const std::string& v : kExtremes) {
      Case c;
      c.cls = "numeric";
      c.name = std::string("candidates ") + key + " = " + v;
      c.yaml = test::Sub(SceneWith(), "  candidate_grid:", "  candidates: candidates.yaml\n  x:");
      c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
      std::string cand = test::Sub(kCandidatesTemplate, "{position}", key[0] == 'p' ? v : "5");
      c.candidates = test::Sub(cand, "{rotation}", key[0] == 'r' ? v : "180");
      c.command = "optimize --method greedy";
      const bool ok = v == "0" || v == "-1" || v == "4.9e-324";
      c.exit = ok ? 0 : 2;
      c.expect = std::string("sensors[0].") + (key[0] == 'p' ? "position[0]" : "rotation_deg[0]");
      cases.push_back(c);
    }
  }
  return cases;
}

Case Make(const std::string& cls, const std::string& name, const std::string& yaml,
          const std::string& command, const std::string& expect) {
  Case c;
  c.cls = cls, c.name = name, c.yaml = yaml, c.command = command, c.expect = expect;
  return c;
}

std::vector<Case> DuplicateCases() {
  const std::string base = SceneWith();
  const std::vector<std::pair<std::string, std::string>> dups = {
      {"scene:\n", "scene:\n  mesh: city.obj\n"},  // top level: scene twice (below)
      {"  scale:", "  scale: 2\n  scale:"},
      {"  wide:\n", "  wide:\n    pixels: [1, 1]\n"},
      {"application:\n", "application:\n  decay: 0.1\n"},
      {"occlusion: {enabled: true,", "occlusion: {enabled: true, enabled: false,"},
      {"{model: wide, position: [14", "{model: wide, model: wide, position: [14"},
      {"optimize:\n", "optimize:\n  dt: 0.2\n"},
      {"stop: {window:", "stop: {rel_tol: 1, window: 1, window:"},
      {"random_init: {seed:", "random_init: {seed: 2, seed:"},
      {"heatmap: {resolution:", "heatmap: {field: k, resolution:"},
      {"bounds: {min: [", "bounds: {max: [1, 1, 1], min: ["},
  };
  const std::vector<std::string> keys = {"scene",
                                         "scene.mesh",
                                         "models.wide.pixels",
                                         "application.decay",
                                         "application.occlusion.enabled",
                                         "sensors[1].model",
                                         "optimize.dt",
                                         "optimize.stop.window",
                                         "optimize.random_init.seed",
                                         "output.heatmap.resolution",
                                         "sensors[0].bounds.max"};
  std::vector<Case> cases;
  for (std::size_t i = 0; i < dups.size(); ++i) {
    std::string y = test::Sub(base, dups[i].first, dups[i].second);
    if (i == 0) y += "scene:\n  mesh: city.obj\n";
    cases.push_back(Make("duplicate", keys[i], y, "validate", "duplicate key"));
  }
  // Two models of the same name (yaml-cpp keeps both; the first used to win silently).
  cases.push_back(Make("duplicate", "models.wide twice",
                       test::Sub(base, "application:\n",
                                 "  wide:\n    receiver_fov_deg: [10, 10]\n    pixels: [1, 1]\n"
                                 "    pulse_width_ns: 10\n    nominal_range: 15\napplication:\n"),
                       "validate", "models.wide (line"));
  Case c =
      Make("duplicate", "candidates file", "", "optimize --method greedy", "duplicate key 'model'");
  c.yaml = test::Sub(base, "  candidate_grid:", "  candidates: candidates.yaml\n  x:");
  c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
  c.candidates = "sensors:\n  - {model: wide, model: wide, position: [5, 5, 6]}\n";
  cases.push_back(c);
  return cases;
}

std::vector<Case> ControlCharacterCases() {
  const std::string base = SceneWith();
  std::vector<Case> cases;
  cases.push_back(Make("control", "model name", test::Sub(base, "  wide:\n", "  \"w\\x01ide\":\n"),
                       "validate", "control character"));
  cases.push_back(
      Make("control", "sensor model reference",
           test::Sub(base, "{model: wide, position: [14", "{model: \"wi\\x7fde\", position: [14"),
           "validate", "sensors[1].model"));
  cases.push_back(Make("control", "mesh path",
                       test::Sub(base, "mesh: city.obj", "mesh: \"ci\\tty.obj\""), "validate",
                       "scene.mesh"));
  Case c =
      Make("control", "candidates path", "", "optimize --method greedy", "optimize.candidates");
  c.yaml = test::Sub(base, "  candidate_grid:", "  candidates: \"cand\\x1bidates.yaml\"\n  x:");
  c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
  cases.push_back(c);
  // A megabyte-long unknown key and model reference: the message quotes 40 characters.
  const std::string huge(1 << 20, 'k');
  cases.push_back(Make("control", "huge up_axis",
                       test::Sub(base, "  scale:", "  up_axis: " + huge + "\n  scale:"), "validate",
                       "kkk..."));
  cases.push_back(
      Make("control", "huge model reference",
           test::Sub(base, "{model: wide, position: [14", "{model: " + huge + ", position: [14"),
           "validate", "kkk..."));
  return cases;
}

std::vector<Case> CountCases() {
  const std::string base = SceneWith();
  std::vector<Case> cases;
  cases.push_back(Make("counts", "random_init.count 70000",
                       test::Sub(base, "count: 3", "count: 70000"), "validate",
                       "optimize.random_init.count"));
  cases.push_back(Make("counts", "max_sensors 70000",
                       test::Sub(base, "max_sensors: 2", "max_sensors: 70000"), "validate",
                       "optimize.max_sensors"));
  // 201 x 201 positions x 2 rotations: 80802 candidates.
  cases.push_back(Make("counts", "candidate_grid 80802",
                       test::Sub(test::Sub(base, "step: [10, 10, 0]", "step: [0.1, 0.1, 0]"),
                                 "rotations_deg: [[", "rotations_deg: [[0, 0, 0], ["),
                       "validate", "optimize.candidate_grid"));
  std::string sensors = "sensors:\n";
  for (int i = 0; i < 65535; ++i) sensors += "  - {model: wide, position: [5, 5, 6]}\n";
  Case c = Make("counts", "candidates 65535", "", "optimize --method greedy", "65535 candidates");
  c.yaml = test::Sub(base, "  candidate_grid:", "  candidates: candidates.yaml\n  x:");
  c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
  c.candidates = sensors;
  cases.push_back(c);
  cases.push_back(Make(
      "counts", "sensors 65535",
      base.substr(0, base.find("sensors:")) + "sensors: [" +
          [] {
            std::string l;
            for (int i = 0; i < 65535; ++i) l += i ? ",0" : "0";
            return l;
          }() +
          "]\n",
      "validate", "more than 65534 sensors"));
  return cases;
}

std::vector<Case> MaxEdgeAndSizeCases() {
  const std::string base = SceneWith();
  std::vector<Case> cases;
  // Was a stack overflow (exit 139) in SubdivisionLeafCount.
  cases.push_back(Make("max_edge", "1e-15", test::Sub(base, "max_edge: 0", "max_edge: 1.0e-15"),
                       "validate", "scene.max_edge"));
  // plate.obj (40 m square, 2 triangles) at 0.01 m: 1.3e8 points, 22 GB; the guard of 4e8
  // points let it through.
  Case c = Make("max_edge", "0.01 on a 40 m plate",
                test::Sub(test::Sub(base, "max_edge: 0", "max_edge: 0.01"), "mesh: city.obj",
                          "mesh: plate.obj"),
                "validate", "scene.max_edge: max_edge 0.01 m makes 1.34218e+08 task points");
  cases.push_back(c);
  cases.push_back(Make("steps", "duration 1e7 s at dt 0.1",
                       test::Sub(base, "duration: 0.2", "duration: 1.0e7"), "validate",
                       "optimize.duration (line"));
  cases.push_back(Make("steps", "dt 1e-9", test::Sub(base, "dt: 0.1", "dt: 1.0e-9"), "validate",
                       "makes 2e+08 steps"));
  cases.push_back(Make("depth_render", "[1000000, 1000000]",
                       test::Sub(base, "depth_render: [16, 8]", "depth_render: [1000000, 1000000]"),
                       "depth --sensor 0", "models.wide.depth_render"));
  cases.push_back(
      Make("depth_render", "[100000, 1000] x 64^2",
           test::Sub(test::Sub(base, "depth_render: [16, 8]", "depth_render: [100000, 1000]"),
                     "samples_per_pixel: 1", "samples_per_pixel: 64"),
           "depth --sensor 0", "models.wide.depth_render"));
  // A vertex at 1e300 (its cross product is inf) is too far out, as one at 2e7 is.
  cases.push_back(Make("far vertex", "1e300", test::Sub(base, "mesh: city.obj", "mesh: far.obj"),
                       "validate", "lies more than 1e7 m from the origin"));
  cases.push_back(
      Make("far vertex", "scale 1e6 overflows",
           test::Sub(test::Sub(base, "mesh: city.obj", "mesh: big.obj"), "scale: 1", "scale: 1e6"),
           "validate", "lies more than 1e7 m from the origin"));
  return cases;
}

std::vector<Case> FileCases(const fs::path& dir) {
  const std::string base = SceneWith();
  std::vector<Case> cases;
  auto path_case = [&](const std::string& name, const std::string& path,
                       const std::string& expect) {
    Case c = Make("files", name, "", "validate", expect);
    c.scene_path = path;
    cases.push_back(c);
  };
  path_case("scene is a directory", dir.string(), "is not a regular file (a directory)");
  path_case("scene is a FIFO", (dir / "fifo").string(), "is not a regular file");
  path_case("scene is /dev/zero", "/dev/zero", "is not a regular file");
  path_case("scene over 64 MiB", (dir / "huge.yaml").string(), "over the limit of 64 MiB");
  for (const char* mesh : {"/dev/zero", "fifo", "."})
    cases.push_back(Make("files", std::string("mesh ") + mesh,
                         test::Sub(base, "mesh: city.obj", std::string("mesh: ") + mesh),
                         "validate", "scene.mesh"));
  for (const char* cand : {"/dev/zero", "fifo", ".", "huge.yaml"}) {
    Case c = Make("files", std::string("candidates ") + cand, "", "optimize --method greedy",
                  std::string(cand) == "huge.yaml" ? "over the limit" : "is not a regular file");
    c.yaml = test::Sub(base, "  candidate_grid:", std::string("  candidates: ") + cand + "\n  x:");
    c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
    cases.push_back(c);
  }
  cases.push_back(Make("nesting", "1e5 [", base + "output: " + std::string(100000, '['), "validate",
                       "nested deeper than"));
  std::string block = base.substr(0, base.find("output:")) + "output:\n";
  for (int i = 1; i < 2000; ++i) block += std::string(i, ' ') + "a:\n";
  cases.push_back(Make("nesting", "2000 block levels", block, "validate", "nested deeper than"));
  Case c =
      Make("nesting", "candidates 1e5 {", "", "optimize --method greedy", "nested deeper than");
  c.yaml = test::Sub(base, "  candidate_grid:", "  candidates: candidates.yaml\n  x:");
  c.yaml = test::Sub(c.yaml, "  x: {model", "  # {model");
  c.candidates = "sensors: " + std::string(100000, '{');
  cases.push_back(c);
  return cases;
}

// The files of a folder, by name, with their bytes (the >64 MiB sparse file left out).
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.file_size() < (std::uintmax_t{1} << 26))
      files[e.path().filename().string()] = test::ReadText(e.path());
  return files;
}

// Whether stderr names `key`: the key itself, or its vector (a list's error names the list),
// or the model with the key's name (a sensing region both ends of which are named).
bool NamesKey(const std::string& err, const std::string& key) {
  const std::string vector =
      key.substr(0, key.find_last_of('[') < key.size() && key.back() == ']' ? key.find_last_of('[')
                                                                            : key.size());
  if (err.find(vector) != std::string::npos) return true;
  const std::size_t leaf = vector.find_last_of('.');
  return err.find(vector.substr(0, leaf)) != std::string::npos &&
         err.find(vector.substr(leaf)) != std::string::npos;
}

struct Outcome {
  int status = -1;
  std::string err;
  bool out_exists = false, inputs_unchanged = false;
};

// Runs case `c` in its own folder (links to the shared inputs), the way a user would.
Outcome RunCase(const Case& c, const fs::path& shared, const fs::path& folder, const fs::path& logs,
                bool in_process) {
  fs::create_directories(folder);
  for (const char* f : {"city.obj", "plate.obj", "far.obj", "big.obj", "fifo", "huge.yaml"})
    fs::create_symlink(shared / f, folder / f);
  const fs::path scene = c.scene_path.empty() ? folder / "scene.yaml" : fs::path(c.scene_path);
  if (c.scene_path.empty()) test::WriteText(scene, c.yaml);
  if (!c.candidates.empty()) test::WriteText(folder / "candidates.yaml", c.candidates);
  const auto before = Snapshot(folder);
  const fs::path out = folder / "out";
  std::string args = c.command;
  const std::string verb = c.command.substr(0, c.command.find(' '));
  args.insert(verb.size(), " '" + scene.string() + "'");
  if (verb != "validate") args += " --quiet --out '" + out.string() + "'";
  const fs::path err = logs / (folder.filename().string() + ".err");
  const std::string cmd = "FLASHCOV_NO_REEXEC=1 timeout 60 " + std::string(FLASHCOV_BINARY) + " " +
                          args + " >/dev/null 2>'" + err.string() + "'";
  Outcome o;
  if (in_process) {
    // What `flashcov validate` does, and main's exit status for it, without a process start
    // (the numeric cases are most of the table; a crash here fails the test all the same).
    try {
      SessionOptions so;
      so.need_rays = false;
      so.load.allow_no_sensors = true;
      (void)OpenSession(scene, so);
      o.status = 0;
    } catch (const InputError& e) {
      o.status = 2;
      o.err = std::string("error: ") + e.what() + "\n";
    } catch (const std::exception& e) {
      o.status = 1;
      o.err = std::string("internal error: ") + e.what() + "\n";
    }
  } else {
    const int raw = std::system(cmd.c_str());
    o.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    o.err = test::ReadText(err);
  }
  o.out_exists = fs::exists(out);
  fs::remove_all(out);
  o.inputs_unchanged = Snapshot(folder) == before;
  fs::remove_all(folder);
  return o;
}

TEST(Hostile, EveryCaseIsExit2NamingTheKeyOrAnAllowedRun) {
  const fs::path dir = test::TempDir("hostile");
  RawMesh city;
  test::AddGrid(city, 0, 0, 20, 20, 0, 4);
  test::AddWallX(city, 8, 2, 18, 0, 3);
  test::WriteText(dir / "city.obj", test::ObjText(city));
  RawMesh plate;
  test::AddGrid(plate, 0, 0, 40, 40, 0, 1);
  test::WriteText(dir / "plate.obj", test::ObjText(plate));
  RawMesh far = city;  // one more triangle, with a vertex at 1e300 (its area test overflows)
  far.positions.insert(far.positions.end(), {1e300, 5, 0});
  far.triangles.insert(far.triangles.end(),
                       {0, 1, static_cast<std::uint32_t>(far.VertexCount() - 1)});
  test::WriteText(dir / "far.obj", test::ObjText(far));
  // A vertex at 1e303 that scale 1e6 overflows to inf.
  test::WriteText(dir / "big.obj", "v 0 0 0\nv 1 0 0\nv 0 1e303 0\nf 1 2 3\nv 0 1 0\nf 1 2 4\n");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  {
    std::ofstream(dir / "huge.yaml") << "scene:\n";
    fs::resize_file(dir / "huge.yaml", (std::uintmax_t{64} << 20) + 1);  // sparse
  }
  const fs::path logs = dir / "logs";
  fs::create_directories(logs);

  std::vector<Case> cases = NumericCases();
  for (auto* more : {&DuplicateCases, &ControlCharacterCases, &CountCases, &MaxEdgeAndSizeCases})
    for (Case& c : more()) cases.push_back(c);
  for (Case& c : FileCases(dir)) cases.push_back(c);
  // The base scene itself runs, by every command the cases use.
  for (const char* cmd : {"validate", "evaluate", "optimize --method greedy", "depth --sensor 0"})
    cases.push_back(Make("base", cmd, SceneWith(), cmd, ""));
  for (Case& c : cases)
    if (c.expect.empty()) c.exit = 0;

  // The command line's cases on two threads (a run is mostly process start), the numeric
  // validate cases in this process on the main thread beside them.
  auto in_process = [](const Case& c) { return c.cls == "numeric" && c.command == "validate"; };
  std::vector<Outcome> outcomes(cases.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i; (i = next++) < cases.size();)
      if (!in_process(cases[i]))
        outcomes[i] = RunCase(cases[i], dir, dir / ("c" + std::to_string(i)), logs, false);
  };
  std::thread first(worker), second(worker);
  for (std::size_t i = 0; i < cases.size(); ++i)
    if (in_process(cases[i]))
      outcomes[i] = RunCase(cases[i], dir, dir / ("c" + std::to_string(i)), logs, true);
  first.join();
  second.join();

  std::map<std::string, int> per_class;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const Outcome& r = outcomes[i];
    ++per_class[c.cls];
    SCOPED_TRACE(c.cls + ": " + c.name);
    const std::string err = r.err.substr(0, 300);
    ASSERT_NE(r.status, -1) << "killed by a signal: " << err;
    EXPECT_NE(r.status, 1) << err;
    EXPECT_EQ(r.status, c.exit) << err;
    if (c.exit == 2 && r.status == 2) {
      EXPECT_EQ(test::CountLines(r.err), 1) << err;
      EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << err;
      EXPECT_TRUE(c.cls == "numeric" ? NamesKey(r.err, c.expect)
                                     : r.err.find(c.expect) != std::string::npos)
          << c.expect << " not in: " << err;
      EXPECT_LT(r.err.size(), 600u) << err;  // no value echoed whole
      EXPECT_FALSE(r.out_exists);
    }
    EXPECT_TRUE(r.inputs_unchanged);  // nothing written beside the inputs, none changed
  }
  for (const auto& [cls, n] : per_class) std::printf("  %-12s %d cases\n", cls.c_str(), n);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flashcov
