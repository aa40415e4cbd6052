// Tests for engine/gencity and `flashcov gencity`: determinism, size, closed outward boxes,
// poles and the scene files they make, the ground under a building mesh.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include <utility>

#include "engine/tools/gencity.h"
#include "engine/world/scene.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {

namespace fs = std::filesystem;

Vec3 Vertex(const RawMesh& m, std::uint32_t v) {
  return {m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
}

Vec3 FaceNormal(const RawMesh& m, std::size_t t) {
  const Vec3 a = Vertex(m, m.triangles[3 * t]), b = Vertex(m, m.triangles[3 * t + 1]),
             c = Vertex(m, m.triangles[3 * t + 2]);
  return (b - a).cross(c - a);
}

TEST(GenCity, SameSeedSameBytesOtherSeedOtherBytes) {
  const fs::path dir = test::TempDir("gencity_det");
  CityOptions o;
  o.triangles = 20000;
  o.seed = 7;
  WritePlyBinary(dir / "a.ply", GenerateCity(o).mesh);
  WritePlyBinary(dir / "b.ply", GenerateCity(o).mesh);
  o.seed = 8;
  WritePlyBinary(dir / "c.ply", GenerateCity(o).mesh);
  const std::string a = test::ReadText(dir / "a.ply");
  EXPECT_GT(a.size(), 100000u);
  EXPECT_EQ(a, test::ReadText(dir / "b.ply"));
  EXPECT_NE(a, test::ReadText(dir / "c.ply"));
  // The file reads back as the mesh that was written.
  const RawMesh back = ReadMeshFile(dir / "c.ply");
  const RawMesh orig = GenerateCity(o).mesh;
  EXPECT_EQ(back.positions, orig.positions);
  EXPECT_EQ(back.triangles, orig.triangles);
  fs::remove_all(dir);
}

TEST(GenCity, TriangleCountCloseToTarget) {
  for (std::uint64_t n : {1000ull, 5000ull, 20000ull, 123457ull, 1000000ull}) {
    CityOptions o;
    o.triangles = n;
    const GeneratedCity c = GenerateCity(o);
    const double rel =
        std::abs(static_cast<double>(c.mesh.TriangleCount()) / static_cast<double>(n) - 1);
    EXPECT_LT(rel, n >= 10000 ? 0.01 : 0.05) << n << " -> " << c.mesh.TriangleCount();
    EXPECT_EQ(c.mesh.TriangleCount(),
              c.BuildingTriangles() + 2 * c.ground_cells_x * c.ground_cells_y);
    EXPECT_GT(c.buildings, 0u);
  }
  // The extent grows with sqrt(N) at a fixed density: 100 x the triangles, about 10 x the side.
  CityOptions small, large;
  small.triangles = 100000;
  large.triangles = 10000000;
  const double ratio = PlanCity(large).half_extent / PlanCity(small).half_extent;
  EXPECT_NEAR(ratio, 10.0, 0.6);
}

TEST(GenCity, BuildingsAreClosedOutwardBoxesOnTheGround) {
  CityOptions o;
  o.triangles = 30000;
  o.seed = 3;
  const GeneratedCity c = GenerateCity(o);
  const RawMesh& m = c.mesh;
  ASSERT_GT(c.buildings, 10u);
  for (std::size_t b = 0; b < c.buildings; ++b) {
    const std::size_t t0 = b * kBoxTriangles;
    // The box's bounds and every edge's use count (directed).
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (std::size_t t = t0; t < t0 + kBoxTriangles; ++t)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v0 = m.triangles[3 * t + k], v1 = m.triangles[3 * t + (k + 1) % 3];
        lo = lo.cwiseMin(Vertex(m, v0));
        hi = hi.cwiseMax(Vertex(m, v0));
        ++edges[{v0, v1}];
      }
    EXPECT_EQ(lo.z(), 0.0) << "building " << b;
    const Vec3 size = hi - lo;
    EXPECT_GE(size.x(), kFootprintMin - 1e-3);
    EXPECT_LE(size.x(), kFootprintMax + 1e-3);
    EXPECT_GE(size.z(), kHeightMin - 1e-3);
    EXPECT_LE(size.z(), kHeightMax + 1e-3);
    // Closed with the ground: every edge has its reverse, except the four base edges.
    int boundary = 0;
    for (const auto& [e, count] : edges) {
      EXPECT_EQ(count, 1);
      if (!edges.count({e.second, e.first})) {
        ++boundary;
        EXPECT_EQ(Vertex(m, e.first).z(), 0.0);
        EXPECT_EQ(Vertex(m, e.second).z(), 0.0);
      }
    }
    EXPECT_EQ(boundary, 4) << "building " << b;
    // Outward: the signed volume about a point of the base plane is the box's volume, and
    // every face normal points away from the centre.
    const Vec3 base_centre(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0.0);
    const Vec3 centre = 0.5 * (lo + hi);
    double volume = 0;
    for (std::size_t t = t0; t < t0 + kBoxTriangles; ++t) {
      const Vec3 a = Vertex(m, m.triangles[3 * t]) - base_centre;
      const Vec3 bb = Vertex(m, m.triangles[3 * t + 1]) - base_centre;
      const Vec3 cc = Vertex(m, m.triangles[3 * t + 2]) - base_centre;
      volume += a.dot(bb.cross(cc)) / 6;
      const Vec3 face_centre = (a + bb + cc) / 3 + base_centre;
      EXPECT_GT(FaceNormal(m, t).dot(face_centre - centre), 0) << "building " << b << " tri " << t;
    }
    EXPECT_NEAR(volume, size.x() * size.y() * size.z(), 1e-6 * size.prod());
  }
  // The ground faces up and lies at z = 0.
  for (std::size_t t = c.BuildingTriangles(); t < m.TriangleCount(); ++t) {
    const Vec3 n = FaceNormal(m, t);
    EXPECT_GT(n.z(), 0);
    EXPECT_EQ(Vertex(m, m.triangles[3 * t]).z(), 0.0);
  }
}

TEST(GenCity, PolesStandAtIntersectionsAndLookDownTheStreet) {
  CityOptions o;
  o.triangles = 100000;
  const CityLayout layout = PlanCity(o);
  PoleOptions po;
  po.count = 9;
  const std::vector<PolePose> poles = CityPoles(layout, po);
  ASSERT_EQ(poles.size(), 9u);
  std::set<std::pair<double, double>> seen;
  for (const PolePose& p : poles) {
    EXPECT_EQ(p.position.z(), po.height_m);
    EXPECT_EQ(p.look_at.z(), 0.0);
    EXPECT_NEAR((p.look_at - p.position).head<2>().norm(), po.look_distance_m, 1e-12);
    // On a street centreline crossing: x and y are intersection coordinates.
    const double fx = (p.position.x() - layout.Intersection(0)) / kBlockPeriod;
    const double fy = (p.position.y() - layout.Intersection(0)) / kBlockPeriod;
    EXPECT_EQ(fx, std::round(fx));
    EXPECT_EQ(fy, std::round(fy));
    EXPECT_TRUE(seen.insert({p.position.x(), p.position.y()}).second);
  }
  // Too many poles for the city is bad input.
  po.count = (layout.blocks_per_side + 1) * (layout.blocks_per_side + 1) + 1;
  EXPECT_THROW(CityPoles(layout, po), InputError);
}

TEST(GenCity, PolesYamlParsesAsSceneSensors) {
  CityOptions o;
  o.triangles = 20000;
  PoleOptions po;
  po.count = 5;
  const std::vector<PolePose> poles = CityPoles(PlanCity(o), po);
  const std::string yaml = std::string("scene:\n  mesh: city.ply\nmodels:\n  wide120:\n") +
                           "    receiver_fov_deg: [120, 30]\n    pixels: [128, 32]\n"
                           "    pulse_width_ns: 5\n    nominal_range: 60\n"
                           "application:\n  acceptable_view_angle_deg: 70\n" +
                           PolesYaml(poles, kBenchModelName);
  const Scene s = ParseScene(yaml, "test.yaml", ".", {}, /*check_mesh_files=*/false);
  ASSERT_EQ(s.sensors.size(), 5u);
  for (std::size_t i = 0; i < poles.size(); ++i) {
    EXPECT_EQ(s.sensors[i].pose.position, poles[i].position);
    // Boresight (third column of R) points down toward the look_at point.
    const Mat3 R = RotationFromEuler<double>(s.sensors[i].pose.euler);
    const Vec3 want = (poles[i].look_at - poles[i].position).normalized();
    EXPECT_NEAR((R.col(2) - want).norm(), 0, 1e-9);
    EXPECT_LT(R.col(2).z(), -0.5);
  }
}

TEST(GenCity, CliWritesMeshSensorsAndALoadableScene) {
  const fs::path dir = test::TempDir("gencity_cli");
  const auto r =
      test::RunCli("gencity --triangles 20000 --seed 2 --out " + (dir / "m" / "city.ply").string() +
                   " --sensors " + (dir / "sensors.yaml").string() + " --sensor-count 4 --scene " +
                   (dir / "s" / "scene.yaml").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("triangles"), std::string::npos) << r.out;
  const Scene s = LoadScene(dir / "s" / "scene.yaml");
  EXPECT_EQ(s.sensors.size(), 4u);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(fs::weakly_canonical(s.meshes[0]), fs::weakly_canonical(dir / "m" / "city.ply"));
  EXPECT_NE(test::ReadText(dir / "s" / "scene.yaml").find("mesh: ../m/city.ply"),
            std::string::npos);
  EXPECT_EQ(s.models.size(), 1u);
  EXPECT_EQ(s.models[0].name, "wide120");
  const std::string sensors = test::ReadText(dir / "sensors.yaml");
  EXPECT_EQ(test::CountLines(sensors), 5);
  EXPECT_NE(test::ReadText(dir / "s" / "scene.yaml").find(sensors), std::string::npos);

  // Bad usage: exit 2 with a message, nothing written.
  for (const std::string& bad : std::vector<std::string>{
           "--triangles 20000 --seed 1", "--triangles 10 --seed 1 --out x.ply",
           "--triangles 20000 --seed 1 --out " + (dir / "y.ply").string() + " --sensors " +
               (dir / "y.yaml").string() + " --sensor-count 100000",
           "--triangles 20000 --seed 1 --out " + (dir / "z.ply").string() + " --scene " +
               (dir / "z.yaml").string() + " --sensor-count 1000"}) {
    const auto b = test::RunCli("gencity " + bad + " --quiet");
    EXPECT_EQ(b.status, 2) << bad << ": " << b.err;
    EXPECT_FALSE(b.err.empty());
  }
  EXPECT_FALSE(fs::exists(dir / "z.ply"));
  const auto h = test::RunCli("gencity --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("16 m wide"), std::string::npos);
  EXPECT_NE(h.out.find("footprint"), std::string::npos);
  fs::remove_all(dir);
}

// The bundled benchmark scenes were made by this generator: their sensors match it.
TEST(GenCity, BundledBenchScenesMatchTheGenerator) {
  const fs::path bench = fs::path(FLASHCOV_SOURCE_DIR) / "data" / "bench";
  for (const auto& [file, n, k, seed] : {std::tuple{"city1m.yaml", 1000000ull, 7, 1ull},
                                         std::tuple{"city10m.yaml", 10000000ull, 64, 1ull},
                                         std::tuple{"city200k.yaml", 200000ull, 7, 2ull}}) {
    CityOptions o;
    o.triangles = n;
    o.seed = seed;
    PoleOptions po;
    po.count = k;
    po.seed = seed;
    const std::string text = test::ReadText(bench / file);
    ASSERT_FALSE(text.empty()) << file;
    EXPECT_NE(text.find(PolesYaml(CityPoles(PlanCity(o), po), kBenchModelName)), std::string::npos)
        << file;
  }
}

// A tiny town without terrain: two boxes on different bases.
RawMesh TwoBuildings() {
  RawMesh m;
  const auto box = [&](double x0, double y0, double x1, double y1, double z0, double z1) {
    const auto b = static_cast<std::uint32_t>(m.VertexCount());
    for (double z : {z0, z1})
      for (const auto& c :
           {std::pair{x0, y0}, std::pair{x1, y0}, std::pair{x1, y1}, std::pair{x0, y1}})
        m.positions.insert(m.positions.end(), {c.first, c.second, z});
    for (std::uint32_t k = 0; k < 4; ++k) {
      const std::uint32_t k1 = (k + 1) % 4;
      m.triangles.insert(m.triangles.end(),
                         {b + k, b + k1, b + 4 + k1, b + k, b + 4 + k1, b + 4 + k});
    }
    m.triangles.insert(m.triangles.end(), {b + 4, b + 5, b + 6, b + 4, b + 6, b + 7});
  };
  box(0, 0, 20, 20, 100, 115);
  box(60, 0, 80, 20, 104, 110);
  return m;
}

TEST(GenCity, GroundUnderBuildingsStaysBelowTheirBases) {
  const RawMesh b = TwoBuildings();
  GroundOptions go;
  go.cell_m = 2;
  go.height_cell_m = 5;
  const Terrain terrain(b, go);
  EXPECT_DOUBLE_EQ(terrain.buildings().min_x, 0);
  EXPECT_DOUBLE_EQ(terrain.buildings().max_x, 80);
  EXPECT_DOUBLE_EQ(terrain.extent().min_x, -20);
  for (double x = 0; x <= 20; x += 0.5)
    for (double y = 0; y <= 20; y += 0.5) EXPECT_LE(terrain.HeightAt(x, y), 100.0 + 1e-12);
  for (double x = 60; x <= 80; x += 0.5)
    for (double y = 0; y <= 20; y += 0.5) EXPECT_LE(terrain.HeightAt(x, y), 104.0 + 1e-12);
  // Far from the low building the ground rises toward the high base, never above it.
  EXPECT_GT(terrain.HeightAt(75, 10), 100.5);
  const RawMesh g = GroundMesh(terrain, go);
  EXPECT_EQ(g.TriangleCount(), 2u * 60 * 30);  // 120 m x 60 m in 2 m cells
  for (std::size_t t = 0; t < g.TriangleCount(); ++t) EXPECT_GT(FaceNormal(g, t).z(), 0);

  OpenGroundPoleOptions po;
  po.pole.count = 6;
  po.candidate_spacing_m = 10;
  const std::vector<PolePose> poles = OpenGroundPoles(b, terrain, po);
  ASSERT_EQ(poles.size(), 6u);
  for (const PolePose& p : poles) {
    const double x = p.position.x(), y = p.position.y();
    const bool in_a = x > -2 && x < 22 && y > -2 && y < 22;
    const bool in_b = x > 58 && x < 82 && y > -2 && y < 22;
    EXPECT_FALSE(in_a || in_b) << x << ", " << y;
    EXPECT_NEAR(p.position.z(), terrain.HeightAt(x, y) + po.pole.height_m, 0.006);
    EXPECT_NEAR((p.look_at - p.position).head<2>().norm(), po.pole.look_distance_m, 0.02);
  }
  po.pole.count = 1000;
  EXPECT_THROW(OpenGroundPoles(b, terrain, po), InputError);
}

TEST(GenCity, CliGroundForWritesGroundAndScene) {
  const fs::path dir = test::TempDir("gencity_ground");
  test::WriteText(dir / "town.obj", test::ObjText(TwoBuildings()));
  const auto r =
      test::RunCli("gencity --ground-for " + (dir / "town.obj").string() + " --out " +
                   (dir / "ground.ply").string() + " --ground-cell 4 --sensor-count 1 --scene " +
                   (dir / "town.yaml").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const Scene s = LoadScene(dir / "town.yaml");
  ASSERT_EQ(s.sensors.size(), 1u);  // the one 25 m grid point clear of both buildings
  EXPECT_EQ(s.sensors[0].pose.position.head<2>(), Vec3(40, 10, 0).head<2>());
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.mesh_entries[0], "town.obj");
  EXPECT_EQ(s.mesh_entries[1], "ground.ply");
  EXPECT_EQ(ReadMeshFile(dir / "ground.ply").TriangleCount(), 2u * 30 * 15);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flashcov
