// A part of the world (BuildWorldPart, engine/README.md "Across processes"): its task points are
// the whole world's in spatial order, bit for bit, it holds the triangles it is told to and
// those of its points, it knows the whole world's facts, and the evaluations of the parts,
// their block sums added (AddPackedBlockSums), give the whole world's sums bit for bit, and
// their setup checks combined warn as the whole world's. Evaluators of parts given their peers
// (threads here, ranks under mpirun) give the whole world's sums, gradient, frozen H and greedy
// rows bit for bit, and draw the whole world's maps byte for byte.
#include <gtest/gtest.h>

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "engine/coverage/setup_check.h"
#include "engine/geo/geo.h"
#include "engine/images/heatmap.h"
#include "engine/optimize/optimizer.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"
#include "sensors/error.h"
#include "test_util.h"

namespace flashcov {
namespace {

// A 20 m ground of 40 × 40 cells with a wall and a roof (WallAndBoxCity), a zero-area triangle
// (skipped: the part counts it as the whole does), and a relevance box; `max_edge` splits it.
const char* kScene = R"(
scene:
  mesh: m.obj
  origin: auto
MAX_EDGE  relevance:
    - {box: [[0, 0, -1], [9, 20, 10]], phi: 0.4}
models:
  wide:
    receiver_fov_deg: [90, 60]
    pixels: [64, 32]
    pulse_width_ns: 10
    nominal_range: 15
application:
  acceptable_view_angle_deg: 70
sensors:
  - {model: wide, position: [4, 4, 6], rotation_deg: [180, 20, 30]}
  - {model: wide, position: [16, 10, 5], rotation_deg: [170, -10, 120]}
  - {model: wide, position: [10, 17, 7], rotation_deg: [175, 0, 250]}
)";

RawMesh City() {
  RawMesh m = test::WallAndBoxCity();
  const auto b = static_cast<std::uint32_t>(m.VertexCount());
  m.positions.insert(m.positions.end(), {1, 1, 0, 2, 2, 0, 3, 3, 0});  // collinear: zero area
  m.triangles.insert(m.triangles.end(), {b, b + 1, b + 2});
  return m;
}

Scene SceneWith(const std::string& max_edge) {
  return ParseScene(test::Sub(kScene, "MAX_EDGE", max_edge), "s.yaml", ".", {},
                    /*check_mesh_files=*/false);
}

// The box of each block of the whole world's spatial order, as BuildWorldPart hands them on.
std::vector<Box> WholeBlockBoxes(const World& w, std::size_t block_size) {
  const TaskPoints& tp = w.points;
  std::vector<Box> boxes;
  for (std::size_t p = 0; p < tp.size(); p += block_size) {
    Box b{Vec3::Constant(kInf), Vec3::Constant(-kInf)};
    for (std::size_t q = p; q < std::min(tp.size(), p + block_size); ++q) {
      b.min = b.min.cwiseMin(tp.Centroid(tp.order[q]));
      b.max = b.max.cwiseMax(tp.Centroid(tp.order[q]));
    }
    boxes.push_back(b);
  }
  return boxes;
}

class WorldPartTest : public ::testing::TestWithParam<const char*> {};

// Three parts of uneven size; each also holds the triangles whose box meets x < 5.
TEST_P(WorldPartTest, PointsAndFactsAreTheWholeWorlds) {
  const Scene scene = SceneWith(GetParam());
  const World whole = BuildWorld(scene, {City()}, {"m.obj"});
  constexpr std::size_t kBlock = 256;
  const std::size_t n_blocks = BlockCount(whole.points.size(), kBlock);
  ASSERT_GE(n_blocks, 6u);
  const std::vector<Box> want_boxes = WholeBlockBoxes(whole, kBlock);
  const std::size_t starts[] = {0, n_blocks / 4, n_blocks / 2 + 1, n_blocks};
  std::size_t owned = 0;
  for (int r = 0; r < 3; ++r) {
    const auto near_wall = [](const Vec3& lo, const Vec3&) { return lo.x() < 5 - 10.0; };
    const World part = BuildWorldPart(
        scene, {City()}, {"m.obj"}, kBlock, 1.0,
        [&](const Scene&, const World& w, const std::vector<Box>& boxes) {
          // The whole world's facts, and its block boxes, before the part exists.
          EXPECT_EQ(w.origin, whole.origin);
          EXPECT_EQ(w.max_abs_coord, whole.max_abs_coord);
          EXPECT_EQ(boxes.size(), want_boxes.size());
          for (std::size_t b = 0; b < std::min(boxes.size(), want_boxes.size()); ++b) {
            EXPECT_EQ(boxes[b].min, want_boxes[b].min) << b;
            EXPECT_EQ(boxes[b].max, want_boxes[b].max) << b;
          }
          return PartChoice{starts[r], starts[r + 1], near_wall};
        });
    ASSERT_TRUE(part.part.has_value());
    EXPECT_EQ(part.part->first_block, starts[r]);
    EXPECT_EQ(part.part->end_block, starts[r + 1]);
    EXPECT_EQ(part.part->total_points, whole.points.size());
    EXPECT_EQ(part.part->total_triangles, whole.TriangleCount());
    EXPECT_EQ(part.origin, whole.origin);
    EXPECT_EQ(part.bounds_min, whole.bounds_min);
    EXPECT_EQ(part.bounds_max, whole.bounds_max);
    EXPECT_EQ(part.max_abs_coord, whole.max_abs_coord);
    EXPECT_EQ(part.input_triangles, whole.input_triangles);
    EXPECT_EQ(part.skipped_triangles, 1u);
    EXPECT_EQ(part.skipped_input, whole.skipped_input);
    EXPECT_EQ(part.warnings, whole.warnings);
    // Its points: the whole world's at places [p0, p1) of the spatial order, bit for bit, each
    // on a held triangle with the corners of its own.
    const std::size_t p0 = std::min(whole.points.size(), starts[r] * kBlock);
    const std::size_t p1 = std::min(whole.points.size(), starts[r + 1] * kBlock);
    const TaskPoints &a = part.points, &w = whole.points;
    ASSERT_EQ(a.size(), p1 - p0);
    owned += a.size();
    std::vector<char> has_own_point(whole.TriangleCount(), 0);
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::uint32_t t = w.order[p0 + i];
      ASSERT_EQ(a.order[i], i);
      ASSERT_EQ(part.part->global_index[i], t) << i;
      ASSERT_EQ(a.cx[i], w.cx[t]) << i;
      ASSERT_EQ(a.cy[i], w.cy[t]) << i;
      ASSERT_EQ(a.cz[i], w.cz[t]) << i;
      ASSERT_EQ(a.nx[i], w.nx[t]) << i;
      ASSERT_EQ(a.ny[i], w.ny[t]) << i;
      ASSERT_EQ(a.nz[i], w.nz[t]) << i;
      ASSERT_EQ(a.area[i], w.area[t]) << i;
      ASSERT_EQ(a.Phi(i), w.Phi(t)) << i;
      // With max_edge, its leaf's corners (coverage.ply's vertices), bit for bit.
      ASSERT_EQ(a.corners.size(), w.corners.empty() ? 0 : 9 * a.size());
      for (int k = 0; k < (w.corners.empty() ? 0 : 9); ++k)
        ASSERT_EQ(a.corners[9 * i + k], w.corners[9 * t + k]) << i;
      const std::uint32_t whole_tri = whole.TriangleOfPoint(t), part_tri = part.TriangleOfPoint(i);
      ASSERT_LT(part_tri, part.TriangleCount());
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(part.LocalVertex(part.triangles[3 * part_tri + c]),
                  whole.LocalVertex(whole.triangles[3 * whole_tri + c]));
      has_own_point[whole_tri] = 1;
    }
    // It holds the triangles near the wall and those of its points, and no other.
    std::size_t want_held = 0;
    for (std::size_t k = 0; k < whole.TriangleCount(); ++k) {
      Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
      for (int c = 0; c < 3; ++c) {
        lo = lo.cwiseMin(whole.LocalVertex(whole.triangles[3 * k + c]));
        hi = hi.cwiseMax(whole.LocalVertex(whole.triangles[3 * k + c]));
      }
      want_held += has_own_point[k] || near_wall(lo, hi);
    }
    EXPECT_EQ(part.TriangleCount(), want_held);
    EXPECT_LT(part.TriangleCount(), whole.TriangleCount());
    // Each held triangle's index in the whole (increasing) and, with max_edge, its points.
    const std::vector<std::uint32_t>& tg = part.part->triangle_global;
    ASSERT_EQ(tg.size(), part.TriangleCount());
    ASSERT_EQ(part.part->triangle_points.size(), whole.points.corners.empty() ? 0 : 2 * tg.size());
    for (std::size_t h = 0; h < tg.size(); ++h) {
      ASSERT_TRUE(h == 0 || tg[h] > tg[h - 1]) << h;
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(part.LocalVertex(part.triangles[3 * h + c]),
                  whole.LocalVertex(whole.triangles[3 * std::size_t{tg[h]} + c]));
      if (part.part->triangle_points.empty()) continue;
      const auto [begin, end] = whole.PointsOfTriangle(tg[h]);
      ASSERT_EQ(part.part->triangle_points[2 * h], begin) << h;
      ASSERT_EQ(part.part->triangle_points[2 * h + 1], end) << h;
    }
    for (std::size_t v = 0; v < part.vertices.size(); ++v)
      ASSERT_EQ(part.vertices_f[v], static_cast<float>(part.vertices[v]));
  }
  EXPECT_EQ(owned, whole.points.size());
}

// Each part evaluated on a BVH over the triangles it holds (all of them here, so that every ray
// meets what it meets in the whole), its block sums added in block order: the whole world's
// sums, bit for bit, and every point's results the whole world's.
// The part of blocks [first, end) of the city, holding every triangle, and its BVH.
World PartHoldingAll(const Scene& scene, std::size_t first, std::size_t end) {
  return BuildWorldPart(
      scene, {City()}, {"m.obj"}, kSumBlockSize, 1.0,
      [&](const Scene&, const World&, const std::vector<Box>&) {
        return PartChoice{first, end, [](const Vec3&, const Vec3&) { return true; }};
      });
}
RayScene RaysOf(const World& w) {
  return RayScene(w.vertices_f.data(), w.vertices.size() / 3, w.triangles.data(),
                  w.TriangleCount());
}

TEST_P(WorldPartTest, PartsEvaluatedAndAddedAreTheWhole) {
  const Scene scene = SceneWith(GetParam());
  const World whole = BuildWorld(scene, {City()}, {"m.obj"});
  const RayScene whole_rays(whole.vertices_f.data(), whole.vertices.size() / 3,
                            whole.triangles.data(), whole.TriangleCount());
  const Evaluation want =
      Evaluator(scene, whole, &whole_rays).Evaluate(PlaceSensors(scene.sensors, whole), {});
  ASSERT_GT(want.covered_area, 0.0);
  const std::size_t n_blocks = BlockCount(whole.points.size(), kSumBlockSize);
  ASSERT_GE(n_blocks, 3u);
  const std::size_t starts[] = {0, 1, n_blocks - 1, n_blocks};
  std::vector<std::vector<std::uint8_t>> packed(3);
  Evaluation got;
  for (int r = 0; r < 3; ++r) {
    const World part = PartHoldingAll(scene, starts[r], starts[r + 1]);
    const RayScene rays = RaysOf(part);
    EvaluateOptions o;
    o.block_sums = &packed[r];
    const Evaluation ev =
        Evaluator(scene, part, &rays).Evaluate(PlaceSensors(scene.sensors, part), o);
    got.rays_cast += ev.rays_cast;
    const std::size_t p0 = starts[r] * kSumBlockSize;
    for (std::size_t i = 0; i < part.points.size(); ++i) {
      const std::uint32_t t = whole.points.order[p0 + i];
      ASSERT_EQ(ev.points.coverage[i], want.points.coverage[t]) << i;
      ASSERT_EQ(ev.points.reason[i], want.points.reason[t]) << i;
      ASSERT_EQ(ev.points.k[i], want.points.k[t]) << i;
      ASSERT_EQ(ev.points.cell[i], want.points.cell[t]) << i;
    }
  }
  AddPackedBlockSums(packed, scene.sensors.size(), false, got);
  EXPECT_EQ(got.rays_cast, want.rays_cast);
  EXPECT_EQ(got.H, want.H);
  EXPECT_EQ(got.H_normalized, want.H_normalized);
  EXPECT_EQ(got.total_area, want.total_area);
  EXPECT_EQ(got.weighted_area, want.weighted_area);
  EXPECT_EQ(got.covered_area, want.covered_area);
  EXPECT_EQ(got.covered_fraction, want.covered_fraction);
  EXPECT_EQ(got.covered_weighted_fraction, want.covered_weighted_fraction);
  EXPECT_EQ(got.k_histogram, want.k_histogram);
  EXPECT_EQ(got.area_by_reason, want.area_by_reason);
  EXPECT_EQ(got.area_by_surface, want.area_by_surface);
  EXPECT_EQ(got.covered_area_by_surface, want.covered_area_by_surface);
  ASSERT_EQ(got.sensors.size(), want.sensors.size());
  for (std::size_t i = 0; i < got.sensors.size(); ++i) {
    EXPECT_EQ(got.sensors[i].covered_area, want.sensors[i].covered_area) << i;
    EXPECT_EQ(got.sensors[i].cell_area, want.sensors[i].cell_area) << i;
    EXPECT_EQ(got.sensors[i].cell_H, want.sensors[i].cell_H) << i;
  }
}

// Peers among threads of one process: each exchange waits for every thread, then hands each
// the bytes of all, in thread order.
class ThreadPeers : public Peers {
 public:
  struct Shared {
    explicit Shared(int n) : slots(static_cast<std::size_t>(n)) {}
    std::mutex m;
    std::condition_variable cv;
    int arrived = 0;
    std::uint64_t generation = 0;
    std::vector<std::vector<std::uint8_t>> slots, all;
  };
  ThreadPeers(Shared& shared, int rank) : shared_(shared), rank_(rank) {}

  void Agree(std::exception_ptr failure) const override {
    bool any = false;
    for (const auto& b : Exchange({failure ? std::uint8_t{1} : std::uint8_t{0}})) any |= b[0] != 0;
    if (failure) std::rethrow_exception(failure);
    if (any) throw std::runtime_error("a peer failed");
  }
  std::vector<std::vector<std::uint8_t>> AllGather(
      const std::vector<std::uint8_t>& mine) const override {
    return Exchange(mine);
  }

 private:
  std::vector<std::vector<std::uint8_t>> Exchange(const std::vector<std::uint8_t>& mine) const {
    std::unique_lock lock(shared_.m);
    shared_.slots[static_cast<std::size_t>(rank_)] = mine;
    const std::uint64_t generation = shared_.generation;
    if (++shared_.arrived == static_cast<int>(shared_.slots.size())) {
      shared_.all = shared_.slots;
      shared_.arrived = 0;
      ++shared_.generation;
      shared_.cv.notify_all();
    } else {
      shared_.cv.wait(lock, [&] { return shared_.generation != generation; });
    }
    return shared_.all;  // stable until every thread arrives at the next exchange
  }
  Shared& shared_;
  int rank_;
};

// Three parts, each on a thread with its Evaluator given the others as Peers: Evaluate's sums,
// Gradient, FrozenH and greedy's picks and rows equal the whole world's bit for bit (the parts
// add every part's block sums in block order, as one process adds its own).
TEST_P(WorldPartTest, PartsWithPeersGiveTheWholeSumsGradientAndGreedy) {
  const Scene scene = SceneWith(GetParam());
  const World whole = BuildWorld(scene, {City()}, {"m.obj"});
  const RayScene whole_rays(whole.vertices_f.data(), whole.vertices.size() / 3,
                            whole.triangles.data(), whole.TriangleCount());
  const Evaluator whole_evaluator(scene, whole, &whole_rays);
  const std::vector<PlacedSensor> placed = PlaceSensors(scene.sensors, whole);
  const Evaluation want = whole_evaluator.Evaluate(placed, {});
  const std::vector<Vec6> want_gradient = whole_evaluator.Gradient(placed, want.points);
  std::vector<SensorSpec> moved = scene.sensors, candidates = scene.sensors;
  for (SensorSpec& sp : moved) sp.pose.position += Vec3(0.3, -0.2, 0.1);
  for (const SensorSpec& sp : scene.sensors) {
    SensorSpec turned = sp;
    turned.pose.euler[2] += 1.0;
    candidates.push_back(turned);
  }
  const double want_frozen = whole_evaluator.FrozenH(PlaceSensors(moved, whole), want.points);
  const GreedyResult want_greedy = RunGreedy(whole_evaluator, candidates, 1.0, 4, {});
  ASSERT_GE(want_greedy.picks.size(), 2u);
  ASSERT_GT(want.covered_area, 0.0);
  const std::size_t n_blocks = BlockCount(whole.points.size(), kSumBlockSize);
  ASSERT_GE(n_blocks, 3u);
  const std::size_t starts[] = {0, 1, n_blocks - 1, n_blocks};
  struct Got {
    Evaluation ev;
    std::vector<Vec6> gradient;
    double frozen = 0;
    GreedyResult greedy;
  };
  std::vector<Got> got(3);
  ThreadPeers::Shared shared(3);
  std::vector<std::thread> threads;
  for (int r = 0; r < 3; ++r)
    threads.emplace_back([&, r] {
      const World part = PartHoldingAll(scene, starts[r], starts[r + 1]);
      const RayScene rays = RaysOf(part);
      const ThreadPeers peers(shared, r);
      const Evaluator evaluator(scene, part, &rays, nullptr, &peers);
      const std::vector<PlacedSensor> mine = PlaceSensors(scene.sensors, part);
      Got& g = got[static_cast<std::size_t>(r)];
      g.ev = evaluator.Evaluate(mine, {});
      g.gradient = evaluator.Gradient(mine, g.ev.points);
      g.frozen = evaluator.FrozenH(PlaceSensors(moved, part), g.ev.points);
      g.greedy = RunGreedy(evaluator, candidates, 1.0, 4, {});
    });
  for (std::thread& t : threads) t.join();
  for (const Got& g : got) {
    EXPECT_EQ(g.ev.H, want.H);
    EXPECT_EQ(g.ev.total_area, want.total_area);
    EXPECT_EQ(g.ev.covered_area, want.covered_area);
    EXPECT_EQ(g.ev.covered_weighted_fraction, want.covered_weighted_fraction);
    EXPECT_EQ(g.ev.k_histogram, want.k_histogram);
    EXPECT_EQ(g.ev.area_by_reason, want.area_by_reason);
    EXPECT_EQ(g.ev.rays_cast, want.rays_cast);
    EXPECT_EQ(g.ev.pairs, want.pairs);
    ASSERT_EQ(g.ev.sensors.size(), want.sensors.size());
    for (std::size_t i = 0; i < want.sensors.size(); ++i)
      EXPECT_EQ(g.ev.sensors[i].cell_H, want.sensors[i].cell_H) << i;
    ASSERT_EQ(g.gradient.size(), want_gradient.size());
    for (std::size_t i = 0; i < want_gradient.size(); ++i)
      EXPECT_EQ(g.gradient[i], want_gradient[i]) << i;
    EXPECT_EQ(g.frozen, want_frozen);
    EXPECT_EQ(g.greedy.picks, want_greedy.picks);
    ASSERT_EQ(g.greedy.rows.size(), want_greedy.rows.size());
    for (std::size_t k = 0; k < want_greedy.rows.size(); ++k) {
      EXPECT_EQ(g.greedy.rows[k].H, want_greedy.rows[k].H) << k;
      EXPECT_EQ(g.greedy.rows[k].covered_fraction, want_greedy.rows[k].covered_fraction) << k;
      EXPECT_EQ(g.greedy.rows[k].covered_weighted_fraction,
                want_greedy.rows[k].covered_weighted_fraction)
          << k;
    }
  }
  // The gradient is no sum of zeros: every sensor owns points here.
  for (const Vec6& g : want_gradient) EXPECT_GT(g.norm(), 0.0);
}

// ThreadPeers as the maps' peers (MapPeers' exchanges through AllGather); the first draws.
class ThreadMapPeers : public MapPeers {
 public:
  ThreadMapPeers(ThreadPeers::Shared& shared, int rank) : peers_(shared, rank), rank_(rank) {}
  void Agree(std::exception_ptr failure) const override { peers_.Agree(failure); }
  std::vector<std::vector<std::uint8_t>> AllGather(
      const std::vector<std::uint8_t>& mine) const override {
    return peers_.AllGather(mine);
  }
  bool Root() const override { return rank_ == 0; }

 private:
  ThreadPeers peers_;
  int rank_;
};

// Three parts, each drawing the maps over a BVH of its own points' triangles alone (its
// evaluation from a part holding them all): heatmap.png in every field and every sensor map,
// merged on the first, are the whole world's bytes, and so are heatmap.tif and a sensor map
// drawn alone (RenderHeatmap); the others hand on nothing.
TEST_P(WorldPartTest, PartsDrawTheWholeWorldsMaps) {
  // With a CRS, for heatmap.tif (its values from each pixel's owner, a strip at a time).
  const Scene base =
      ParseScene(test::Sub(kScene, "MAX_EDGE", std::string(GetParam()) + "  crs: EPSG:25832\n"),
                 "s.yaml", ".", {}, /*check_mesh_files=*/false);
  const World whole = BuildWorld(base, {City()}, {"m.obj"});
  const RayScene whole_rays = RaysOf(whole);
  const Evaluator whole_evaluator(base, whole, &whole_rays);
  const Evaluation want_ev = whole_evaluator.Evaluate(PlaceSensors(base.sensors, whole), {});
  const std::size_t n_blocks = BlockCount(whole.points.size(), kSumBlockSize);
  const std::size_t starts[] = {0, 1, n_blocks - 1, n_blocks};
  using Maps = std::vector<std::pair<std::string, std::string>>;
  for (const HeatmapField field :
       {HeatmapField::kOverview, HeatmapField::kCoverage, HeatmapField::kCovered, HeatmapField::kK,
        HeatmapField::kSensor, HeatmapField::kReason}) {
    Scene scene = base;
    scene.heatmap.field = field;
    scene.heatmap.resolution = 0.05;  // 400 px a side
    Maps want;
    HeatmapRequest request(scene, whole, whole_rays, scene.sensors, want_ev);
    request.field = field;
    RenderMaps(request, true, true,
               [&](const std::string& name, std::string png) { want.emplace_back(name, png); });
    const bool geo = field == HeatmapField::kOverview;
    if (geo) {
      want.emplace_back(
          "heatmap.tif",
          HeatmapGeoTiff(scene, whole, ComputeMapHits(scene, whole, whole_rays), want_ev));
      // One map alone (optimize's before.png), sensor 1's.
      HeatmapRequest one = request;
      one.only_sensor = 1;
      want.emplace_back("sensor_1 alone", RenderHeatmapPng(one));
    }
    ASSERT_EQ(want.size(), 1 + scene.sensors.size() + (geo ? 2 : 0));
    std::vector<Maps> got(3);
    std::vector<std::size_t> held(3);
    ThreadPeers::Shared shared(3);
    std::vector<std::thread> threads;
    for (int r = 0; r < 3; ++r)
      threads.emplace_back([&, r] {
        const World all = PartHoldingAll(scene, starts[r], starts[r + 1]);
        const World own =
            BuildWorldPart(scene, {City()}, {"m.obj"}, kSumBlockSize, 1.0,
                           [&](const Scene&, const World&, const std::vector<Box>&) {
                             return PartChoice{starts[r], starts[r + 1],
                                               [](const Vec3&, const Vec3&) { return false; }};
                           });
        const RayScene all_rays = RaysOf(all), own_rays = RaysOf(own);
        const ThreadMapPeers peers(shared, r);
        const Evaluator evaluator(scene, all, &all_rays, nullptr, &peers);
        const Evaluation ev = evaluator.Evaluate(PlaceSensors(scene.sensors, all), {});
        held[static_cast<std::size_t>(r)] = own.TriangleCount();
        HeatmapRequest q(scene, own, own_rays, scene.sensors, ev);
        q.field = field;
        q.peers = &peers;
        Maps& mine = got[static_cast<std::size_t>(r)];
        RenderMaps(q, true, true,
                   [&](const std::string& name, std::string png) { mine.emplace_back(name, png); });
        if (!geo) return;
        const MapHits hits =
            ComputeMapHits(own, own_rays, ComputeHeatmapLayout(scene, own), &peers);
        std::string tif = HeatmapGeoTiff(scene, own, hits, ev, &peers);
        HeatmapRequest one = q;
        one.only_sensor = 1;
        std::string alone = RenderHeatmapPng(one);
        if (peers.Root()) {
          mine.emplace_back("heatmap.tif", tif);
          mine.emplace_back("sensor_1 alone", alone);
        } else {
          EXPECT_TRUE(tif.empty());
          EXPECT_TRUE(alone.empty());
        }
      });
    for (std::thread& t : threads) t.join();
    ASSERT_EQ(got[0].size(), want.size());
    for (std::size_t m = 0; m < want.size(); ++m) {
      EXPECT_EQ(got[0][m].first, want[m].first);
      EXPECT_TRUE(got[0][m].second == want[m].second)
          << want[m].first << " differs, field " << HeatmapFieldName(field);
    }
    EXPECT_TRUE(got[1].empty());
    EXPECT_TRUE(got[2].empty());
    for (const std::size_t h : held) EXPECT_LT(h, whole.TriangleCount());
  }
}

// scene.max_edge's memory guard counts a part's share of the points (and the whole world's sort
// keys): a split that the budget refuses to one process passes for a part of an eighth.
TEST(WorldPart, MaxEdgeGuardCountsThePartsShare) {
  const Scene scene = SceneWith("  max_edge: 0.1\n");
  const World whole = BuildWorld(scene, {City()}, {"m.obj"});
  const double points = static_cast<double>(whole.points.size());
  ASSERT_GT(points, 1e5);
  const double before = MemoryBudget();
  // Over 150 bytes a point for one process; an eighth of that, and 16 for the keys, for a part.
  SetMemoryBudget(60 * points);
  const auto part = [&](double share) {
    return BuildWorldPart(scene, {City()}, {"m.obj"}, kSumBlockSize, share,
                          [](const Scene&, const World&, const std::vector<Box>&) {
                            return PartChoice{0, 1, [](const Vec3&, const Vec3&) { return false; }};
                          });
  };
  EXPECT_THROW(BuildWorld(scene, {City()}, {"m.obj"}), InputError);
  EXPECT_THROW(part(1.0), InputError);
  EXPECT_EQ(part(1.0 / 8).part->total_points, whole.points.size());
  SetMemoryBudget(before);
}

std::string MaxEdgeName(const ::testing::TestParamInfo<const char*>& param) {
  return param.index == 0 ? "None" : "Split";
}
// The setup checks of the parts, combined (SetupCombine, as under mpirun), warn as the whole
// world's do: sensor 1 stands under the roof at z = 4, whose triangles one part holds; the
// other parts' probes up meet nothing (the ground lies below).
TEST_P(WorldPartTest, CombinedSetupChecksAreTheWholeWorlds) {
  const std::string sensors =
      "sensors:\n  - {model: wide, position: [4, 4, 6], rotation_deg: [180, 20, 30]}\n"
      "  - {model: wide, position: [13.5, 13.5, 2], rotation_deg: [180, 0, 0]}\n";
  std::string text = test::Sub(kScene, "MAX_EDGE", GetParam());
  text = text.substr(0, text.find("sensors:")) + sensors;
  const Scene scene = ParseScene(text, "s.yaml", ".", {}, /*check_mesh_files=*/false);
  const World whole = BuildWorld(scene, {City()}, {"m.obj"});
  const RayScene whole_rays(whole.vertices_f.data(), whole.vertices.size() / 3,
                            whole.triangles.data(), whole.TriangleCount());
  const SetupCheck want = CheckSetup(scene, whole, &whole_rays);
  ASSERT_EQ(want.warnings.size(), 1u);
  EXPECT_NE(want.warnings[0].find("sensor 1 at"), std::string::npos) << want.warnings[0];
  const std::size_t n_blocks = BlockCount(whole.points.size(), kSumBlockSize);
  std::vector<World> parts;
  for (std::size_t r = 0; r < 3; ++r)
    parts.push_back(BuildWorldPart(scene, {City()}, {"m.obj"}, kSumBlockSize, 1.0,
                                   [&](const Scene&, const World&, const std::vector<Box>&) {
                                     return PartChoice{
                                         r * n_blocks / 3, (r + 1) * n_blocks / 3,
                                         [](const Vec3&, const Vec3&) { return false; }};
                                   }));
  std::vector<std::unique_ptr<RayScene>> rays;
  for (const World& p : parts)
    rays.push_back(std::make_unique<RayScene>(p.vertices_f.data(), p.vertices.size() / 3,
                                              p.triangles.data(), p.TriangleCount()));
  // First each part's own values, then every part's check with all of them combined.
  std::vector<double> areas;
  std::vector<bool> in_reach;
  std::vector<std::vector<SetupProbe>> probes;
  SetupCombine record;
  record.sum = [&](double mine) { return areas.push_back(mine), mine; };
  record.any = [&](bool mine) { return in_reach.push_back(mine), mine; };
  record.nearest = [&](const std::vector<SetupProbe>& mine) {
    return probes.push_back(mine), mine;
  };
  std::size_t alone_differ = 0;  // parts whose own check alone warns otherwise
  for (std::size_t r = 0; r < 3; ++r)
    alone_differ += CheckSetup(scene, parts[r], rays[r].get(), &record).warnings != want.warnings;
  EXPECT_GE(alone_differ, 2u) << "two parts alone do not see the roof";
  SetupCombine all;
  all.sum = [&](double) { return areas[0] + areas[1] + areas[2]; };
  all.any = [&](bool) { return in_reach[0] || in_reach[1] || in_reach[2]; };
  all.nearest = [&](const std::vector<SetupProbe>&) {
    std::vector<SetupProbe> n = probes[0];
    for (std::size_t r = 1; r < 3; ++r)
      for (std::size_t k = 0; k < n.size(); ++k)
        if (probes[r][k].t < n[k].t) n[k] = probes[r][k];
    return n;
  };
  for (std::size_t r = 0; r < 3; ++r) {
    const SetupCheck got = CheckSetup(scene, parts[r], rays[r].get(), &all);
    EXPECT_EQ(got.warnings, want.warnings) << r;
    EXPECT_EQ(got.triangles, want.triangles);
    EXPECT_EQ(got.task_points, want.task_points);
    EXPECT_NEAR(got.area, want.area, 1e-9 * want.area);
    EXPECT_EQ(got.Summary(), want.Summary());
  }
}

INSTANTIATE_TEST_SUITE_P(MaxEdge, WorldPartTest, ::testing::Values("", "  max_edge: 0.3\n"),
                         MaxEdgeName);

}  // namespace
}  // namespace flashcov
