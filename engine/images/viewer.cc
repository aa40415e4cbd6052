#include "engine/images/viewer.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <string_view>
#include <tuple>
#include <unordered_map>

#include "engine/base/json.h"
#include "engine/base/palette.h"
#include "engine/base/parallel.h"
#include "engine/images/heatmap.h"
#include "engine/output/output.h"
#include "engine/output/sensor_mesh.h"
#include "engine/world/presets.h"
#include "sensors/error.h"
#include "sensors/measure.h"

namespace flashcov {

namespace fs = std::filesystem;
static_assert(std::endian::native == std::endian::little,
              "viewer_data.js holds little-endian typed arrays");

namespace {

// ---- The drawn surface ----

// A task point's three corners (local, double) in the order its centroid adds them.
std::array<Vec3, 3> Corners(const World& w, std::size_t t) {
  const TaskPoints& tp = w.points;
  if (!tp.corners.empty()) {
    const double* c = tp.corners.data() + 9 * t;
    return {Vec3(c[0], c[1], c[2]), Vec3(c[3], c[4], c[5]), Vec3(c[6], c[7], c[8])};
  }
  const std::uint32_t* v = w.triangles.data() + 3 * t;
  return {w.LocalVertex(v[0]), w.LocalVertex(v[1]), w.LocalVertex(v[2])};
}

// Vertices shared by exact coordinates (the leaves of max_edge carry their own corners).
struct VertexIndex {
  struct Key {
    std::array<std::uint64_t, 3> bits;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = k.bits[0] * 0x9e3779b97f4a7c15ull;
      h = (h ^ (h >> 29) ^ k.bits[1]) * 0xbf58476d1ce4e5b9ull;
      h = (h ^ (h >> 32) ^ k.bits[2]) * 0x94d049bb133111ebull;
      return static_cast<std::size_t>(h ^ (h >> 31));
    }
  };
  std::vector<double>& vertices;
  std::unordered_map<Key, std::uint32_t, Hash> index;
  std::uint32_t Of(const Vec3& v) {
    const Key key{{std::bit_cast<std::uint64_t>(v.x()), std::bit_cast<std::uint64_t>(v.y()),
                   std::bit_cast<std::uint64_t>(v.z())}};
    const auto [it, added] = index.emplace(key, static_cast<std::uint32_t>(vertices.size() / 3));
    if (added) vertices.insert(vertices.end(), {v.x(), v.y(), v.z()});
    return it->second;
  }
};

// An uncovered, horizontal task point that is half of an axis-aligned grid square: the square,
// its height and reason, and which of the square's corners (0 (x0, y0), 1 (x1, y0), 2 (x1, y1),
// 3 (x0, y1)) it lacks. Two halves make the square when they lack opposite corners.
struct Half {
  double z, x0, y0, x1, y1;
  std::uint8_t reason, missing;
  std::uint32_t point;
  auto Key() const { return std::tie(z, reason, y0, y1, x0, x1); }
};

std::optional<Half> GroundHalf(const World& w, const Evaluation& ev, std::size_t t) {
  const PointResults& pr = ev.points;
  if (pr.k[t] != 0 || w.points.nz[t] != 1.0) return std::nullopt;
  const auto c = Corners(w, t);
  if (c[0].z() != c[1].z() || c[0].z() != c[2].z()) return std::nullopt;
  Half h{c[0].z(), c[0].x(),     c[0].y(), c[0].x(),
         c[0].y(), pr.reason[t], 0,        static_cast<std::uint32_t>(t)};
  for (const Vec3& v : c) {
    h.x0 = std::min(h.x0, v.x()), h.x1 = std::max(h.x1, v.x());
    h.y0 = std::min(h.y0, v.y()), h.y1 = std::max(h.y1, v.y());
  }
  if (!(h.x0 < h.x1 && h.y0 < h.y1)) return std::nullopt;
  bool has[4] = {false, false, false, false};
  for (const Vec3& v : c) {
    const bool x = v.x() == h.x1, y = v.y() == h.y1;
    if ((v.x() != h.x0 && !x) || (v.y() != h.y0 && !y)) return std::nullopt;  // not a corner
    has[y ? (x ? 2 : 3) : (x ? 1 : 0)] = true;
  }
  int missing = -1, count = 0;
  for (int k = 0; k < 4; ++k)
    if (!has[k]) missing = k, ++count;
  if (count != 1) return std::nullopt;
  h.missing = static_cast<std::uint8_t>(missing);
  return h;
}

struct Rect {
  double z, x0, y0, x1, y1;
  std::uint8_t reason;
  std::uint32_t squares;
};

// The grid squares of two uncovered halves each (GroundHalf), and each one's two task points:
// two halves of one square lacking opposite corners that are consecutive task points (how
// grids are written), or else the only two halves of their square.
std::vector<Rect> FindSquares(const World& w, const Evaluation& ev,
                              std::vector<std::array<std::uint32_t, 2>>& pairs) {
  const std::size_t n = w.points.size();
  std::vector<std::vector<Half>> block(BlockCount(n, kSumBlockSize));
  ParallelForBlocks(block.size(), [&](std::size_t b) {
    for (std::size_t t = b * kSumBlockSize, t1 = std::min(n, t + kSumBlockSize); t < t1; ++t)
      if (const std::optional<Half> h = GroundHalf(w, ev, t)) block[b].push_back(*h);
  });
  std::vector<Rect> squares;
  std::vector<Half> rest;
  auto add = [&](const Half& a, const Half& b) {
    squares.push_back({a.z, a.x0, a.y0, a.x1, a.y1, a.reason, 1});
    pairs.push_back({a.point, b.point});
  };
  auto pair = [](const Half& a, const Half& b) {
    return a.Key() == b.Key() && (a.missing + 2) % 4 == b.missing;
  };
  const Half* previous = nullptr;
  for (std::vector<Half>& halves : block) {
    for (const Half& h : halves) {
      if (previous && previous->point + 1 == h.point && pair(*previous, h)) {
        add(*previous, h);
        previous = nullptr;
        continue;
      }
      if (previous) rest.push_back(*previous);
      previous = &h;
    }
    if (previous) rest.push_back(*previous);  // a block's last half pairs only through `rest`
    previous = nullptr;
    std::vector<Half>().swap(halves);
  }
  std::sort(rest.begin(), rest.end(), [](const Half& a, const Half& b) {
    return std::tuple_cat(a.Key(), std::tie(a.point)) < std::tuple_cat(b.Key(), std::tie(b.point));
  });
  for (std::size_t i = 0; i < rest.size();) {
    std::size_t j = i;
    while (j < rest.size() && rest[j].Key() == rest[i].Key()) ++j;
    if (j - i == 2 && pair(rest[i], rest[i + 1])) add(rest[i], rest[i + 1]);
    i = j;
  }
  return squares;
}

// Joins the rectangles adjacent in one direction: sorted by `key`, each joins the one before it
// where `adjacent`, which `extend` grows. `owner[i]` becomes the index of the rectangle holding
// r[i].
template <class Key, class Adjacent, class Extend>
std::vector<Rect> Join(const std::vector<Rect>& r, std::vector<std::uint32_t>& owner,
                       const Key& key, const Adjacent& adjacent, const Extend& extend) {
  std::vector<std::pair<Rect, std::uint32_t>> sorted(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) sorted[i] = {r[i], static_cast<std::uint32_t>(i)};
  std::sort(sorted.begin(), sorted.end(), [&](const auto& a, const auto& b) {
    return std::tuple_cat(key(a.first), std::tie(a.second)) <
           std::tuple_cat(key(b.first), std::tie(b.second));
  });
  std::vector<Rect> out;
  owner.resize(r.size());
  for (const auto& [rect, i] : sorted) {
    if (!out.empty() && adjacent(out.back(), rect)) {
      extend(out.back(), rect);
      out.back().squares += rect.squares;
    } else {
      out.push_back(rect);
    }
    owner[i] = static_cast<std::uint32_t>(out.size() - 1);
  }
  return out;
}

// Rows of squares joined along x, then runs of equal rows along y; `owner[q]` becomes the
// rectangle holding square q.
std::vector<Rect> MergeSquares(const std::vector<Rect>& squares,
                               std::vector<std::uint32_t>& owner) {
  std::vector<std::uint32_t> row_of, rect_of;
  const std::vector<Rect> rows = Join(
      squares, row_of, [](const Rect& a) { return std::tie(a.z, a.reason, a.y0, a.y1, a.x0); },
      [](const Rect& a, const Rect& b) {
        return a.z == b.z && a.reason == b.reason && a.y0 == b.y0 && a.y1 == b.y1 && a.x1 == b.x0;
      },
      [](Rect& a, const Rect& b) { a.x1 = b.x1; });
  std::vector<Rect> rects = Join(
      rows, rect_of, [](const Rect& a) { return std::tie(a.z, a.reason, a.x0, a.x1, a.y0); },
      [](const Rect& a, const Rect& b) {
        return a.z == b.z && a.reason == b.reason && a.x0 == b.x0 && a.x1 == b.x1 && a.y1 == b.y0;
      },
      [](Rect& a, const Rect& b) { a.y1 = b.y1; });
  owner.resize(squares.size());
  for (std::size_t q = 0; q < squares.size(); ++q) owner[q] = rect_of[row_of[q]];
  return rects;
}

// Keeps the vertices the drawn triangles use, in first-use order.
void CompactVertices(ViewerSurface& s) {
  constexpr std::uint32_t kUnused = 0xffffffffu;
  std::vector<std::uint32_t> index(s.vertices.size() / 3, kUnused);
  std::vector<double> kept;
  for (std::uint32_t& v : s.triangles) {
    if (index[v] == kUnused) {
      index[v] = static_cast<std::uint32_t>(kept.size() / 3);
      kept.insert(kept.end(), s.vertices.begin() + 3 * v, s.vertices.begin() + 3 * v + 3);
    }
    v = index[v];
  }
  s.vertices.swap(kept);
}

}  // namespace

ViewerSurface MakeViewerSurface(const World& world, const Evaluation& ev, std::size_t budget) {
  const std::size_t n = world.points.size();
  FLASHCOV_CHECK_EQ(ev.points.k.size(), n);
  ViewerSurface s;
  std::vector<char> merged;  // per task point: drawn inside a rectangle
  std::vector<Rect> rects;
  if (n > budget) {
    std::vector<std::array<std::uint32_t, 2>> pairs;
    const std::vector<Rect> squares = FindSquares(world, ev, pairs);
    // A square joins a rectangle only where the rectangle holds two or more: a lone square
    // keeps its task points (and their values on a click).
    std::vector<std::uint32_t> owner;
    const std::vector<Rect> joined = MergeSquares(squares, owner);
    merged.assign(n, 0);
    for (std::size_t q = 0; q < squares.size(); ++q)
      if (joined[owner[q]].squares >= 2) {
        merged[pairs[q][0]] = merged[pairs[q][1]] = 1;
        s.merged_points += 2;
      }
    for (const Rect& r : joined)
      if (r.squares >= 2) rects.push_back(r);
  }
  // The task points' own triangles, in index order, then the rectangles.
  const bool keep_all = merged.empty();
  if (!keep_all) s.point.reserve(n - s.merged_points + 2 * rects.size());
  s.triangles.reserve(3 * (n - s.merged_points + 2 * rects.size()));
  if (world.points.corners.empty()) {
    s.vertices = world.vertices;
    for (std::size_t t = 0; t < n; ++t) {
      if (!keep_all && merged[t]) continue;
      const std::uint32_t* v = world.triangles.data() + 3 * t;
      s.triangles.insert(s.triangles.end(), v, v + 3);
      if (!keep_all) s.point.push_back(static_cast<std::uint32_t>(t));
    }
  } else {
    VertexIndex vi{s.vertices, {}};
    vi.index.reserve(n);
    for (std::size_t t = 0; t < n; ++t) {
      if (!keep_all && merged[t]) continue;
      for (const Vec3& c : Corners(world, t)) s.triangles.push_back(vi.Of(c));
      if (!keep_all) s.point.push_back(static_cast<std::uint32_t>(t));
    }
  }
  if (!keep_all) CompactVertices(s);
  for (const Rect& r : rects) {
    const auto base = static_cast<std::uint32_t>(s.vertices.size() / 3);
    s.vertices.insert(s.vertices.end(),
                      {r.x0, r.y0, r.z, r.x1, r.y0, r.z, r.x1, r.y1, r.z, r.x0, r.y1, r.z});
    // Counter-clockwise from above: the normal up, as the task points'.
    s.triangles.insert(s.triangles.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    s.point.insert(s.point.end(), {kMergedTriangle, kMergedTriangle});
    s.merged_reason.insert(s.merged_reason.end(), {r.reason, r.reason});
  }
  return s;
}

// ---- The model drawn while the camera moves ----

namespace {

Vec3 VertexOf(const ViewerSurface& s, std::uint32_t v) {
  return Vec3(s.vertices[3 * v], s.vertices[3 * v + 1], s.vertices[3 * v + 2]);
}

// Each vertex's cube of edge `cell` from the vertices' minimum corner, the cubes numbered in
// the order of their keys (21 bits per axis); `cubes` becomes their count.
std::vector<std::uint32_t> CubeOfVertex(const ViewerSurface& s, double cell, std::size_t& cubes) {
  const std::size_t nv = s.vertices.size() / 3;
  Vec3 lo = Vec3::Constant(kInf);
  for (std::size_t v = 0; v < nv; ++v) lo = lo.cwiseMin(VertexOf(s, static_cast<std::uint32_t>(v)));
  constexpr double kMaxCube = (1 << 21) - 1;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(nv);
  ParallelForBlocks(BlockCount(nv, kSumBlockSize), [&](std::size_t b) {
    for (std::size_t v = b * kSumBlockSize, v1 = std::min(nv, v + kSumBlockSize); v < v1; ++v) {
      std::uint64_t key = 0;
      for (int k = 0; k < 3; ++k) {
        const double c = std::floor((s.vertices[3 * v + k] - lo[k]) / cell);
        key |= static_cast<std::uint64_t>(std::clamp(c, 0.0, kMaxCube)) << (21 * k);
      }
      keyed[v] = {key, static_cast<std::uint32_t>(v)};
    }
  });
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> cube_of(nv);
  cubes = 0;
  for (std::size_t i = 0; i < nv; ++i) {
    if (i > 0 && keyed[i].first != keyed[i - 1].first) ++cubes;
    cube_of[keyed[i].second] = static_cast<std::uint32_t>(cubes);
  }
  cubes += nv > 0 ? 1 : 0;
  return cube_of;
}

// The corners that stay where they are: every vertex in a cube holding a covered triangle's
// corner (kZone), or the covered triangles' corners (kCovered), none with kNone.
std::vector<char> ExactVertices(const ViewerSurface& s, const std::vector<char>& covered,
                                MotionKeep keep, const std::vector<std::uint32_t>& cube_of,
                                std::size_t cubes) {
  const std::size_t nv = cube_of.size();
  const std::uint32_t* tri = s.triangles.data();
  std::vector<char> exact(nv, 0);
  if (keep == MotionKeep::kNone) return exact;
  std::vector<char> zone(cubes, 0);
  for (std::size_t d = 0; d < s.DrawnCount(); ++d)
    if (covered[d])
      for (int k = 0; k < 3; ++k) {
        exact[tri[3 * d + k]] = 1;
        zone[cube_of[tri[3 * d + k]]] = 1;
      }
  if (keep == MotionKeep::kZone)
    for (std::size_t v = 0; v < nv; ++v) exact[v] = zone[cube_of[v]];
  return exact;
}

// The drawn triangles whose corners have three places (`place`), the lowest drawn index of
// each set of three, in drawn order.
template <class Place>
std::vector<std::uint32_t> SpanningTriangles(const ViewerSurface& s, const Place& place) {
  struct Spanning {
    std::array<std::size_t, 3> set;  // sorted
    std::uint32_t drawn;
  };
  const std::uint32_t* tri = s.triangles.data();
  std::vector<Spanning> spanning;
  for (std::size_t d = 0; d < s.DrawnCount(); ++d) {
    std::array<std::size_t, 3> c = {place(tri[3 * d]), place(tri[3 * d + 1]),
                                    place(tri[3 * d + 2])};
    if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
    std::sort(c.begin(), c.end());
    spanning.push_back({c, static_cast<std::uint32_t>(d)});
  }
  std::sort(spanning.begin(), spanning.end(), [](const Spanning& a, const Spanning& b) {
    return std::tie(a.set, a.drawn) < std::tie(b.set, b.drawn);
  });
  spanning.erase(std::unique(spanning.begin(), spanning.end(),
                             [](const Spanning& a, const Spanning& b) { return a.set == b.set; }),
                 spanning.end());
  std::vector<std::uint32_t> order;
  order.reserve(spanning.size());
  for (const Spanning& t : spanning) order.push_back(t.drawn);
  std::sort(order.begin(), order.end());
  return order;
}

}  // namespace

ViewerMotionModel ClusterSurface(const ViewerSurface& s, const std::vector<char>& covered,
                                 MotionKeep keep, double cell) {
  FLASHCOV_CHECK(cell > 0);
  FLASHCOV_CHECK_EQ(covered.size(), s.DrawnCount());
  const std::size_t nv = s.vertices.size() / 3;
  ViewerMotionModel m;
  m.cell = cell;
  if (nv == 0) return m;
  std::size_t cubes = 0;
  const std::vector<std::uint32_t> cube_of = CubeOfVertex(s, cell, cubes);
  const std::vector<char> exact = ExactVertices(s, covered, keep, cube_of, cubes);
  // A corner's place: its own (cubes + v) where exact, else its cube's cluster, at the mean of
  // the other corners in the cube, summed in drawn order.
  const std::uint32_t* tri = s.triangles.data();
  std::vector<Vec3> sum(cubes, Vec3::Zero());
  std::vector<std::uint32_t> count(cubes, 0);
  for (std::size_t i = 0; i < 3 * s.DrawnCount(); ++i)
    if (!exact[tri[i]]) {
      sum[cube_of[tri[i]]] += VertexOf(s, tri[i]);
      ++count[cube_of[tri[i]]];
    }
  const std::vector<std::uint32_t> order = SpanningTriangles(
      s, [&](std::uint32_t v) { return exact[v] ? cubes + v : std::size_t{cube_of[v]}; });
  // The triangles in drawn order, their corners in the drawn triangle's order, and the places
  // they use in first-use order.
  constexpr std::uint32_t kUnused = 0xffffffffu;
  std::vector<std::uint32_t> cluster_index(cubes, kUnused), own_index(nv, kUnused);
  m.source.reserve(order.size());
  m.triangles.reserve(3 * order.size());
  for (const std::uint32_t d : order) {
    m.source.push_back(d);
    m.kept += exact[tri[3 * d]] && exact[tri[3 * d + 1]] && exact[tri[3 * d + 2]] ? 1 : 0;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tri[3 * d + k], c = cube_of[v];
      std::uint32_t& index = exact[v] ? own_index[v] : cluster_index[c];
      if (index == kUnused) {
        index = static_cast<std::uint32_t>(m.vertices.size() / 3);
        const Vec3 p = exact[v] ? VertexOf(s, v) : Vec3(sum[c] / static_cast<double>(count[c]));
        m.vertices.insert(m.vertices.end(), {p.x(), p.y(), p.z()});
      }
      m.triangles.push_back(index);
    }
  }
  return m;
}

std::vector<char> DrawnCovered(const ViewerSurface& s, const Evaluation& ev) {
  const std::size_t drawn = s.DrawnCount(), own = drawn - s.merged_reason.size();
  std::vector<char> covered(drawn, 0);
  for (std::size_t d = 0; d < own; ++d)
    covered[d] = ev.points.k[s.point.empty() ? d : s.point[d]] > 0;
  return covered;
}

ViewerMotionModel MakeMotionModel(const ViewerSurface& s, const std::vector<char>& covered,
                                  std::size_t budget) {
  if (s.DrawnCount() <= budget) return {};
  double area = 0;
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  for (std::size_t d = 0; d < s.DrawnCount(); ++d) {
    std::array<Vec3, 3> c;
    for (int k = 0; k < 3; ++k) {
      c[k] = VertexOf(s, s.triangles[3 * d + k]);
      lo = lo.cwiseMin(c[k]), hi = hi.cwiseMax(c[k]);
    }
    area += 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
  }
  const auto n_covered = static_cast<std::size_t>(std::count(covered.begin(), covered.end(), 1));
  const double extent = (hi - lo).maxCoeff();
  const double room = static_cast<double>(budget > n_covered ? budget - n_covered : 1);
  double h0 = std::sqrt(2 * area / room);
  if (!(h0 > 0)) h0 = extent > 0 ? extent / std::sqrt(room) : 1;
  for (const MotionKeep keep : {MotionKeep::kZone, MotionKeep::kCovered, MotionKeep::kNone}) {
    if (keep != MotionKeep::kNone && 2 * n_covered > budget) continue;
    auto at = [&](double cell) { return ClusterSurface(s, covered, keep, cell); };
    ViewerMotionModel m = at(h0);
    if (m.Count() <= budget) {
      // Finer cubes while they fit (h0 overestimates where large triangles hold the area).
      for (ViewerMotionModel finer = at(m.cell / 1.25); finer.Count() <= budget;
           finer = at(m.cell / 1.25))
        m = std::move(finer);
    } else {
      while (m.Count() > budget && (m.cell <= extent || keep == MotionKeep::kNone)) {
        FLASHCOV_CHECK(m.cell <= 4 * extent + 1);  // one cube holds every corner before this
        m = at(m.cell * 1.25);
      }
      if (m.Count() > budget) continue;
    }
    // A model of no triangle would draw nothing while the view moves: none then.
    return m.Count() > 0 ? m : ViewerMotionModel{};
  }
  return {};  // not reached: kNone ends in the loop
}

namespace {

// ---- viewer_data.js ----

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

// `bytes` as base64.
std::string Base64(const void* data, std::size_t bytes) {
  const auto* in = static_cast<const unsigned char*>(data);
  std::string out(4 * ((bytes + 2) / 3), '=');
  char* o = out.data();
  std::size_t i = 0;
  for (; i + 3 <= bytes; i += 3, o += 4) {
    const std::uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    o[0] = kBase64[v >> 18], o[1] = kBase64[(v >> 12) & 63], o[2] = kBase64[(v >> 6) & 63];
    o[3] = kBase64[v & 63];
  }
  if (i < bytes) {  // the last 1 or 2 bytes
    const std::uint32_t v = (in[i] << 16) | (i + 1 < bytes ? in[i + 1] << 8 : 0);
    o[0] = kBase64[v >> 18], o[1] = kBase64[(v >> 12) & 63];
    if (i + 1 < bytes) o[2] = kBase64[(v >> 6) & 63];
  }
  return out;
}

// A typed array as {"bytes": its size, "chunks": [...]}: pieces of kDeflatePiece bytes, each
// deflated on its own (zlib format, level 1: the page inflates them with the browser's
// DecompressionStream) on all threads, then base64.
constexpr std::size_t kDeflatePiece = std::size_t{4} << 20;
void PutBytes(const OutputSet::Sink& sink, std::string_view name, const void* data,
              std::size_t bytes, bool last) {
  const auto* in = static_cast<const Bytef*>(data);
  std::vector<std::string> pieces(BlockCount(bytes, kDeflatePiece));
  ParallelForBlocks(pieces.size(), [&](std::size_t b) {
    const std::size_t at = b * kDeflatePiece, size = std::min(bytes - at, kDeflatePiece);
    std::string z(compressBound(static_cast<uLong>(size)), '\0');
    uLongf z_size = static_cast<uLongf>(z.size());
    const int rc = compress2(reinterpret_cast<Bytef*>(z.data()), &z_size, in + at,
                             static_cast<uLong>(size), 1);
    FLASHCOV_CHECK_EQ(rc, Z_OK);
    pieces[b] = Base64(z.data(), z_size);
  });
  sink("\"");
  sink(name);
  sink("\":{\"bytes\":" + std::to_string(bytes) + ",\"chunks\":[");
  for (std::size_t b = 0; b < pieces.size(); ++b) {
    sink(b ? ",\"" : "\"");
    sink(pieces[b]);
    sink("\"");
    std::string().swap(pieces[b]);
  }
  sink(last ? "]}\n" : "]},\n");
}

template <class T>
void PutArray(const OutputSet::Sink& sink, std::string_view name, const T* data, std::size_t n,
              bool last = false) {
  PutBytes(sink, name, data, n * sizeof(T), last);
}

void RgbArray(JsonWriter& w, const Rgb& c) {
  w.BeginArray();
  for (const std::uint8_t v : c) w.Int(v);
  w.EndArray();
}

// The page's colours: the palettes of engine/base/palette.h and the ramps of heatmap.png,
// 256 steps over the covered points' range.
void WriteColours(JsonWriter& w, std::size_t sensors) {
  constexpr int kSteps = 256;
  w.Key("colours").BeginObject();
  w.Key("overview_ramp").BeginArray();
  for (int i = 0; i < kSteps; ++i) RgbArray(w, OverviewRampColour(i, 0, kSteps - 1));
  w.EndArray();
  w.Key("coverage_ramp").BeginArray();
  for (int i = 0; i < kSteps; ++i) RgbArray(w, CoverageFieldColour(i, 0, kSteps - 1));
  w.EndArray();
  w.Key("k").BeginArray();
  for (int k = 0; k <= 8; ++k) RgbArray(w, KColour(k));
  w.EndArray();
  w.Key("reason").BeginArray();
  for (const Rgb& c : kReasonPalette) RgbArray(w, c);
  w.EndArray();
  w.Key("muted_reason").BeginArray();
  for (const Rgb& c : kMutedReasonPalette) RgbArray(w, c);
  w.EndArray();
  w.Key("sensor").BeginArray();
  for (std::size_t i = 0; i < sensors; ++i) RgbArray(w, SensorColour(i));
  w.EndArray();
  w.Key("uncovered");
  RgbArray(w, kNoSensorColour);
  w.EndObject();
}

// D_E's wireframe in the sensor frame: SensingRegionMesh's parallels and meridians (its
// vertices: the far pole, rings × segments, the near pole), as pairs of vertex indices.
constexpr int kWireRings = 12, kWireSegments = 24;
std::vector<std::uint32_t> WireEdges() {
  std::vector<std::uint32_t> e;
  auto ring = [](int j, int k) {
    return static_cast<std::uint32_t>(1 + (j - 1) * kWireSegments + (k % kWireSegments));
  };
  const auto bottom = static_cast<std::uint32_t>(1 + (kWireRings - 1) * kWireSegments);
  for (int k = 0; k < kWireSegments; ++k) {
    e.insert(e.end(), {0u, ring(1, k)});
    for (int j = 1; j < kWireRings; ++j) {
      e.insert(e.end(), {ring(j, k), ring(j, k + 1)});
      if (j + 1 < kWireRings) e.insert(e.end(), {ring(j, k), ring(j + 1, k)});
    }
    e.insert(e.end(), {ring(kWireRings - 1, k), bottom});
  }
  return e;
}

}  // namespace

void ViewerDataJs(const ViewerRequest& q, const OutputSet::Sink& sink) {
  const World& world = q.world;
  const Evaluation& ev = q.evaluation;
  const PointResults& pr = ev.points;
  const std::size_t n = world.points.size();
  const ViewerSurface s = MakeViewerSurface(world, ev, q.budget);
  const std::size_t drawn = s.DrawnCount();
  const ViewerMotionModel moving = MakeMotionModel(s, DrawnCovered(s, ev), q.moving_budget);

  // Covered points' coverage range: the ramps' ends (heatmap.png's overview and coverage.ply).
  double lo = kInf, hi = -kInf;
  for (std::size_t t = 0; t < n; ++t)
    if (pr.k[t] > 0) lo = std::min(lo, pr.coverage[t]), hi = std::max(hi, pr.coverage[t]);

  JsonWriter w(0);
  w.BeginObject();
  w.Key("title").String(q.title);
  w.Key("task_points").Int(static_cast<long long>(n));
  w.Key("triangles_drawn").Int(static_cast<long long>(drawn));
  w.Key("triangle_budget").Int(static_cast<long long>(q.budget));
  w.Key("merged_points").Int(static_cast<long long>(s.merged_points));
  w.Key("merged_triangles").Int(static_cast<long long>(s.merged_reason.size()));
  w.Key("moving_budget").Int(static_cast<long long>(q.moving_budget));
  w.Key("triangles_moving").Int(static_cast<long long>(moving.Count()));
  w.Key("moving_cell").Number(moving.cell);
  w.Key("moving_kept").Int(static_cast<long long>(moving.kept));
  w.Key("origin").NumberArray(world.origin.data(), 3);
  w.Key("bounds_min").NumberArray(world.bounds_min.data(), 3);
  w.Key("bounds_max").NumberArray(world.bounds_max.data(), 3);
  w.Key("covered_range").BeginArray();
  if (lo <= hi) w.Number(lo).Number(hi);
  w.EndArray();
  w.Key("reasons").BeginArray();
  for (int r = 0; r < kReasonCount; ++r) w.String(ReasonName(static_cast<Reason>(r)));
  w.EndArray();
  WriteColours(w, q.sensors.size());
  // Sensors: local position, R (world from sensor, row-major), D_E's wireframe vertices.
  std::vector<float> wire;
  const std::vector<std::uint32_t> edges = WireEdges();
  std::vector<std::optional<TriangleMesh>> model_mesh(q.scene.models.size());
  w.Key("sensors").BeginArray();
  for (std::size_t i = 0; i < q.sensors.size(); ++i) {
    const SensorSpec& spec = q.sensors[i];
    std::optional<TriangleMesh>& m = model_mesh[spec.model_index];
    if (!m)
      m = SensingRegionMesh(q.scene.geometry[spec.model_index].region, kWireRings, kWireSegments);
    const Mat3 r = RotationFromEuler<double>(spec.pose.euler);
    const Vec3 p = world.ToLocal(spec.pose.position);
    w.BeginObject();
    w.Key("model").String(spec.model);
    w.Key("position").NumberArray(p.data(), 3);
    const double rm[9] = {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1),
                          r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
    w.Key("rotation").NumberArray(rm, 9);
    w.Key("wire_first").Int(static_cast<long long>(wire.size() / 3));
    for (const std::uint32_t v : edges) {
      const Vec3 x = r * m->vertices[v] + p;
      wire.insert(wire.end(), {static_cast<float>(x.x()), static_cast<float>(x.y()),
                               static_cast<float>(x.z())});
    }
    w.Key("wire_count").Int(static_cast<long long>(edges.size()));
    w.EndObject();
  }
  w.EndArray();
  w.Key("report").Raw(q.report_json);
  w.EndObject();

  sink(
      "// flashcov viewer data (apps/README.md, \"viewer.html\"): read by viewer.html beside "
      "it.\nwindow.flashcovViewerData = {\"meta\":");
  sink(w.str());
  sink(",\n\"arrays\":{\n");
  PutArray(sink, "vertices", s.vertices.data(), s.vertices.size());
  PutArray(sink, "triangles", s.triangles.data(), s.triangles.size());
  PutArray(sink, "wire", wire.data(), wire.size());
  if (moving.Count() > 0) {
    PutArray(sink, "moving_vertices", moving.vertices.data(), moving.vertices.size());
    PutArray(sink, "moving_triangles", moving.triangles.data(), moving.triangles.size());
    PutArray(sink, "moving_source", moving.source.data(), moving.source.size());
  }
  if (s.point.empty()) {
    PutArray(sink, "coverage", pr.coverage.data(), n);
    PutArray(sink, "cell", pr.cell.data(), n);
    PutArray(sink, "k", pr.k.data(), n);
    PutArray(sink, "reason", pr.reason.data(), n, /*last=*/true);
  } else {
    // Per drawn triangle: its task point's values, a rectangle's k = 0 and reason.
    std::vector<double> coverage(drawn, 0.0);
    std::vector<std::uint16_t> cell(drawn, 0), k(drawn, 0);
    std::vector<std::uint8_t> reason(drawn, 0);
    const std::size_t own = drawn - s.merged_reason.size();
    for (std::size_t d = 0; d < own; ++d) {
      const std::uint32_t t = s.point[d];
      coverage[d] = pr.coverage[t], cell[d] = pr.cell[t], k[d] = pr.k[t];
      reason[d] = pr.reason[t];
    }
    for (std::size_t d = own; d < drawn; ++d) reason[d] = s.merged_reason[d - own];
    PutArray(sink, "point", s.point.data(), drawn);
    PutArray(sink, "coverage", coverage.data(), drawn);
    PutArray(sink, "cell", cell.data(), drawn);
    PutArray(sink, "k", k.data(), drawn);
    PutArray(sink, "reason", reason.data(), drawn, /*last=*/true);
  }
  sink("}};\n");
}

std::string ViewerDataJs(const ViewerRequest& request) {
  std::string all;
  ViewerDataJs(request, [&](std::string_view chunk) { all += chunk; });
  return all;
}

fs::path FindViewerPage() {
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("FLASHCOV_VIEWER_DIR")) {
    dirs.emplace_back(env);  // alone: a test's way to a flashcov built without node
  } else {
    dirs = ShareFolders("viewer");
#ifdef FLASHCOV_BUILD_VIEWER_DIR
    dirs.emplace_back(FLASHCOV_BUILD_VIEWER_DIR);
#endif
#ifdef FLASHCOV_INSTALL_VIEWER_DIR
    dirs.emplace_back(FLASHCOV_INSTALL_VIEWER_DIR);
#endif
  }
  for (const fs::path& dir : dirs) {
    std::error_code ec;
    const fs::path page = dir / "viewer.html";
    if (fs::is_regular_file(page, ec)) return page;
  }
  return {};
}

std::string ReadViewerPage(const fs::path& page) {
  std::ifstream in(page, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) throw InputError(page.string(), "", "cannot read the viewer's page");
  if (bytes.empty()) throw InputError(page.string(), "", "the viewer's page is empty");
  return bytes;
}

}  // namespace flashcov
