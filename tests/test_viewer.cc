// The output `viewer` (engine/images/viewer.h, apps/README.md "viewer.html"): the drawn surface
// and its merging above the triangle budget on grids with hand-counted rectangles, and
// viewer_data.js's arrays decoded back to the evaluation's bytes. The page itself is tested in
// a browser (tests/viewer).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

#include "engine/base/parallel.h"
#include "engine/images/viewer.h"
#include "test_util.h"

namespace flashcov {
namespace {

// An nx × ny grid of 1 m squares at height z, two triangles each ((x0,y0),(x1,y0),(x1,y1) and
// (x0,y0),(x1,y1),(x0,y1): counter-clockwise from above), square (i, j) the triangles
// 2 (j nx + i) and 2 (j nx + i) + 1.
RawMesh Grid(int nx, int ny, double z = 0) {
  RawMesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.positions.insert(m.positions.end(), {double(i), double(j), z});
  auto v = [&](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      m.triangles.insert(m.triangles.end(), {v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j),
                                             v(i + 1, j + 1), v(i, j + 1)});
  return m;
}

// An evaluation of `world` with every point uncovered for `reason`, sized as Evaluate sizes it.
Evaluation Uncovered(const World& world, Reason reason) {
  const std::size_t n = world.points.size();
  Evaluation ev;
  PointResults& p = ev.points;
  p.coverage.resize(n), p.cell.resize(n), p.k.resize(n), p.delta.resize(n), p.reason.resize(n);
  for (std::size_t t = 0; t < n; ++t) {
    p.coverage[t] = 0.25 + 0.5 * static_cast<double>(t) / static_cast<double>(n);
    p.cell[t] = static_cast<std::uint16_t>(t % 3), p.k[t] = 0, p.delta[t] = 0;
    p.reason[t] = static_cast<std::uint8_t>(reason);
  }
  return ev;
}

World GridWorld(int nx, int ny) {
  const Scene scene =
      ParseScene(test::BiSceneText("", "", "  - {model: bi, position: [0, 0, 3]}\n"), "s.yaml", ".",
                 {}, /*check_mesh_files=*/false);
  return BuildWorld(scene, {Grid(nx, ny)}, {"m.obj"});
}

// The area of drawn triangle d.
double DrawnArea(const ViewerSurface& s, std::size_t d) {
  auto v = [&](int k) {
    const std::uint32_t i = s.triangles[3 * d + k];
    return Vec3(s.vertices[3 * i], s.vertices[3 * i + 1], s.vertices[3 * i + 2]);
  };
  return 0.5 * (v(1) - v(0)).cross(v(2) - v(0)).z();  // signed: > 0 counter-clockwise from above
}

TEST(Viewer, WithinTheBudgetEveryTaskPointIsDrawnAsItsTriangle) {
  const World w = GridWorld(4, 3);
  const Evaluation ev = Uncovered(w, Reason::kOutsideFov);
  const ViewerSurface s = MakeViewerSurface(w, ev, /*budget=*/24);
  ASSERT_EQ(s.DrawnCount(), 24u);
  EXPECT_TRUE(s.point.empty());  // the identity
  EXPECT_EQ(s.merged_points, 0u);
  EXPECT_EQ(s.vertices, w.vertices);
  EXPECT_EQ(s.triangles, w.triangles);
}

TEST(Viewer, AboveTheBudgetOneUncoveredReasonMergesIntoOneRectangle) {
  const World w = GridWorld(4, 3);
  const Evaluation ev = Uncovered(w, Reason::kOutsideFov);
  const ViewerSurface s = MakeViewerSurface(w, ev, /*budget=*/23);
  ASSERT_EQ(s.DrawnCount(), 2u);
  EXPECT_EQ(s.merged_points, 24u);
  EXPECT_EQ(s.point, (std::vector<std::uint32_t>{kMergedTriangle, kMergedTriangle}));
  EXPECT_EQ(s.merged_reason, (std::vector<std::uint8_t>{5, 5}));
  // The rectangle [0, 4] × [0, 3]: 12 m² in two counter-clockwise halves.
  EXPECT_DOUBLE_EQ(DrawnArea(s, 0) + DrawnArea(s, 1), 12.0);
  EXPECT_GT(DrawnArea(s, 0), 0);
  EXPECT_GT(DrawnArea(s, 1), 0);
}

TEST(Viewer, CoveredPointsAndOtherReasonsSplitTheRectangles) {
  // 4 × 3 squares; square (1, 1) has a covered half; the column x ∈ [3, 4] is occluded. The
  // covered square splits the outside_fov rows into [0,3]×[0,1], [0,1]×[1,2], [2,3]×[1,2] and
  // [0,3]×[2,3] (the first and last do not touch); the column joins into [3,4]×[0,3]. The two
  // lone squares keep their task points.
  const World w = GridWorld(4, 3);
  Evaluation ev = Uncovered(w, Reason::kOutsideFov);
  auto square = [](int i, int j) { return static_cast<std::size_t>(2 * (j * 4 + i)); };
  ev.points.k[square(1, 1)] = 1;
  ev.points.reason[square(1, 1)] = static_cast<std::uint8_t>(Reason::kCovered);
  for (int j = 0; j < 3; ++j)
    for (int h = 0; h < 2; ++h)
      ev.points.reason[square(3, j) + h] = static_cast<std::uint8_t>(Reason::kOccluded);
  const ViewerSurface s = MakeViewerSurface(w, ev, /*budget=*/0);
  // Kept: the covered square's 2 points (one covered, its other half alone), squares (0, 1)
  // and (2, 1): 6 task points; merged: 3 rectangles of 3 squares = 18 points.
  EXPECT_EQ(s.merged_points, 18u);
  ASSERT_EQ(s.DrawnCount(), 6u + 6u);
  const std::vector<std::uint32_t> kept(s.point.begin(), s.point.begin() + 6);
  EXPECT_EQ(kept, (std::vector<std::uint32_t>{8, 9, 10, 11, 12, 13}));
  double merged_area = 0;
  for (std::size_t d = 6; d < s.DrawnCount(); ++d) {
    EXPECT_EQ(s.point[d], kMergedTriangle);
    merged_area += DrawnArea(s, d);
  }
  EXPECT_DOUBLE_EQ(merged_area, 9.0);
  // Reasons per rectangle, in the order of the joined rows: by (z, reason, x0, ...): the
  // occluded column (reason 1) first, then the two outside_fov rows (reason 5).
  EXPECT_EQ(s.merged_reason, (std::vector<std::uint8_t>{1, 1, 5, 5, 5, 5}));
}

std::string FromBase64(const std::string& text) {
  auto value = [](char c) -> unsigned {
    if (c >= 'A' && c <= 'Z') return static_cast<unsigned>(c - 'A');
    if (c >= 'a' && c <= 'z') return static_cast<unsigned>(c - 'a' + 26);
    if (c >= '0' && c <= '9') return static_cast<unsigned>(c - '0' + 52);
    return c == '+' ? 62u : 63u;
  };
  std::string out;
  unsigned bits = 0;
  int have = 0;
  for (const char c : text) {
    if (c == '=') break;
    bits = (bits << 6) | value(c);
    have += 6;
    if (have >= 8) {
      have -= 8;
      out += static_cast<char>((bits >> have) & 0xff);
    }
  }
  return out;
}

// Array `key` of viewer_data.js ({"bytes": N, "chunks": [base64 of zlib streams]}) decoded and
// inflated, "absent" when the file has none.
std::string Array(const std::string& js, const std::string& key) {
  const std::string open = "\"" + key + "\":{\"bytes\":";
  std::size_t at = js.find(open);
  if (at == std::string::npos) return "absent";
  at += open.size();
  const std::size_t bytes = std::stoul(js.substr(at, js.find(',', at) - at));
  const std::size_t end = js.find(']', at);
  std::string out;
  for (std::size_t q = js.find('"', js.find('[', at)); q < end; q = js.find('"', q + 1)) {
    const std::size_t close = js.find('"', q + 1);
    const std::string z = FromBase64(js.substr(q + 1, close - q - 1));
    std::string piece(std::size_t{4} << 20, '\0');
    uLongf size = static_cast<uLongf>(piece.size());
    EXPECT_EQ(uncompress(reinterpret_cast<Bytef*>(piece.data()), &size,
                         reinterpret_cast<const Bytef*>(z.data()), static_cast<uLong>(z.size())),
              Z_OK);
    out += piece.substr(0, size);
    q = close;
  }
  EXPECT_EQ(out.size(), bytes) << key;
  return out;
}

template <class T>
std::string Bytes(const T* data, std::size_t n) {
  return std::string(reinterpret_cast<const char*>(data), n * sizeof(T));
}

TEST(Viewer, TheDataFileHoldsTheEvaluationsOwnBytes) {
  test::SceneFixture f;
  f.Build(
      test::BiSceneText("", "",
                        "  - {model: bi, position: [0.5, 0.5, 3], rotation_deg: [180, 0, 0]}\n"
                        "  - {model: bi, position: [3.5, 2.5, 3], rotation_deg: [180, 0, 0]}\n"),
      Grid(4, 3));
  const Evaluation ev = f.Eval().Evaluate(PlaceSensors(f.scene.sensors, f.world), {});
  const std::string report = "{\"H\": 1}";
  const std::string js = ViewerDataJs({f.scene, f.world, f.scene.sensors, ev, report, "s.yaml"});
  const std::size_t n = f.world.points.size();
  ASSERT_EQ(n, 24u);
  EXPECT_EQ(js.rfind("window.flashcovViewerData = {\"meta\":", 200), js.find("window"));
  EXPECT_NE(js.find("\"task_points\":24"), std::string::npos);
  EXPECT_NE(js.find("\"triangles_drawn\":24"), std::string::npos);
  EXPECT_NE(js.find("\"report\":{\"H\": 1}"), std::string::npos);
  EXPECT_EQ(Array(js, "vertices"), Bytes(f.world.vertices.data(), f.world.vertices.size()));
  EXPECT_EQ(Array(js, "triangles"), Bytes(f.world.triangles.data(), f.world.triangles.size()));
  EXPECT_EQ(Array(js, "coverage"), Bytes(ev.points.coverage.data(), n));
  EXPECT_EQ(Array(js, "cell"), Bytes(ev.points.cell.data(), n));
  EXPECT_EQ(Array(js, "k"), Bytes(ev.points.k.data(), n));
  EXPECT_EQ(Array(js, "reason"), Bytes(ev.points.reason.data(), n));
  EXPECT_EQ(Array(js, "point"), "absent");
  EXPECT_EQ(Array(js, "moving_source"), "absent");  // within the moving budget
  // Above it, the arrays of MakeMotionModel's model.
  ViewerRequest few{f.scene, f.world, f.scene.sensors, ev, report, "s.yaml"};
  few.moving_budget = 20;
  const std::string js_few = ViewerDataJs(few);
  const ViewerSurface drawn = MakeViewerSurface(f.world, ev);
  const ViewerMotionModel m = MakeMotionModel(drawn, DrawnCovered(drawn, ev), 20);
  ASSERT_GT(m.Count(), 0u);
  EXPECT_EQ(Array(js_few, "moving_vertices"), Bytes(m.vertices.data(), m.vertices.size()));
  EXPECT_EQ(Array(js_few, "moving_triangles"), Bytes(m.triangles.data(), m.triangles.size()));
  EXPECT_EQ(Array(js_few, "moving_source"), Bytes(m.source.data(), m.source.size()));
  EXPECT_NE(js_few.find("\"triangles_moving\":" + std::to_string(m.Count()) + ","),
            std::string::npos);
  // Both sensors cover something here, so the test holds covered and uncovered points.
  int covered = 0;
  for (std::size_t t = 0; t < n; ++t) covered += ev.points.k[t] > 0;
  EXPECT_GT(covered, 0);
  EXPECT_LT(covered, 24);
  // Each sensor's wireframe: per meridian, a pole edge each side, 11 parallel and 10 meridian
  // edges: 24 × 23 edges, 1,104 vertices.
  EXPECT_NE(js.find("\"wire_first\":0,"), std::string::npos);
  EXPECT_NE(js.find("\"wire_first\":1104,"), std::string::npos);
}

TEST(Viewer, AMergedSurfaceCarriesEachDrawnTrianglesTaskPointAndValues) {
  test::SceneFixture f;
  f.Build(test::BiSceneText("", "", "  - {model: bi, position: [0.5, 0.5, 30]}\n"), Grid(4, 3));
  const Evaluation ev = Uncovered(f.world, Reason::kTooFar);
  ViewerRequest q{f.scene, f.world, f.scene.sensors, ev, "{}", "s.yaml"};
  q.budget = 23;
  const std::string js = ViewerDataJs(q);
  EXPECT_NE(js.find("\"triangles_drawn\":2,"), std::string::npos);
  EXPECT_NE(js.find("\"merged_points\":24,"), std::string::npos);
  const std::uint32_t merged[2] = {kMergedTriangle, kMergedTriangle};
  EXPECT_EQ(Array(js, "point"), Bytes(merged, 2));
  const std::uint8_t too_far[2] = {4, 4};
  EXPECT_EQ(Array(js, "reason"), Bytes(too_far, 2));
  const std::uint16_t zero[2] = {0, 0};
  EXPECT_EQ(Array(js, "k"), Bytes(zero, 2));
  // The rectangle's four corners alone: the grid's 20 vertices are not drawn.
  const double corners[12] = {0, 0, 0, 4, 0, 0, 4, 3, 0, 0, 3, 0};
  EXPECT_EQ(Array(js, "vertices"), Bytes(corners, 12));
}

TEST(Viewer, TheDataFileIsTheSameBytesForOneAndTwoThreads) {
  // 500 × 400 squares: 400,000 task points, arrays of more than one 4 MiB piece; with the
  // budget below the count the merging runs too (the half y < 200 another reason).
  const World w = GridWorld(500, 400);
  Evaluation ev = Uncovered(w, Reason::kOutsideFov);
  for (std::size_t t = 0; t < w.points.size(); t += 2)
    if (w.points.cy[t] < 200) ev.points.reason[t] = ev.points.reason[t + 1] = 1;
  const Scene scene =
      ParseScene(test::BiSceneText("", "", "  - {model: bi, position: [0, 0, 3]}\n"), "s.yaml", ".",
                 {}, /*check_mesh_files=*/false);
  for (const std::size_t budget : {kViewerTriangleBudget, std::size_t{1000}}) {
    ViewerRequest q{scene, w, scene.sensors, ev, "{}", "s.yaml"};
    q.budget = budget;
    std::string one, two;
    RunInArena(1, nullptr, [&] { one = ViewerDataJs(q); });
    RunInArena(2, nullptr, [&] { two = ViewerDataJs(q); });
    EXPECT_EQ(one, two) << budget;
    if (budget == kViewerTriangleBudget) {  // 4.8 MB of indices: two pieces
      EXPECT_EQ(Array(one, "triangles").size(), 12u * 400'000u);
      EXPECT_NE(Array(one, "moving_source"), "absent");  // above the moving budget
    } else                                               // one rectangle per reason
      EXPECT_NE(one.find("\"triangles_drawn\":4,"), std::string::npos);
  }
}

// ---- The model drawn while the camera moves ----

ViewerSurface SurfaceOf(const RawMesh& m) {
  ViewerSurface s;
  s.vertices = m.positions;
  s.triangles = m.triangles;
  return s;
}

TEST(ViewerMotion, ClustersTheCornersOfEachCubeAtTheirMean) {
  // 2 × 2 squares in cubes of 1.5 m: A holds the corners with x, y in {0, 1}, B those with x = 2,
  // y in {0, 1}, C those with x in {0, 1}, y = 2, D (2, 2). Only square (1, 1)'s two triangles
  // (drawn 6 and 7) reach three cubes: A B D and A D C. A's 14 corners ((0,0) ×2, (1,0) ×3,
  // (0,1) ×3, (1,1) ×6) have the mean (9/14, 9/14); B's (2,0) and (2,1) ×3: (2, 3/4); C's
  // (3/4, 2); D's (2, 2).
  const ViewerSurface s = SurfaceOf(Grid(2, 2));
  const ViewerMotionModel m = ClusterSurface(s, std::vector<char>(8, 0), MotionKeep::kNone, 1.5);
  EXPECT_EQ(m.source, (std::vector<std::uint32_t>{6, 7}));
  EXPECT_EQ(m.triangles, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
  const std::vector<double> want = {9.0 / 14, 9.0 / 14, 0, 2, 0.75, 0, 2, 2, 0, 0.75, 2, 0};
  ASSERT_EQ(m.vertices.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(m.vertices[i], want[i], 1e-15) << i;
  EXPECT_EQ(m.kept, 0u);
  EXPECT_EQ(m.cell, 1.5);
}

TEST(ViewerMotion, OfTrianglesOverTheSameThreeCubesTheLowestDrawnIndexStays) {
  // In cubes of 2 m: (0.5, 0) and (0, 0) in cube (0, 0), (3.5, 0.5) and (3, 0) in (1, 0),
  // (0, 3) in (0, 1). Triangles 0 and 1 span the same three cubes: 0 stays. The means take
  // every corner in the cube, the dropped triangle's too.
  ViewerSurface s;
  s.vertices = {0.5, 0, 0, 3.5, 0.5, 0, 0, 3, 0, 0, 0, 0, 3, 0, 0};
  s.triangles = {0, 1, 2, 3, 4, 2};
  const ViewerMotionModel m = ClusterSurface(s, {0, 0}, MotionKeep::kNone, 2);
  EXPECT_EQ(m.source, (std::vector<std::uint32_t>{0}));
  EXPECT_EQ(m.vertices, (std::vector<double>{0.25, 0, 0, 3.25, 0.25, 0, 0, 3, 0}));
}

TEST(ViewerMotion, AroundCoveredTrianglesTheSurfaceStaysAsItIs) {
  // 4 × 1 squares in cubes of 2 m: c0 holds x in {0, 1}, c1 x in {2, 3}, c2 x = 4. Triangle 0
  // is covered. kZone: every vertex of c0 stays, so triangles 0 and 1 are drawn as they are,
  // and triangle 3 ((1,0), (2,1), (1,1)) joins them to c1's cluster: its 12 corners (each of
  // (2,0), (2,1), (3,0), (3,1) three times) at (2.5, 0.5). Triangle 2 ((1,0), (2,0), (2,1))
  // has two corners in c1 and goes; the rest lie within c1 and c2.
  const ViewerSurface s = SurfaceOf(Grid(4, 1));
  std::vector<char> covered(8, 0);
  covered[0] = 1;
  const ViewerMotionModel zone = ClusterSurface(s, covered, MotionKeep::kZone, 2);
  EXPECT_EQ(zone.source, (std::vector<std::uint32_t>{0, 1, 3}));
  EXPECT_EQ(zone.kept, 2u);
  EXPECT_EQ(zone.triangles, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 1, 4, 2}));
  EXPECT_EQ(zone.vertices, (std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2.5, 0.5, 0}));
  // kCovered: triangle 0's corners alone stay; (0, 1) is c0's cluster, the only corner there
  // that moves (its mean is itself), so triangle 1 is no longer drawn as it is.
  const ViewerMotionModel own = ClusterSurface(s, covered, MotionKeep::kCovered, 2);
  EXPECT_EQ(own.source, (std::vector<std::uint32_t>{0, 1, 3}));
  EXPECT_EQ(own.kept, 1u);
  EXPECT_EQ(own.vertices, zone.vertices);
  // Without covered triangles nothing reaches three cubes.
  EXPECT_EQ(ClusterSurface(s, std::vector<char>(8, 0), MotionKeep::kZone, 2).Count(), 0u);
}

TEST(ViewerMotion, TheCellIsTheSmallestOfItsSequenceWithinTheBudget) {
  // 60 × 40 squares: 4,800 triangles over 2,400 m².
  const ViewerSurface s = SurfaceOf(Grid(60, 40));
  std::vector<char> covered(s.DrawnCount(), 0);
  covered[1000] = covered[1001] = 1;
  EXPECT_EQ(MakeMotionModel(s, covered, 4800).Count(), 0u);  // within the budget: none
  for (const std::size_t budget : {std::size_t{3000}, std::size_t{500}, std::size_t{40}}) {
    const ViewerMotionModel m = MakeMotionModel(s, covered, budget);
    ASSERT_GT(m.Count(), 0u) << budget;
    EXPECT_LE(m.Count(), budget);
    EXPECT_GE(m.kept, 2u) << budget;  // the covered pair at least, as it is
    const double h0 = std::sqrt(2 * 2400.0 / static_cast<double>(budget - 2));
    const double steps = std::log(m.cell / h0) / std::log(1.25);
    EXPECT_NEAR(steps, std::round(steps), 1e-9) << budget;
    // The cell before it leaves too many.
    EXPECT_GT(ClusterSurface(s, covered, MotionKeep::kZone, m.cell / 1.25).Count(), budget);
  }
  // One large triangle (100,000 m², as a merged rectangle's) makes h0 too large: the cell is
  // found below it.
  ViewerSurface big = s;
  const auto b = static_cast<std::uint32_t>(big.vertices.size() / 3);
  big.vertices.insert(big.vertices.end(), {100, 0, 0, 600, 0, 0, 100, 400, 0});
  big.triangles.insert(big.triangles.end(), {b, b + 1, b + 2});
  covered.push_back(0);
  const ViewerMotionModel m = MakeMotionModel(big, covered, 500);
  const double h0 = std::sqrt(2 * (2400.0 + 100'000.0) / 498.0);
  EXPECT_LT(m.cell, h0 / 1.2);
  EXPECT_LE(m.Count(), 500u);
  EXPECT_GT(ClusterSurface(big, covered, MotionKeep::kZone, m.cell / 1.25).Count(), 500u);
}

}  // namespace
}  // namespace flashcov
