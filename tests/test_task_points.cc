// Task points (engine/world/task_points.h; sensors/README.md, "Task points"): centroids,
// normals and areas, the up axis, max_edge subdivision, degenerate triangles, far
// coordinates, the spatial order, relevance, and the Delft block's degenerates and origin.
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

Scene Parse(const std::string& text) {
  return ParseScene(text, "s.yaml", ".", {}, /*check_mesh_files=*/false);
}

Scene MeshScene(const std::string& extra_scene_keys = "") {
  return Parse(test::Sub(kBase, "  mesh: ground.obj\n", "  mesh: ground.obj\n" + extra_scene_keys));
}

TEST(World, TaskPointsCentroidNormalArea) {
  RawMesh m;
  m.positions = {0, 0, 0, 2, 0, 0, 0, 3, 0};
  m.triangles = {0, 1, 2};
  const World w = BuildWorld(MeshScene("  origin: [0, 0, 0]\n"), {m}, {"m.obj"});
  ASSERT_EQ(w.points.size(), 1u);
  EXPECT_NEAR(w.points.cx[0], 2.0 / 3, 1e-15);
  EXPECT_NEAR(w.points.cy[0], 1.0, 1e-15);
  EXPECT_NEAR(w.points.area[0], 3.0, 1e-15);
  EXPECT_EQ(w.points.nz[0], 1.0);  // counter-clockwise from above: +Z
  // Reversed winding flips the normal.
  m.triangles = {0, 2, 1};
  EXPECT_EQ(BuildWorld(MeshScene(), {m}, {"m.obj"}).points.nz[0], -1.0);
}

TEST(World, UpAxisYRotatesPlusNinetyAboutX) {
  // A Y-up triangle lying in the y = 0 plane (normal +Y) becomes Z-up with normal +Z;
  // (x, y, z) → (x, −z, y).
  RawMesh m;
  m.positions = {0, 0, 0, 0, 0, -1, 1, 0, 0};  // normal (0,0,-1)x(1,0,0) = (0,-1,0)... see below
  m.triangles = {0, 2, 1};                     // (1,0,0)x(0,0,-1) = (0,1,0): +Y up
  const World w = BuildWorld(MeshScene("  up_axis: y\n  origin: [0, 0, 0]\n"), {m}, {"m.obj"});
  EXPECT_NEAR(w.points.nz[0], 1.0, 1e-15);
  // Vertex (0, 0, −1) maps to (0, 1, 0).
  bool found = false;
  for (std::size_t v = 0; v < w.vertices.size() / 3; ++v)
    found |=
        std::abs(w.vertices[3 * v + 1] - 1.0) < 1e-15 && std::abs(w.vertices[3 * v + 2]) < 1e-15;
  EXPECT_TRUE(found);
}

TEST(World, YUpObjFileAndMeshList) {
  const auto dir = test::TempDir("world");
  // A Y-up OBJ: a quad in the x-z plane facing +Y, 10 m wide, at y = 2 (height 2 m).
  test::WriteText(dir / "yup.obj", "v 0 2 0\nv 10 2 0\nv 10 2 -10\nv 0 2 -10\nf 1 2 3 4\n");
  RawMesh g;
  test::AddGrid(g, 0, 0, 10, 10, 0, 2);
  test::WriteText(dir / "ground.obj", test::ObjText(g));
  std::string t = test::Sub(kBase, "  mesh: ground.obj\n",
                            "  mesh: [ground.obj, yup.obj]\n  up_axis: y\n  origin: [0, 0, 0]\n");
  const Scene s = ParseScene(t, dir / "s.yaml", dir, {}, true);
  const World w = LoadWorld(s);
  EXPECT_EQ(w.input_triangles, 8u + 2u);
  EXPECT_EQ(w.points.size(), 10u);
  // The Y-up quad: after rotation z = 2, normal +Z; the ground grid (z = 0 in its file) is
  // rotated as well: it becomes a vertical plane y = 0.
  double quad_area = 0;
  for (std::size_t i = 0; i < w.points.size(); ++i)
    if (std::abs(w.points.cz[i] - 2.0) < 1e-12) {
      EXPECT_NEAR(w.points.nz[i], 1.0, 1e-12);
      quad_area += w.points.area[i];
    }
  EXPECT_NEAR(quad_area, 100.0, 1e-9);
  fs::remove_all(dir);
}

TEST(World, MaxEdgeSubdivisionCounts) {
  RawMesh m;
  m.positions = {0, 0, 0, 4, 0, 0, 0, 4, 0};  // legs 4, hypotenuse 5.66
  m.triangles = {0, 1, 2};
  // Longest edge 5.66: L = 3 → one split (2.83) → 4 leaves; L = 1.5 → 16; L = 0.5 → 4^4 = 256.
  for (auto [L, want] : {std::pair{10.0, 1}, {3.0, 4}, {1.5, 16}, {0.5, 256}}) {
    const World w =
        BuildWorld(MeshScene("  max_edge: " + std::to_string(L) + "\n"), {m}, {"m.obj"});
    EXPECT_EQ(w.points.size(), static_cast<std::size_t>(want)) << "L = " << L;
    double area = 0;
    for (double a : w.points.area) area += a;
    EXPECT_NEAR(area, 8.0, 1e-12);
    for (std::size_t i = 0; i < w.points.size(); ++i) EXPECT_NEAR(w.points.nz[i], 1.0, 1e-15);
  }
  // The children order of engine/README.md: the first child is (v0, m01, m20), centroid (2/3, 2/3).
  const World w = BuildWorld(MeshScene("  max_edge: 3\n  origin: [0, 0, 0]\n"), {m}, {"m.obj"});
  EXPECT_NEAR(w.points.cx[0], 2.0 / 3, 1e-15);
  EXPECT_NEAR(w.points.cy[0], 2.0 / 3, 1e-15);
  EXPECT_NEAR(w.points.cx[3], 4.0 / 3, 1e-15);  // the middle child (m01, m12, m20)
  EXPECT_NEAR(w.points.cy[3], 4.0 / 3, 1e-15);
}

TEST(World, DegenerateTrianglesSkippedAndCounted) {
  RawMesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, std::nan(""), 0, 0};
  m.triangles = {0, 1, 2, 0, 1, 3 /* collinear */, 0, 0, 2 /* repeated */, 0, 1, 4 /* NaN */};
  const World w = BuildWorld(MeshScene(), {m}, {"m.obj"});
  EXPECT_EQ(w.skipped_triangles, 3u);
  EXPECT_EQ(w.points.size(), 1u);
  EXPECT_EQ(w.TriangleCount(), 1u);
  ASSERT_EQ(w.warnings.size(), 1u);
}

TEST(World, FarCoordinatesAreAnError) {
  RawMesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 2e7, 1, 0};
  m.triangles = {0, 1, 2};
  EXPECT_THROW(BuildWorld(MeshScene(), {m}, {"m.obj"}), InputError);
}

// BuildWorld checks and bounds the triangles in chunks of 16384 on all threads: the counts,
// the box and the error must be those of one pass in file order.
TEST(World, ChecksOverManyChunksAreThoseOfOnePass) {
  RawMesh m;
  test::AddGrid(m, 0, 0, 10, 10, 0, 150);  // 45 000 triangles: three chunks
  const auto vertex = [&](double x, double y, double z) {
    m.positions.insert(m.positions.end(), {x, y, z});
    return static_cast<std::uint32_t>(m.VertexCount() - 1);
  };
  const std::uint32_t far_out = vertex(-100, -200, 3);  // only in a skipped triangle
  const std::uint32_t corner = vertex(50, 60, 7);       // only in a kept one, in the last chunk
  const auto set = [&](std::size_t t, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    m.triangles[3 * t] = a, m.triangles[3 * t + 1] = b, m.triangles[3 * t + 2] = c;
  };
  set(7, 0, 0, 1);  // repeated vertex: zero area
  set(20000, 5, 5, 9);
  set(30000, far_out, far_out, 3);
  set(40000, 11, 12, 12);
  set(44000, 0, 1, corner);
  {
    const World w = BuildWorld(MeshScene(), {m}, {"m.obj"});
    EXPECT_EQ(w.skipped_triangles, 4u);
    EXPECT_EQ(w.points.size(), 45000u - 4u);
    EXPECT_EQ(w.bounds_min + w.origin, Vec3(0, 0, 0));
    EXPECT_EQ(w.bounds_max + w.origin, Vec3(50, 60, 7));
    double max_abs = 0;
    for (const double v : w.vertices) max_abs = std::max(max_abs, std::abs(v));
    EXPECT_EQ(w.max_abs_coord, max_abs);
    for (std::size_t i = 0; i < w.vertices.size(); ++i)
      ASSERT_EQ(w.vertices_f[i], static_cast<float>(w.vertices[i])) << i;
  }
  // A vertex 1e7 m out in triangles of the second and third chunk: the error names the
  // first; a zero-area triangle with one before them is skipped, not an error.
  const std::uint32_t too_far = vertex(2e7, 1e6, 0), further = vertex(3e7, 2e6, 0);
  set(100, too_far, too_far, 2);
  set(35000, 0, 150, too_far);
  set(25000, 0, 150, further);      // the same chunk as 20001, later
  set(20001, 3, too_far, further);  // the error names its first far vertex, b
  try {
    BuildWorld(MeshScene(), {m}, {"m.obj"});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "triangle 20001");
    EXPECT_NE(e.reason().find("(2e+07, 1e+06, 0)"), std::string::npos) << e.reason();
  }
}

// SpatialOrder against a sort of all (Morton key, index) pairs, the key built bit by bit from
// coordinates scaled by the box's longest side: clustered points (uneven buckets), exact
// duplicates (ties by index), points outside the box (clamped), and a scene crowded into one
// bucket.
TEST(SpatialOrder, EqualsOneSortOfKeyAndIndex) {
  const auto reference = [](const TaskPoints& tp, const Vec3& lo, const Vec3& hi) {
    // One scale for the three axes: the box's longest side (cubic cells, whatever the box).
    const double extent = std::max((hi - lo).maxCoeff(), 1e-9);
    std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs(tp.size());
    for (std::size_t t = 0; t < tp.size(); ++t) {
      const double c[3] = {tp.cx[t], tp.cy[t], tp.cz[t]};
      std::uint64_t q[3], key = 0;
      for (int d = 0; d < 3; ++d)
        q[d] =
            static_cast<std::uint64_t>(std::clamp((c[d] - lo[d]) / extent, 0.0, 1.0) * 2097151.0);
      for (int bit = 0; bit < 21; ++bit)
        for (int d = 0; d < 3; ++d) key |= ((q[d] >> bit) & 1) << (3 * bit + d);
      pairs[t] = {key, static_cast<std::uint32_t>(t)};
    }
    std::sort(pairs.begin(), pairs.end());
    std::vector<std::uint32_t> order;
    for (const auto& p : pairs) order.push_back(p.second);
    return order;
  };
  const auto add = [](TaskPoints& tp, double x, double y, double z) {
    tp.cx.push_back(x), tp.cy.push_back(y), tp.cz.push_back(z), tp.area.push_back(1);
  };
  TaskPoints tp;
  std::uint64_t state = 12345;
  const auto uniform = [&state] {  // [0, 1)
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1p-53;
  };
  for (int i = 0; i < 300000; ++i) {
    const double r = uniform();
    if (r < 0.5)  // a dense cluster on the "ground"
      add(tp, 10 + uniform(), 20 + uniform(), 0.01 * uniform());
    else if (r < 0.6)  // exact duplicates of an earlier point
      add(tp, tp.cx[i / 2], tp.cy[i / 2], tp.cz[i / 2]);
    else
      add(tp, 1000 * uniform(), 800 * uniform(), 50 * uniform() - 2);  // some below lo.z
  }
  const Vec3 lo(0, 0, 0), hi(1000, 800, 48);
  EXPECT_EQ(SpatialOrder(tp, lo, hi), reference(tp, lo, hi));

  TaskPoints crowded;  // every key equal: one bucket, sorted on all threads; the index order
  for (int i = 0; i < (1 << 20) + 5; ++i) add(crowded, 1, 2, 3);
  const std::vector<std::uint32_t> order = SpatialOrder(crowded, lo, hi);
  ASSERT_EQ(order.size(), crowded.size());
  for (std::size_t t = 0; t < order.size(); ++t) ASSERT_EQ(order[t], t);
}

TEST(World, RelevanceLastBoxWins) {
  RawMesh m;
  test::AddGrid(m, 0, 0, 10, 10, 0, 10);
  const World w =
      BuildWorld(MeshScene("  relevance:\n    - {box: [[0, 0, -1], [5, 10, 1]], phi: 0.5}\n"
                           "    - {box: [[0, 0, -1], [2, 10, 1]], phi: 0.25}\n"),
                 {m}, {"m.obj"});
  for (std::size_t i = 0; i < w.points.size(); ++i) {
    const double x = w.points.cx[i] + w.origin.x();
    const double want = x <= 2 ? 0.25 : x <= 5 ? 0.5 : 1.0;
    EXPECT_EQ(w.points.Phi(i), want) << x;
  }
}

// The Delft block at RD coordinates (x ≈ 85 km, y ≈ 447 km): 3 zero-area triangles, and
// re-centring keeps centroids to well under a millimetre of a double computation from the file.
TEST(World, DelftDegeneratesAndRecentring) {
  const fs::path obj =
      fs::path(FLASHCOV_SOURCE_DIR) / "data/meshes/delft/testarea.obj";  // bundled copy
  if (!fs::exists(obj)) GTEST_SKIP() << "shared data absent";
  std::string t = test::Sub(kBase, "  mesh: ground.obj\n", "  mesh: " + obj.string() + "\n");
  const Scene s = ParseScene(t, "s.yaml", ".", {}, true);
  const World w = LoadWorld(s);
  EXPECT_EQ(w.input_triangles, 28619u);
  EXPECT_EQ(w.skipped_triangles, 3u);
  EXPECT_EQ(w.points.size(), 28619u - 3u);
  // Independent double-precision read of the file (istringstream, not flashcov's reader).
  std::ifstream in(obj);
  std::vector<Vec3> v;
  std::vector<Vec3> centroids;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      double x, y, z;
      ls >> x >> y >> z;
      v.emplace_back(x, y, z);
    } else if (tag == "f") {
      std::vector<int> idx;
      std::string tok;
      while (ls >> tok) idx.push_back(std::stoi(tok.substr(0, tok.find('/'))));
      for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
        const Vec3 a = v[idx[0] - 1], b = v[idx[k] - 1], c = v[idx[k + 1] - 1];
        if ((b - a).cross(c - a).norm() < 1e-12) continue;  // the 3 degenerate (< 1e-13 m²)
        centroids.push_back((a + b + c) / 3);
      }
    }
  }
  ASSERT_EQ(centroids.size(), w.points.size());
  double worst = 0;
  for (std::size_t i = 0; i < centroids.size(); ++i)
    worst = std::max(worst, (w.ToFile(w.points.Centroid(i)) - centroids[i]).norm());
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(worst, 1e-6);  // in fact far better than the required millimetre
  // The float copy for the BVH is re-centred: its coordinates are small.
  EXPECT_LT(w.max_abs_coord, 400.0);
}

}  // namespace
}  // namespace flashcov
