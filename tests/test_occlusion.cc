// occlusion/: Embree behind RayScene. A wall must hide what is behind it: this fails at once
// if a ray is left at mask 0 (Debian's Embree is built with ray masks).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>

#include "engine/coverage/evaluator.h"
#include "occlusion/occlusion.h"

namespace flashcov {
namespace {

// A 10 × 10 m wall in the plane x = 5.
struct Wall {
  std::vector<float> v = {5, -5, -5, 5, 5, -5, 5, 5, 5, 5, -5, 5, 0};
  std::vector<std::uint32_t> t = {0, 1, 2, 0, 2, 3};
};

// A random direction, uniform on the sphere (rejection from the cube).
Vec3 RandomUnit(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Vec3 v;
  do v = Vec3(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1);
  while (v.squaredNorm() > 1 || v.squaredNorm() < 1e-4);
  return v.normalized();
}

// Triangles added one at a time (their own three vertices each), for one RayScene of them
// (which shares the buffers: nothing may be added after).
struct TriangleSoup {
  std::vector<float> v;  // 3 floats a vertex, and the padding RayScene reads after the last
  std::vector<std::uint32_t> t;
  bool sealed = false;
  std::uint32_t Add(const Vec3& a, const Vec3& b, const Vec3& c) {
    EXPECT_FALSE(sealed) << "a triangle added after the RayScene was built";
    const auto first = static_cast<std::uint32_t>(v.size() / 3);
    for (const Vec3& p : {a, b, c}) v.insert(v.end(), {float(p.x()), float(p.y()), float(p.z())});
    t.insert(t.end(), {first, first + 1, first + 2});
    return static_cast<std::uint32_t>(t.size() / 3 - 1);
  }
  RayScene Scene() {
    EXPECT_FALSE(sealed) << "one RayScene per soup";
    sealed = true;
    v.push_back(0);
    return RayScene(v.data(), (v.size() - 1) / 3, t.data(), t.size() / 3);
  }
};

Segment Seg(Vec3 from, Vec3 to) {
  Segment s;
  const Vec3 d = to - from;
  for (int k = 0; k < 3; ++k) s.org[k] = float(from[k]), s.dir[k] = float(d.normalized()[k]);
  s.tfar = float(d.norm());
  return s;
}

TEST(RayScene, WallHidesWhatIsBehindIt) {
  Wall w;
  RayScene rs(w.v.data(), 4, w.t.data(), 2);
  const Segment segs[] = {Seg({0, 0, 0}, {10, 0, 0}), Seg({0, 0, 0}, {4, 0, 0}),
                          Seg({0, 0, 0}, {10, 20, 0}), Seg({10, 1, 1}, {0, 1, 1})};
  std::uint8_t occ[4] = {9, 9, 9, 9};
  rs.Occluded(segs, 4, occ);
  EXPECT_EQ(occ[0], 1);  // through the wall
  EXPECT_EQ(occ[1], 0);  // stops before it
  EXPECT_EQ(occ[2], 0);  // passes beside it
  EXPECT_EQ(occ[3], 1);  // from behind: the wall is two-sided for occlusion
  std::uint8_t single[4];
  rs.OccludedSingle(segs, 4, single);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(single[i], occ[i]);
  EXPECT_EQ(rs.errors(), "");
}

// A segment lying in a plane through an edge of a triangle, with a direction component exactly
// 0 (a sensor at the height of a roof's edge): Embree's node traversal takes that component as
// +1e-18, so it culls a box whose top is at the segment's height, while its triangle test takes
// the edge as met. The answer must be the same whatever else the BVH holds (a rank's BVH holds
// a part of the mesh, engine/README.md "Across processes"): the hit counts only where the
// triangle's own box passes the traversal's test (occlusion/README.md, "Hits the BVH cannot
// cull").
TEST(RayScene, GrazingAnswerDoesNotDependOnTheOtherTriangles) {
  // Walls in the plane x = 5: one whose top edge is at z = 2, one whose bottom edge is.
  const std::array<Vec3, 3> top = {Vec3(5, -1, 2), Vec3(5, 1, 2), Vec3(5, 0, -6)};
  const std::array<Vec3, 3> bottom = {Vec3(5, -1, 2), Vec3(5, 1, 2), Vec3(5, 0, 8)};
  const Segment segs[] = {
      Seg({0, 0, 2}, {10, 0, 2}),      // along z = 2, through the top wall's top edge
      Seg({0, 0, 1.5}, {10, 0, 1.5}),  // well below the top edge: met
      Seg({0, 0, 2.5}, {10, 0, 2.5}),  // above it: not met
  };
  // (wall, the expected answers): the segment at z = 2 runs just above the top edge (not met)
  // and just inside the bottom wall (met), as the traversal takes a 0 component.
  const std::pair<std::array<Vec3, 3>, std::array<std::uint8_t, 3>> cases[] = {{top, {0, 1, 0}},
                                                                               {bottom, {1, 0, 1}}};
  for (const auto& [wall, expected] : cases) {
    for (int others = 0; others < 3; ++others) {
      TriangleSoup soup;
      soup.Add(wall[0], wall[1], wall[2]);
      // Copies of the wall along y (boxes of nodes ending at the wall's height), and with
      // others = 2 a tall triangle beside each (boxes reaching higher), none on a segment.
      for (int j = 1; j < 64 && others >= 1; ++j) {
        const Vec3 dy(0, 3.0 * j, 0);
        soup.Add(wall[0] + dy, wall[1] + dy, wall[2] + dy);
      }
      for (int j = 0; j < 64 && others >= 2; ++j) {
        const Vec3 dy(0, 3.0 * j, 0);
        soup.Add(Vec3(5.5, 1.3, -6) + dy, Vec3(6, 1.7, -6) + dy, Vec3(5.5, 1.5, 10) + dy);
      }
      RayScene rs = soup.Scene();
      std::uint8_t occ[3] = {9, 9, 9}, single[3] = {9, 9, 9};
      std::uint32_t blocker[3];
      rs.Occluded(segs, 3, occ);
      rs.OccludedSingle(segs, 3, single);
      for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(occ[i], expected[i]) << "segment " << i << ", other triangles " << others;
        EXPECT_EQ(single[i], expected[i]) << "segment " << i << ", other triangles " << others;
      }
      rs.OccludedWithBlockers(segs, 3, occ, blocker);
      for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(occ[i], expected[i]);
        EXPECT_EQ(blocker[i], expected[i] ? 0u : kNoHit);
      }
    }
  }
}

TEST(RayScene, FirstHitDistanceAndPrimitive) {
  Wall w;
  RayScene rs(w.v.data(), 4, w.t.data(), 2);
  Ray r{{0, 1, -2}, {1, 0, 0}, 100};
  Hit h;
  rs.Intersect(&r, 1, &h);
  ASSERT_NE(h.prim, kNoHit);
  EXPECT_NEAR(h.t, 5.0f, 1e-5);
  Ray miss{{0, 0, 0}, {-1, 0, 0}, 100};
  rs.Intersect(&miss, 1, &h);
  EXPECT_EQ(h.prim, kNoHit);
}

// The maps' first hits (IntersectTiesToLowest): the nearest of stacked triangles in any order,
// equal t to the lowest index (a vertical ray down the diagonal two coplanar triangles share),
// and a BVH over a subset of the triangles answers as the whole set wherever the whole set's
// first hit is in the subset.
TEST(RayScene, NearestHitTiesToTheLowestTriangle) {
  auto square = [](TriangleSoup& s, double z, bool flip) {
    // Two triangles over [0, 2]², sharing the diagonal x = y; `flip` adds them in the other
    // order.
    const Vec3 a(0, 0, z), b(2, 0, z), c(2, 2, z), d(0, 2, z);
    if (flip) {
      s.Add(a, c, d);
      s.Add(a, b, c);
    } else {
      s.Add(a, b, c);
      s.Add(a, c, d);
    }
  };
  for (const bool flip : {false, true}) {
    TriangleSoup s;
    square(s, 3, flip);   // 0, 1: the roof
    square(s, 7, !flip);  // 2, 3: above it
    square(s, 1, flip);   // 4, 5
    const RayScene rs = s.Scene();
    // On the diagonal: both triangles at z = 7 meet the ray at t = 3.
    const Ray on{{1, 1, 10}, {0, 0, -1}, 20}, off{{1.5f, 0.5f, 10}, {0, 0, -1}, 20};
    const Ray miss{{5, 5, 10}, {0, 0, -1}, 20}, short_ray{{1, 1, 10}, {0, 0, -1}, 2};
    const Ray rays[4] = {on, off, miss, short_ray};
    Hit h[4];
    rs.IntersectTiesToLowest(rays, 4, h);
    EXPECT_EQ(h[0].prim, 2u) << "flip " << flip;
    EXPECT_EQ(h[0].t, 3.0f);
    // Off the diagonal, below it: triangle (a, b, c) of the top square.
    EXPECT_EQ(h[1].prim, flip ? 2u : 3u);
    EXPECT_EQ(h[1].t, 3.0f);
    EXPECT_NEAR(h[1].u + h[1].v, 0.75, 1e-6);
    EXPECT_EQ(h[1].ng[0], 0.0f);
    EXPECT_EQ(h[1].ng[1], 0.0f);
    EXPECT_NE(h[1].ng[2], 0.0f);
    EXPECT_EQ(h[2].prim, kNoHit);
    EXPECT_EQ(h[3].prim, kNoHit);
    // Intersect finds the same distance and, off the diagonal, the same triangle.
    Hit first;
    rs.Intersect(&off, 1, &first);
    EXPECT_EQ(first.prim, h[1].prim);
    EXPECT_EQ(first.t, h[1].t);
    EXPECT_EQ(first.u, h[1].u);
    EXPECT_EQ(first.v, h[1].v);
  }

  // 40 × 40 flat squares of two triangles each, numbered in shuffled order so that tied
  // triangles lie in different nodes: a ray down each square's diagonal meets both at one t,
  // and the answer is the lower of the two indices.
  {
    TriangleSoup s;
    std::vector<std::uint32_t> order(2 * 40 * 40);
    for (std::uint32_t k = 0; k < order.size(); ++k) order[k] = k;
    std::shuffle(order.begin(), order.end(), std::mt19937(5));
    std::vector<std::array<Vec3, 3>> tri(order.size());
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) {
        const Vec3 a(i, j, 2), b(i + 1, j, 2), c(i + 1, j + 1, 2), d(i, j + 1, 2);
        tri[order[2 * (40 * i + j)]] = {a, b, c};
        tri[order[2 * (40 * i + j) + 1]] = {a, c, d};
      }
    for (const auto& t : tri) s.Add(t[0], t[1], t[2]);
    const RayScene rs = s.Scene();
    std::vector<Ray> rays;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) rays.push_back(Ray{{i + 0.5f, j + 0.5f, 10}, {0, 0, -1}, 20});
    std::vector<Hit> h(rays.size());
    rs.IntersectTiesToLowest(rays.data(), rays.size(), h.data());
    for (std::size_t q = 0; q < rays.size(); ++q) {
      const std::uint32_t want = std::min(order[2 * q], order[2 * q + 1]);
      ASSERT_EQ(h[q].prim, want) << "square " << q;
      ASSERT_EQ(h[q].t, 8.0f);
    }
  }

  // Random triangles; the subset keeps every third, in order.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 20);
  TriangleSoup whole, part;
  std::vector<std::uint32_t> global;
  for (std::uint32_t k = 0; k < 600; ++k) {
    const Vec3 a(u(rng), u(rng), u(rng));
    const Vec3 b = a + Vec3(u(rng), u(rng), u(rng)) / 4, c = a + Vec3(u(rng), u(rng), u(rng)) / 4;
    whole.Add(a, b, c);
    if (k % 3 == 0) part.Add(a, b, c), global.push_back(k);
  }
  const RayScene rs_whole = whole.Scene(), rs_part = part.Scene();
  std::vector<Ray> rays(4000);
  for (Ray& r : rays)
    r = Ray{{static_cast<float>(u(rng)), static_cast<float>(u(rng)), 30}, {0, 0, -1}, 40};
  std::vector<Hit> hw(rays.size()), hp(rays.size());
  rs_whole.IntersectTiesToLowest(rays.data(), rays.size(), hw.data());
  rs_part.IntersectTiesToLowest(rays.data(), rays.size(), hp.data());
  int compared = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (hw[i].prim == kNoHit || hw[i].prim % 3 != 0) continue;
    ++compared;
    ASSERT_NE(hp[i].prim, kNoHit) << i;
    EXPECT_EQ(global[hp[i].prim], hw[i].prim) << i;
    EXPECT_EQ(hp[i].t, hw[i].t) << i;
    EXPECT_EQ(hp[i].u, hw[i].u) << i;
    EXPECT_EQ(hp[i].v, hw[i].v) << i;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(hp[i].ng[k], hw[i].ng[k]) << i;
  }
  EXPECT_GT(compared, 300);
}

// 300 random triangles of size ~20 / `shrink` m in a 20 m box (v, t), and `segments` random
// segments through the box.
struct Soup {
  std::vector<float> v;
  std::vector<std::uint32_t> t;
  std::vector<Segment> segs;
  Soup(unsigned seed, float shrink, int segments) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-10, 10);
    for (int i = 0; i < 300; ++i) {
      const float cx = u(rng), cy = u(rng), cz = u(rng);
      for (int k = 0; k < 3; ++k)
        v.insert(v.end(), {cx + u(rng) / shrink, cy + u(rng) / shrink, cz + u(rng) / shrink});
      t.insert(t.end(), {3u * i, 3u * i + 1, 3u * i + 2});
    }
    v.push_back(0);
    for (int i = 0; i < segments; ++i)
      segs.push_back(Seg({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}));
  }
};

TEST(RayScene, StreamAndSingleAgreeOnRandomRays) {
  const Soup soup(5, 5, 5000);
  const std::vector<Segment>& segs = soup.segs;
  RayScene rs(soup.v.data(), 900, soup.t.data(), 300);
  std::vector<std::uint8_t> a(segs.size()), b(segs.size());
  rs.Occluded(segs.data(), segs.size(), a.data());
  rs.OccludedSingle(segs.data(), segs.size(), b.data());
  EXPECT_EQ(a, b);
  int hidden = 0;
  for (auto x : a) hidden += x;
  EXPECT_GT(hidden, 100);  // the test means something: many rays are blocked
  EXPECT_LT(hidden, 4900);
}

// Blockers: the answers of Occluded, each occluded segment with a triangle that meets it.
TEST(RayScene, BlockersAreTrianglesTheSegmentsCross) {
  const Soup soup(7, 3, 3000);
  const std::vector<float>& v = soup.v;
  const std::vector<std::uint32_t>& t = soup.t;
  const std::vector<Segment>& segs = soup.segs;
  RayScene rs(v.data(), 900, t.data(), 300);
  std::vector<std::uint8_t> plain(segs.size()), occ(segs.size());
  std::vector<std::uint32_t> blocker(segs.size(), 12345);
  rs.Occluded(segs.data(), segs.size(), plain.data());
  rs.OccludedWithBlockers(segs.data(), segs.size(), occ.data(), blocker.data());
  EXPECT_EQ(occ, plain);
  int hidden = 0, confirmed = 0;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    if (!occ[i]) {
      EXPECT_EQ(blocker[i], kNoHit) << i;
      continue;
    }
    ++hidden;
    ASSERT_LT(blocker[i], 300u) << i;
    // The blocker meets this segment (one triangle alone: a scene of it occludes the segment).
    RayScene one(v.data(), 900, &t[3 * blocker[i]], 1);
    std::uint8_t alone = 0;
    one.Occluded(&segs[i], 1, &alone);
    EXPECT_EQ(alone, 1) << i;
    confirmed += rs.SegmentCrossesWellInside(segs[i], blocker[i], 1e-4);
  }
  EXPECT_GT(hidden, 100);
  EXPECT_GT(confirmed, hidden / 2);  // most crossings are not near an edge
}

// The wall x = 5 (triangles (5,−5,−5) (5,5,−5) (5,5,5) and (5,−5,−5) (5,5,5) (5,−5,5)).
TEST(RayScene, SegmentCrossesWellInsideNeedsTheMargins) {
  Wall w;
  RayScene rs(w.v.data(), 4, w.t.data(), 2);
  // Through triangle 0 (y > z) at (5, 2, −2): well inside.
  EXPECT_TRUE(rs.SegmentCrossesWellInside(Seg({0, 2, -2}, {10, 2, -2}), 0, 0.01));
  EXPECT_FALSE(
      rs.SegmentCrossesWellInside(Seg({0, 2, -2}, {10, 2, -2}), 1, 0.01));  // the other one
  // From behind (the test is two-sided, like Embree's occlusion).
  EXPECT_TRUE(rs.SegmentCrossesWellInside(Seg({10, 2, -2}, {0, 2, -2}), 0, 0.01));
  // 5 mm from the diagonal y = z: inside by 5 mm / √2 = 3.5 mm, less than a 1 cm margin.
  EXPECT_TRUE(rs.SegmentCrossesWellInside(Seg({0, 0.005, 0}, {10, 0.005, 0}), 0, 0.001));
  EXPECT_FALSE(rs.SegmentCrossesWellInside(Seg({0, 0.005, 0}, {10, 0.005, 0}), 0, 0.01));
  // Near the outer edge y = 5.
  EXPECT_FALSE(rs.SegmentCrossesWellInside(Seg({0, 4.995, 0}, {10, 4.995, 0}), 0, 0.01));
  // Ends before the wall, or within the margin of it.
  EXPECT_FALSE(rs.SegmentCrossesWellInside(Seg({0, 2, -2}, {4.9, 2, -2}), 0, 0.01));
  EXPECT_FALSE(rs.SegmentCrossesWellInside(Seg({0, 2, -2}, {5.005, 2, -2}), 0, 0.01));
  EXPECT_TRUE(rs.SegmentCrossesWellInside(Seg({0, 2, -2}, {5.02, 2, -2}), 0, 0.01));
  // Starts behind the wall, going away from it.
  EXPECT_FALSE(rs.SegmentCrossesWellInside(Seg({6, 2, -2}, {10, 2, -2}), 0, 0.01));
  // Grazing: cos θ = 0.01 < 0.05, even through the middle at (5, 2, −2).
  EXPECT_FALSE(rs.SegmentCrossesWellInside(
      Seg({4, 2 - 0.99995 * 100, -2}, {6, 2 + 0.99995 * 100, -2}), 0, 1e-6));
  // The margin grows as 1 / cos: at 60° incidence a 2 cm margin needs 4 cm of room.
  const double c60 = 0.5, s60 = std::sqrt(0.75);
  const Segment tilted = Seg({5 - 3 * c60, 2 - 3 * s60, -2}, {5 + 3 * c60, 2 + 3 * s60, -2});
  EXPECT_TRUE(rs.SegmentCrossesWellInside(tilted, 0, 0.02));
  // (5, 2, −2) lies 4 / √2 = 2.83 m inside the diagonal and 3 m inside y = 5: margins of
  // 1.3 m (2.6 m after 1 / cos) pass, 1.5 m (3 m) do not.
  EXPECT_TRUE(rs.SegmentCrossesWellInside(tilted, 0, 1.3));
  EXPECT_FALSE(rs.SegmentCrossesWellInside(tilted, 0, 1.5));
  EXPECT_FALSE(rs.SegmentCrossesWellInside(tilted, 7, 0.01));  // no such triangle
}

// A passed blocker re-check (with the evaluator's margins, BlockerRecheckMargins) implies that
// Embree reports the float segment occluded. Each case builds a triangle around the point x
// where the segment crosses it, with one edge 0.3–3 times the margin (after 1 / cos) from x,
// or the target just beyond x, far from the coordinate origin (R = 700 m), sensors 1 m to
// 10 km away; many cases pass near the threshold, none may disagree with Embree.
TEST(RayScene, BlockerRecheckImpliesEmbreeOcclusion) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  const auto unit = [&] { return RandomUnit(rng); };
  const double R = 700, segment_margin = 1e-4;
  int passed = 0, near_edge = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Vec3 x(600 + 50 * u(rng), -400 - 50 * u(rng), 30 * u(rng));
    const Vec3 dir = unit();
    Vec3 n = unit();
    if (std::abs(n.dot(dir)) < 0.06) continue;
    const double t0 = std::pow(10.0, 4 * u(rng));  // 1 m … 10 km
    const bool at_end = u(rng) < 0.3;
    const Vec3 origin = x - t0 * dir;
    // The target beyond x: far, or near the end gap.
    const double g0 = at_end ? 0.0 : 0.5 + 5 * u(rng);
    const BlockerMargins m0 = BlockerRecheckMargins(origin, x + dir * (g0 + 1), segment_margin, R);
    const double cos_inc = std::abs(n.dot(dir));
    const double scaled = m0.margin / cos_inc;
    const double g = at_end ? m0.end_gap + (0.3 + 3 * u(rng)) * scaled : g0;
    const Vec3 target = x + g * dir;
    const BlockerMargins bm = BlockerRecheckMargins(origin, target, segment_margin, R);
    // The triangle in the plane through x with normal n: edge ab at h from x, c far.
    const Vec3 e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    const double h = at_end ? 0.5 : (0.3 + 3 * u(rng)) * scaled;
    const Vec3 a = x - h * e2 - (0.2 + u(rng)) * e1, b = x - h * e2 + (0.2 + u(rng)) * e1,
               c = x + (1 + u(rng)) * e2;
    std::vector<float> v;
    for (const Vec3& p : {a, b, c}) v.insert(v.end(), {float(p.x()), float(p.y()), float(p.z())});
    v.push_back(0);
    const std::uint32_t tri[3] = {0, 1, 2};
    RayScene rs(v.data(), 3, tri, 1);
    if (!rs.SegmentCrossesWellInside(origin.data(), target.data(), bm.end_gap, 0, bm.margin))
      continue;
    ++passed;
    near_edge += !at_end && h < 3 * scaled;
    Segment seg;
    ASSERT_TRUE(MakeVisibilitySegment(origin, target, unit(), segment_margin, R, seg)) << trial;
    std::uint8_t occ = 0;
    rs.Occluded(&seg, 1, &occ);
    ASSERT_EQ(occ, 1) << "trial " << trial << ": the re-check passed but Embree sees through";
  }
  EXPECT_GT(passed, 2000);
  EXPECT_GT(near_edge, 1000);
}

// A run of re-checks from one origin (the evaluator's: the margins computed in the lanes from
// each segment's length) answers what one re-check with BlockerRecheckMargins' margins
// answers: runs from origins 1 m to 10 km from their targets, the triangles near the
// thresholds the margins set (an edge, the end gap), either winding, both lanes and one at a
// time, and the degenerate queries (no triangle, a triangle of no area, a segment in the
// triangle's plane, a target at the origin, a NaN target) among them, sharing lanes with
// ordinary ones.
TEST(RayScene, RunOfBlockerRechecksIsTheQueryAnswer) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(0, 1);
  const auto unit = [&] { return RandomUnit(rng); };
  const double R = 700, segment_margin = 1e-4;
  TriangleSoup soup;
  struct Run {
    Vec3 origin;
    std::vector<Vec3> targets;
    std::vector<std::uint32_t> prims;
  };
  std::vector<Run> runs;
  for (int r = 0; r < 12; ++r) {
    Run run;
    const Vec3 centre(600 + 50 * u(rng), -400 - 50 * u(rng), 30 * u(rng));
    run.origin = centre - std::pow(10.0, 4 * u(rng)) * unit();
    for (int trial = 0; trial < 500; ++trial) {
      const Vec3 x = centre + 20 * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      const Vec3 dir = (x - run.origin).normalized(), n = unit();
      const bool at_end = u(rng) < 0.3;
      const BlockerMargins m0 = BlockerRecheckMargins(run.origin, x + dir, segment_margin, R);
      const double scaled = m0.margin / std::max(std::abs(n.dot(dir)), 0.01);
      const double g = at_end ? m0.end_gap + (3 * u(rng) - 0.5) * scaled : 0.5 + 5 * u(rng);
      const Vec3 e1 = n.unitOrthogonal(), e2 = n.cross(e1);
      const double h = at_end ? 0.5 : (3 * u(rng) - 0.5) * scaled;
      const Vec3 a = x - h * e2 - (0.2 + u(rng)) * e1, b = x - h * e2 + (0.2 + u(rng)) * e1,
                 c = x + (1 + u(rng)) * e2;
      run.targets.push_back(x + g * dir);
      run.prims.push_back(u(rng) < 0.5 ? soup.Add(a, b, c) : soup.Add(b, a, c));
      switch (trial % 17) {  // a degenerate query now and then, in varying lanes
        case 2:
          run.targets.push_back(x + g * dir), run.prims.push_back(1u << 30);
          break;
        case 9:
          run.targets.push_back(run.origin), run.prims.push_back(run.prims.back());
          break;
        case 13:
          run.targets.push_back(Vec3(x.x(), std::nan(""), x.z()));
          run.prims.push_back(run.prims.back());
          break;
        case 5:  // a triangle of no area on the segment
          run.targets.push_back(x + g * dir), run.prims.push_back(soup.Add(a, a, x));
          break;
        case 11:  // the segment in the triangle's plane, through it
          run.targets.push_back(x + g * dir);
          run.prims.push_back(soup.Add(x - dir + e1, x - dir - e1, x + 0.5 * g * dir));
          break;
        default:
          break;
      }
    }
    runs.push_back(std::move(run));
  }
  const RayScene rs = soup.Scene();
  std::size_t crosses = 0, total = 0;
  for (const Run& run : runs) {
    BlockerRun br;
    std::copy_n(run.origin.data(), 3, br.from);
    br.targets = run.targets.data()->data();
    br.segment_margin = segment_margin;
    br.max_abs_coord = R;
    // Every target once, in a shuffled order: the index picks the target.
    std::vector<std::uint16_t> index(run.targets.size());
    for (std::size_t k = 0; k < index.size(); ++k) index[k] = static_cast<std::uint16_t>(k);
    std::shuffle(index.begin(), index.end(), rng);
    std::vector<std::uint32_t> prims(index.size());
    for (std::size_t k = 0; k < index.size(); ++k) prims[k] = run.prims[index[k]];
    std::vector<std::uint8_t> lanes(index.size(), 7), single(index.size(), 7);
    rs.SegmentsCrossWellInside(br, index.data(), prims.data(), index.size(), lanes.data());
    rs.SegmentsCrossWellInside(br, index.data(), prims.data(), index.size(), single.data(),
                               /*lanes=*/false);
    for (std::size_t k = 0; k < index.size(); ++k) {
      const Vec3& to = run.targets[index[k]];
      const BlockerMargins bm = BlockerRecheckMargins(run.origin, to, segment_margin, R);
      const bool expected = rs.SegmentCrossesWellInside(run.origin.data(), to.data(), bm.end_gap,
                                                        prims[k], bm.margin);
      ASSERT_EQ(single[k], expected ? 1 : 0) << "query " << k;
      ASSERT_EQ(lanes[k], expected ? 1 : 0) << "query " << k << " (lane " << k % 4 << ")";
      crosses += expected;
      ++total;
    }
  }
  EXPECT_GT(crosses, total / 5);
  EXPECT_LT(crosses, total * 4 / 5);
}

// The re-check of the blocker `prim` from `origin` toward `to`, one at a time and in lanes
// (a run of one query), with the margins the evaluator gives it.
bool Recheck(const RayScene& rs, const Vec3& origin, const Vec3& to, std::uint32_t prim,
             double segment_margin, double R) {
  const BlockerMargins bm = BlockerRecheckMargins(origin, to, segment_margin, R);
  const bool one =
      rs.SegmentCrossesWellInside(origin.data(), to.data(), bm.end_gap, prim, bm.margin);
  BlockerRun br;
  std::copy_n(origin.data(), 3, br.from);
  br.targets = to.data();
  br.segment_margin = segment_margin;
  br.max_abs_coord = R;
  const std::uint16_t index[4] = {0, 0, 0, 0};
  const std::uint32_t prims[4] = {prim, prim, prim, prim};
  std::uint8_t lanes[4] = {7, 7, 7, 7};
  rs.SegmentsCrossWellInside(br, index, prims, 4, lanes);
  for (std::uint8_t l : lanes) EXPECT_EQ(l, one ? 1 : 0);
  return one;
}

// A closed-form certificate: a 20 m triangle in z = 0, the target 1 m below it, the origin
// 5 m above and far to the side, so that the segment crosses 0.167 m inside the edge y = −10.
// The plane through the target and that edge, 1/√101 m from the origin, binds (the other
// conditions leave metres): ρ = 1/√101 − 2 M (L + cap) / r, with r = √101 the target's
// distance to the edge and M the re-check's margin for a segment cap longer. Just past that
// plane the crossing is outside the edge, and the re-check fails.
TEST(RayScene, BlockerCertificateOfAKnownCrossing) {
  TriangleSoup soup;
  const std::uint32_t prim = soup.Add({-10, -10, 0}, {10, -10, 0}, {0, 10, 0});
  const RayScene rs = soup.Scene();
  const double R = 100, segment_margin = 1e-4, cap = 1.0;
  const Vec3 o(0, -59, 5), p(0, 0, -1);
  const double rho = rs.BlockerCertificate(o.data(), p.data(), prim, segment_margin, R, cap);
  const double L = (p - o).norm();
  double gap, M;
  BlockerMarginsOf(L + cap, 59 + cap, segment_margin, BlockerGapConstant(R), R, gap, M);
  const double plane = 1 / std::sqrt(101.0);
  EXPECT_NEAR(rho, plane - 2 * M * (L + cap) / std::sqrt(101.0), 1e-9);
  EXPECT_GT(rho, 0.8 * plane);
  const Vec3 out = -Vec3(0, 1, 10).normalized();  // out of that plane, away from T's side
  EXPECT_TRUE(Recheck(rs, o + rho * out, p, prim, segment_margin, R));
  EXPECT_FALSE(Recheck(rs, o + (plane + 1e-3) * out, p, prim, segment_margin, R));
  // Capped; none when the origin is on the target's side, or the target is on the triangle.
  EXPECT_EQ(rs.BlockerCertificate(o.data(), p.data(), prim, segment_margin, R, 0.05), 0.05);
  const Vec3 same_side(0, -59, -2), on_plane(0, 0, 0);
  EXPECT_EQ(rs.BlockerCertificate(same_side.data(), p.data(), prim, segment_margin, R, cap), 0);
  EXPECT_EQ(rs.BlockerCertificate(o.data(), on_plane.data(), prim, segment_margin, R, cap), 0);
  EXPECT_EQ(rs.BlockerCertificate(o.data(), p.data(), 1u << 30, segment_margin, R, cap), 0);
}

// Random crossings at every distance, near every boundary of the re-check (edges, the target's
// end gap, grazing incidence): from every origin within the certificate's radius (on its
// sphere, in random directions and toward each plane it is bounded by) the re-check passes.
TEST(RayScene, BlockerCertificateKeepsTheRecheck) {
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(0, 1);
  const double R = 900, segment_margin = 1e-4;
  TriangleSoup soup;
  struct Query {
    Vec3 origin, target;
    std::uint32_t prim;
    std::array<Vec3, 3> v;
  };
  std::vector<Query> queries;
  for (int trial = 0; trial < 3000; ++trial) {
    const Vec3 centre(500 + 100 * u(rng), -300 + 100 * u(rng), 40 * u(rng));
    const Vec3 n = RandomUnit(rng), e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    const double size = std::pow(10.0, 2 * u(rng) - 1);  // 0.1 to 10 m
    const Vec3 a = centre + size * (-e1 - e2), b = centre + size * (e1 - e2),
               c = centre + size * (0.2 * e1 + e2);
    // A crossing point anywhere in the triangle (or a little outside), at any incidence.
    double sb = 1.1 * u(rng) - 0.05, sc = 1.1 * u(rng) - 0.05;
    if (sb + sc > 1.05) sb = 1.05 - sb, sc = 1.05 - sc;
    const Vec3 x = a + sb * (b - a) + sc * (c - a);
    Vec3 dir = RandomUnit(rng);
    if (dir.dot(n) < 0) dir = -dir;
    const double far = std::pow(10.0, 0.3 + 2.2 * u(rng));    // 2 m to 300 m
    const double behind = std::pow(10.0, -3 + 3.5 * u(rng));  // 1 mm to 3 m
    const bool flip = u(rng) < 0.5;
    Query q{
        x - far * dir, x + behind * dir, flip ? soup.Add(b, a, c) : soup.Add(a, b, c), {a, b, c}};
    queries.push_back(q);
  }
  const RayScene rs = soup.Scene();
  int certified = 0, checked = 0;
  for (const Query& q : queries) {
    const double rho =
        rs.BlockerCertificate(q.origin.data(), q.target.data(), q.prim, segment_margin, R, 1.0);
    ASSERT_GE(rho, 0);
    ASSERT_LE(rho, 1.0);
    if (rho == 0) continue;
    ++certified;
    ASSERT_TRUE(Recheck(rs, q.origin, q.target, q.prim, segment_margin, R));
    // Random directions, toward the triangle's plane, and out of the planes through the
    // target and each edge (the directions that shrink the distances the certificate bounds).
    std::vector<Vec3> moves;
    for (int k = 0; k < 8; ++k) moves.push_back(rho * RandomUnit(rng));
    const Vec3 n = (q.v[1] - q.v[0]).cross(q.v[2] - q.v[0]).normalized();
    moves.push_back(rho * (n.dot(q.target - q.origin) > 0 ? n : Vec3(-n)));
    for (int k = 0; k < 3; ++k) {
      const Vec3 &va = q.v[k], &vb = q.v[(k + 1) % 3], &vc = q.v[(k + 2) % 3];
      Vec3 side = (va - q.target).cross(vb - q.target).normalized();
      if (side.dot(vc - q.target) > 0) side = -side;  // out of T's side
      moves.push_back(rho * side);
    }
    for (const Vec3& m : moves) {
      ASSERT_TRUE(Recheck(rs, q.origin + m, q.target, q.prim, segment_margin, R))
          << "rho " << rho << " move " << m.transpose();
      ++checked;
    }
  }
  EXPECT_GT(certified, 600);
  EXPECT_LT(certified, 2900);  // near the boundaries, none
  EXPECT_GT(checked, 7000);
}

TEST(VisibilitySegment, StopsShortOfItsOwnSurface) {
  // A point on the wall seen from the front: the segment ends before the wall (sensors/README.md,
  // "Self-occlusion margin").
  Wall w;
  RayScene rs(w.v.data(), 4, w.t.data(), 2);
  Segment s;
  ASSERT_TRUE(
      MakeVisibilitySegment(Vec3(0, 0.3, 0.2), Vec3(5, 1, 1), Vec3(-1, 0, 0), 1e-4, 5.0, s));
  const double length = (Vec3(5, 1, 1) - Vec3(0, 0.3, 0.2)).norm();
  EXPECT_NEAR(s.tfar, length * (1 - 1e-4), 1e-5);
  std::uint8_t occ = 9;
  rs.Occluded(&s, 1, &occ);
  EXPECT_EQ(occ, 0);
  // Grazing: the float term 32 ε R / max(cos θ, 0.05) dominates at a large R.
  ASSERT_TRUE(
      MakeVisibilitySegment(Vec3(0, 0, 0), Vec3(100, 0, 0), Vec3(0, 0, 1), 1e-4, 3000.0, s));
  EXPECT_NEAR(100 - s.tfar, 32 * kFloatEpsilon * 3000 / 0.05, 1e-3);
}

// The segment as MakeVisibilitySegment made it with Eigen before its operations were spelled
// out (the bits every output since depends on).
bool EigenVisibilitySegment(const Vec3& origin, const Vec3& target, const Vec3& normal,
                            double segment_margin, double max_abs_coord, Segment& out) {
  const Vec3 d = target - origin;
  const double length = d.norm();
  if (!(length > 0)) return false;
  const Vec3 dir = d / length;
  const double cos_theta = std::abs(dir.dot(normal));
  const double margin = std::max(segment_margin * length,
                                 32.0 * kFloatEpsilon * max_abs_coord / std::max(cos_theta, 0.05));
  const double tfar = length - margin;
  if (!(tfar > 0)) return false;
  for (int k = 0; k < 3; ++k) {
    out.org[k] = static_cast<float>(origin[k]);
    out.dir[k] = static_cast<float>(dir[k]);
  }
  out.tfar = static_cast<float>(tfar);
  return true;
}

TEST(VisibilitySegment, BatchedBuildIsBitIdenticalToOneAtATime) {
  // MakeVisibilitySegments at each SIMD level this CPU has (scalar, SSE2 two lanes, AVX2 four)
  // against MakeVisibilitySegment and its former Eigen form, byte for byte, over random
  // targets and the edge cases: a target on the origin (no segment), a margin longer than the
  // segment, grazing and NaN normals, repeated and unordered indices, every count modulo 4
  // (the tails), far origins (large R). Nothing is written past `count`.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr std::size_t kGuard = 5;
  for (int trial = 0; trial < 200; ++trial) {
    const double R = trial % 3 == 0 ? 3.0e5 : 300.0;
    const double margin = trial % 4 == 0 ? 0.0 : trial % 4 == 1 ? 1e-4 : 0.3;
    const Vec3 origin(50 * u(rng), 50 * u(rng), 8 + u(rng));
    const std::size_t n_points = 37;
    std::vector<Vec3> targets(n_points), normals(n_points);
    for (std::size_t k = 0; k < n_points; ++k) {
      targets[k] = Vec3(60 * u(rng), 60 * u(rng), 3 * u(rng));
      normals[k] = Vec3(u(rng), u(rng), u(rng)).normalized();
    }
    targets[0] = origin;                                  // zero length
    targets[1] = origin + Vec3(1e-9, 0, 0);               // margin > length at large R
    normals[2] = (targets[2] - origin).unitOrthogonal();  // grazing: cos θ = 0
    normals[3] = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    const std::size_t count = 1 + static_cast<std::size_t>(trial) % 60;
    std::vector<std::uint16_t> index(count);
    for (std::size_t j = 0; j < count; ++j)
      index[j] = static_cast<std::uint16_t>(j < 4 ? (j + static_cast<std::size_t>(trial)) % 4
                                                  : rng() % n_points);
    for (SimdLevel level : {SimdLevel::kScalar, SimdLevel::kSse2, SimdLevel::kAvx2}) {
      if (level > BestSimdLevel()) continue;
      SCOPED_TRACE("trial " + std::to_string(trial) + ", SIMD level " +
                   std::to_string(static_cast<int>(level)));
      std::vector<Segment> batch(count + kGuard);
      std::vector<std::uint8_t> ok(count + kGuard, 0xAB);
      std::memset(batch.data(), 0xAB, batch.size() * sizeof(Segment));
      const std::size_t made =
          MakeVisibilitySegments(origin, targets.data(), normals.data(), index.data(), count,
                                 margin, R, batch.data(), ok.data(), level);
      std::size_t expected = 0;
      for (std::size_t j = 0; j < count; ++j) {
        Segment one, eigen;
        const bool one_made =
            MakeVisibilitySegment(origin, targets[index[j]], normals[index[j]], margin, R, one);
        ASSERT_EQ(
            EigenVisibilitySegment(origin, targets[index[j]], normals[index[j]], margin, R, eigen),
            one_made);
        ASSERT_EQ(ok[j], one_made ? 1 : 0) << "j " << j;
        expected += one_made;
        if (one_made) {
          ASSERT_EQ(std::memcmp(&one, &eigen, sizeof(Segment)), 0) << "j " << j;
          ASSERT_EQ(std::memcmp(&one, &batch[j], sizeof(Segment)), 0) << "j " << j;
        }
      }
      EXPECT_EQ(made, expected);
      for (std::size_t j = count; j < count + kGuard; ++j) {
        EXPECT_EQ(ok[j], 0xAB) << "written past count at " << j;
        const auto* bytes = reinterpret_cast<const unsigned char*>(&batch[j]);
        for (std::size_t b = 0; b < sizeof(Segment); ++b)
          ASSERT_EQ(bytes[b], 0xAB) << "written past count at " << j;
      }
    }
  }
  std::printf("[ info ] widest SIMD level here: %d (0 scalar, 1 SSE2, 2 AVX2)\n",
              static_cast<int>(BestSimdLevel()));
}

}  // namespace
}  // namespace flashcov
