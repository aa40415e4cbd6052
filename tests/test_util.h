// Helpers for tests: temporary folders, small meshes with known geometry, running the CLI.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "engine/coverage/evaluator.h"
#include "engine/world/mesh_io.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"

namespace flashcov::test {

namespace fs = std::filesystem;

inline fs::path TempDir(const std::string& name) {
  static std::mt19937_64 rng(std::random_device{}());
  fs::path p = fs::temp_directory_path() /
               ("flashcov_test_" + name + "_" + std::to_string(rng() % 1000000000));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

inline void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

inline std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A bi-static model with a baseline and a toe-in: every constraint of D_E can be active.
inline SensorModel BistaticModel() {
  SensorModel m;
  m.name = "bi";
  m.receiver_fov_azimuth = DegToRad(60);
  m.receiver_fov_elevation = DegToRad(40);
  // The elliptic cone is 1.2 times wider than the pyramid along both axes: the pyramid's faces
  // bound D_E near their middles, the cone near the pyramid's edges.
  m.emitter_divergence = std::array<double, 2>{2 * std::atan(1.2 * std::tan(DegToRad(30))),
                                               2 * std::atan(1.2 * std::tan(DegToRad(20)))};
  m.emitter_baseline = Vec3(0.05, -0.03, 0.02);
  m.emitter_rotation = Vec3(DegToRad(1), DegToRad(-1.5), DegToRad(2));  // toe-in
  m.width_px = 64;
  m.height_px = 32;
  m.pulse_width_s = 10e-9;  // R_c ≈ 1.5 m
  m.nominal_range = 8;
  return m;
}

// A square grid in the plane z = `z` from (x0, y0) to (x1, y1), n × n cells, 2 triangles per cell,
// normals +Z (counter-clockwise seen from above).
inline void AddGrid(RawMesh& m, double x0, double y0, double x1, double y1, double z, int n) {
  const auto base = static_cast<std::uint32_t>(m.VertexCount());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      m.positions.push_back(x0 + (x1 - x0) * i / n);
      m.positions.push_back(y0 + (y1 - y0) * j / n);
      m.positions.push_back(z);
    }
  auto id = [&](int i, int j) { return base + static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
}

// A vertical wall (two triangles) in the plane x = `x`, from y0 to y1 and z0 to z1, normal −X.
inline void AddWallX(RawMesh& m, double x, double y0, double y1, double z0, double z1) {
  const auto b = static_cast<std::uint32_t>(m.VertexCount());
  for (double y : {y0, y1})
    for (double z : {z0, z1}) m.positions.insert(m.positions.end(), {x, y, z});
  // vertices: 0 (y0,z0), 1 (y0,z1), 2 (y1,z0), 3 (y1,z1)
  m.triangles.insert(m.triangles.end(), {b, b + 1, b + 2, b + 2, b + 1, b + 3});
}

// A horizontal rectangle (roof/plate) at height z, normal +Z.
inline void AddPlate(RawMesh& m, double x0, double y0, double x1, double y1, double z) {
  AddGrid(m, x0, y0, x1, y1, z, 1);
}

// A small city with occlusion: a 20 m × 20 m ground (40 × 40 cells), a wall at x = 8 (y from
// 2 to 18, 3 m high) and a 3 m × 3 m roof 4 m up.
inline RawMesh WallAndBoxCity() {
  RawMesh m;
  AddGrid(m, 0, 0, 20, 20, 0, 40);
  AddWallX(m, 8, 2, 18, 0, 3);
  AddPlate(m, 12, 12, 15, 15, 4);
  return m;
}

inline std::string ObjText(const RawMesh& m) {
  std::ostringstream os;
  os.precision(17);
  for (std::size_t v = 0; v < m.VertexCount(); ++v)
    os << "v " << m.positions[3 * v] << " " << m.positions[3 * v + 1] << " "
       << m.positions[3 * v + 2] << "\n";
  for (std::size_t t = 0; t < m.TriangleCount(); ++t)
    os << "f " << m.triangles[3 * t] + 1 << " " << m.triangles[3 * t + 1] + 1 << " "
       << m.triangles[3 * t + 2] + 1 << "\n";
  return os.str();
}

// A parsed scene (its mesh files are not read), a world built from `mesh`, and its BVH.
struct SceneFixture {
  Scene scene;
  World world;
  std::unique_ptr<RayScene> rays;
  Evaluator Eval() const { return Evaluator(scene, world, rays.get()); }
  void Build(const std::string& yaml, const RawMesh& mesh) {
    scene = ParseScene(yaml, "s.yaml", ".", {}, /*check_mesh_files=*/false);
    world = BuildWorld(scene, {mesh}, {"m.obj"});
    rays = std::make_unique<RayScene>(world.vertices_f.data(), world.vertices.size() / 3,
                                      world.triangles.data(), world.TriangleCount());
  }
};

// A fixture built from a scene text and a mesh.
inline std::unique_ptr<SceneFixture> MakeFixture(const std::string& yaml, const RawMesh& mesh) {
  auto f = std::make_unique<SceneFixture>();
  f->Build(yaml, mesh);
  return f;
}

// A scene with the bi-static model "bi" (60 x 40 deg, 64 x 32 px, 10 ns, 8 m) at the origin,
// with `model_extra` model keys, `app_extra` application keys and the `sensors` list.
inline std::string BiSceneText(const std::string& model_extra, const std::string& app_extra,
                               const std::string& sensors, const std::string& scene_extra = "") {
  return "scene:\n  mesh: m.obj\n  origin: [0, 0, 0]\n" + scene_extra +
         "models:\n  bi:\n    receiver_fov_deg: [60, 40]\n    pixels: [64, 32]\n"
         "    pulse_width_ns: 10\n    nominal_range: 8\n" +
         model_extra + "application:\n  acceptable_view_angle_deg: 60\n" +
         (app_extra.find("decay") == std::string::npos ? std::string("  decay: 0.3\n")
                                                       : std::string()) +
         app_extra + "sensors:\n" + sensors;
}

// The VU8 of the paper over ground.obj, one sensor 6 m up looking down: the base scene the
// scene and task point tests vary.
inline const char* kBase = R"(
scene:
  mesh: ground.obj
models:
  vu8:
    receiver_fov_deg: [92, 3]
    emitter_divergence_deg: [100, 3]
    pixels: [8, 1]
    pulse_width_ns: 20
    nominal_range: 34
application:
  acceptable_view_angle_deg: 60
sensors:
  - {model: vu8, position: [10, 10, 6], rotation_deg: [180, 0, 0]}
)";

// The `wide` model (90° × 60°, 64 × 32 px, 10 ns, 15 m) and a 70° view angle: the models and
// application of the command-line suites' scenes over WallAndBoxCity.
inline const std::string kWideModelAndApplication = R"(models:
  wide:
    receiver_fov_deg: [90, 60]
    emitter_divergence_deg: [100, 70]
    pixels: [64, 32]
    pulse_width_ns: 10
    nominal_range: 15
application:
  acceptable_view_angle_deg: 70
)";

// Replaces the first `key` in `s` by `value`.
inline std::string Sub(std::string s, const std::string& key, const std::string& value) {
  return s.replace(s.find(key), key.size(), value);
}

struct CliResult {
  int status = -1;
  std::string out, err;
};

// Runs the flashcov binary with `args` (a shell-quoted string), capturing stdout and stderr;
// `env` ("NAME=value ...") is set for that run alone.
inline CliResult RunCli(const std::string& args, const std::string& env = "") {
  const fs::path dir = TempDir("cli");
  const std::string cmd = env + (env.empty() ? "" : " ") + std::string(FLASHCOV_BINARY) + " " +
                          args + " >" + (dir / "out").string() + " 2>" + (dir / "err").string();
  CliResult r;
  const int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadText(dir / "out");
  r.err = ReadText(dir / "err");
  fs::remove_all(dir);
  return r;
}

inline int CountLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace flashcov::test
