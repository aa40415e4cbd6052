#include "engine/world/task_points.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>

#include "engine/base/buffer.h"
#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "sensors/error.h"

namespace flashcov {

namespace {

constexpr double kMaxCoordinate = 1e7;                 // m from the scene origin (engine/README.md)
constexpr std::uint64_t kMaxTaskPoints = 400'000'000;  // guard for max_edge explosions
// Levels of the max_edge subdivision: 4^32 leaves of one triangle are far beyond any guard, so
// a recursion this deep means an edge that stopped halving (max_edge below the precision of
// the coordinates); it stops there.
constexpr int kMaxSubdivisionDepth = 32;
// What one task point costs with max_edge: its TaskPoints arrays (centroid, normal, area:
// 7 doubles; triangle, order; 9 corner doubles; φ index), SpatialOrder's key, and one
// evaluation's PointResults (coverage, cell, k, Δ, reason, covered_begin). Per (point, sensor)
// pair, a byte for the optimizer's visibility cache (12 bytes a CachedPair, kept only for the
// pairs a block's culling keeps: far fewer than one in twelve at city scale).
constexpr double kBytesPerSplitPoint =
    7 * sizeof(double) + 2 * sizeof(std::uint32_t) + 9 * sizeof(double) + sizeof(std::uint16_t) +
    sizeof(std::uint64_t) + sizeof(double) + 2 * sizeof(std::uint16_t) + sizeof(float) +
    sizeof(std::uint8_t) + sizeof(std::uint32_t);
constexpr double kBytesPerPair = sizeof(std::uint8_t);

double LongestEdge(const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
}

// Vertices, triangles or points per task of BuildWorld's and SpatialOrder's parallel passes.
constexpr std::size_t kChunk = 1 << 14;

std::string Num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// sensors/README.md, "Degenerate triangles", read against the rounding of the input: the
// coordinates were rounded to double when parsed (relative error 2^-53 of the largest
// coordinate M), so an edge cross product below 4 ε M (|e1| + |e2|) cannot be told from zero.
// A triangle collinear in the file's decimals at 447 km (Delft) has |e1 × e2| ≈ 3e-14 m² from
// that rounding alone; it is degenerate, like the exactly-zero ones.
// The cross product's norm and the rounding bound it is compared with.
std::pair<double, double> AreaTest(const Vec3& a, const Vec3& b, const Vec3& c) {
  constexpr double kDoubleEpsilon = 0x1p-52;
  const Vec3 e1 = b - a, e2 = c - a;
  const double m =
      std::max({a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff(), c.cwiseAbs().maxCoeff()});
  return {e1.cross(e2).norm(), 4 * kDoubleEpsilon * m * (e1.norm() + e2.norm())};
}

bool ZeroAreaInDouble(const Vec3& a, const Vec3& b, const Vec3& c) {
  const auto [cross, bound] = AreaTest(a, b, c);
  return !(cross > bound);
}

// Whether the area test overflows (coordinates near 1e154 or beyond): its answer then says
// nothing of the triangle, whose vertices are too far out in any case.
bool AreaTestOverflows(const Vec3& a, const Vec3& b, const Vec3& c) {
  const auto [cross, bound] = AreaTest(a, b, c);
  return !std::isfinite(cross) || !std::isfinite(bound);
}

}  // namespace

namespace {

void Subdivide(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge, int depth,
               std::vector<double>& leaves) {
  if (max_edge <= 0 || LongestEdge(a, b, c) <= max_edge || depth == kMaxSubdivisionDepth) {
    for (const Vec3* v : {&a, &b, &c}) leaves.insert(leaves.end(), v->data(), v->data() + 3);
    return;
  }
  const Vec3 m01 = (a + b) / 2, m12 = (b + c) / 2, m20 = (c + a) / 2;
  Subdivide(a, m01, m20, max_edge, depth + 1, leaves);
  Subdivide(m01, b, m12, max_edge, depth + 1, leaves);
  Subdivide(m20, m12, c, max_edge, depth + 1, leaves);
  Subdivide(m01, m12, m20, max_edge, depth + 1, leaves);
}

std::uint64_t LeafCount(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge, int depth) {
  if (max_edge <= 0 || LongestEdge(a, b, c) <= max_edge) return 1;
  if (depth == kMaxSubdivisionDepth) return kSubdivisionRunaway;
  // Every child has half its parent's edges, so all four need the same depth only for similar
  // triangles; count exactly, stopping early once beyond the guard.
  const Vec3 m01 = (a + b) / 2, m12 = (b + c) / 2, m20 = (c + a) / 2;
  std::uint64_t n = 0;
  for (const std::uint64_t child :
       {LeafCount(a, m01, m20, max_edge, depth + 1), LeafCount(m01, b, m12, max_edge, depth + 1),
        LeafCount(m20, m12, c, max_edge, depth + 1),
        LeafCount(m01, m12, m20, max_edge, depth + 1)}) {
    if (child == kSubdivisionRunaway) return kSubdivisionRunaway;
    n += child;
    if (n > kMaxTaskPoints) return n;
  }
  return n;
}

}  // namespace

void SubdivideTriangle(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge,
                       std::vector<double>& leaves) {
  Subdivide(a, b, c, max_edge, 0, leaves);
}

std::uint64_t SubdivisionLeafCount(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge) {
  return LeafCount(a, b, c, max_edge, 0);
}

double SubdivisionLeafEstimate(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge) {
  const double longest = LongestEdge(a, b, c);
  if (max_edge <= 0 || !(longest > max_edge)) return 1;
  // The midpoint split halves every edge: depth d = ceil(log2(L / max_edge)), 4^d leaves.
  const double depth = std::ceil(std::log2(longest / max_edge));
  return std::exp2(2 * depth);
}

namespace {

// Refuses, naming scene.max_edge, task points beyond kMaxTaskPoints or the memory budget. A
// part of the world (`share` < 1, BuildWorldPart) holds `share` of the points, and sorts the
// whole world's keys: kBytesPerPartSortPoint for each of them.
constexpr double kBytesPerPartSortPoint = sizeof(std::uint64_t) + 2 * sizeof(std::uint32_t);
void RequireTaskPoints(const Scene& scene, double points, const char* qualifier,
                       double share = 1.0) {
  const std::string what =
      "max_edge " + Num(scene.max_edge) + " m makes " + qualifier + Num(points) + " task points";
  if (points > static_cast<double>(kMaxTaskPoints))
    throw InputError(scene.FileName(), "scene.max_edge",
                     what + ", more than " + std::to_string(kMaxTaskPoints));
  const double sensors = static_cast<double>(scene.sensors.size());
  const double per_point = share * (kBytesPerSplitPoint + sensors * kBytesPerPair) +
                           (share < 1.0 ? kBytesPerPartSortPoint : 0.0);
  RequireMemory(scene.FileName(), "scene.max_edge", what, points * per_point);
}

// The task points of the max_edge subdivision of w's kept triangles, refused (InputError on
// scene.max_edge) below the coordinates' precision, beyond kMaxTaskPoints or beyond memory:
// first from the estimate, before any recursion, then from the exact count.
// `corner(t, k)`: corner k of triangle t of n_triangles (local); `counts`, when given, receives
// each triangle's leaves.
template <class Corner>
std::size_t SplitPointCountOf(const Scene& scene, double max_abs_coord, std::size_t n_triangles,
                              const Corner& corner, std::vector<std::uint32_t>* counts,
                              double share = 1.0) {
  // Halving an edge between coordinates of magnitude R rounds its midpoints by ε R: an edge
  // no longer than a few ε R may stop halving.
  const double precision = 4 * 0x1p-52 * max_abs_coord;
  if (scene.max_edge < precision)
    throw InputError(scene.FileName(), "scene.max_edge",
                     "max_edge " + Num(scene.max_edge) +
                         " m is below the coordinates' precision (" + Num(precision) + " m at " +
                         Num(max_abs_coord) + " m from the origin)");
  double estimate = 0;
  for (std::size_t t = 0; t < n_triangles; ++t)
    estimate += SubdivisionLeafEstimate(corner(t, 0), corner(t, 1), corner(t, 2), scene.max_edge);
  RequireTaskPoints(scene, estimate, "", share);
  // The exact count can differ where L / max_edge is a power of 2 within rounding.
  std::uint64_t total = 0;
  if (counts) counts->resize(n_triangles);
  for (std::size_t t = 0; t < n_triangles; ++t) {
    const std::uint64_t n =
        SubdivisionLeafCount(corner(t, 0), corner(t, 1), corner(t, 2), scene.max_edge);
    if (n == kSubdivisionRunaway)
      throw InputError(scene.FileName(), "scene.max_edge",
                       "max_edge " + Num(scene.max_edge) +
                           " m is below the coordinates' precision (an edge stops halving)");
    total += n;
    if (total > kMaxTaskPoints)
      RequireTaskPoints(scene, static_cast<double>(total), "more than ", share);
    if (counts) (*counts)[t] = static_cast<std::uint32_t>(n);
  }
  RequireTaskPoints(scene, static_cast<double>(total), "", share);
  return static_cast<std::size_t>(total);
}

std::size_t SplitPointCount(const Scene& scene, const World& w) {
  auto corner = [&](std::size_t t, int k) { return w.LocalVertex(w.triangles[3 * t + k]); };
  return SplitPointCountOf(scene, w.max_abs_coord, w.TriangleCount(), corner, nullptr);
}

// What BuildWorld's steps share: the scene and its mesh names, the world being built, the
// file coordinates and triangles of all meshes (one array each), and which triangles are kept.
struct WorldBuild {
  const Scene& scene;
  const std::vector<std::string>& names;
  World& w;
  std::vector<double> pos;
  std::vector<std::uint32_t> tris;
  std::vector<std::uint8_t> surface;             // per triangle of tris; empty: no classes
  std::vector<std::size_t> mesh_first_triangle;  // to name the mesh and its triangle in errors
  std::vector<char> keep;
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);  // the kept triangles' box
  std::size_t kept = 0;

  WorldBuild(const Scene& s, const std::vector<std::string>& n, World& world)
      : scene(s), names(n), w(world) {}
};

// 1. File coordinates in double: scale, then up_axis (engine/README.md: (x, y, z) → (x, −z, y)).
// One mesh is used in place (a 10 M-triangle city is not copied); several are concatenated.
void GatherMeshes(WorldBuild& b, std::vector<RawMesh>& meshes) {
  if (meshes.size() == 1) {
    b.pos = std::move(meshes[0].positions);
    b.tris = std::move(meshes[0].triangles);
    b.mesh_first_triangle.push_back(0);
  } else {
    std::size_t total_vertices = 0, total_indices = 0;
    for (const RawMesh& m : meshes)
      total_vertices += m.VertexCount(), total_indices += m.triangles.size();
    if (total_vertices > 0xFFFFFFF0ull)
      throw InputError(b.names.empty() ? b.scene.FileName() : b.names[0], "",
                       "too many vertices (more than 2^32)");
    ReserveLarge(b.pos, 3 * total_vertices);
    ReserveLarge(b.tris, total_indices);
    for (RawMesh& m : meshes) {
      const auto base = static_cast<std::uint32_t>(b.pos.size() / 3);
      b.mesh_first_triangle.push_back(b.tris.size() / 3);
      b.pos.insert(b.pos.end(), m.positions.begin(), m.positions.end());
      for (std::uint32_t idx : m.triangles) b.tris.push_back(base + idx);
      RawMesh().positions.swap(m.positions);
      RawMesh().triangles.swap(m.triangles);
    }
  }
}

// The meshes' surface classes as one array beside tris (empty when no mesh has any: nothing to
// carry for a classless city), and the readers' warnings after their file's name.
void GatherSurfaces(WorldBuild& b, std::vector<RawMesh>& meshes) {
  for (std::size_t mi = 0; mi < meshes.size(); ++mi)
    for (const std::string& warning : meshes[mi].warnings)
      b.w.warnings.push_back((mi < b.names.size() ? b.names[mi] + ": " : "") + warning);
  if (std::all_of(meshes.begin(), meshes.end(), [](const RawMesh& m) { return m.surface.empty(); }))
    return;
  for (RawMesh& m : meshes) {
    if (m.surface.empty()) {
      b.surface.insert(b.surface.end(), m.TriangleCount(),
                       static_cast<std::uint8_t>(Surface::kOther));
    } else {
      FLASHCOV_CHECK_EQ(m.surface.size(), m.TriangleCount());
      b.surface.insert(b.surface.end(), m.surface.begin(), m.surface.end());
    }
    std::vector<std::uint8_t>().swap(m.surface);
  }
}

// The passes over every vertex or triangle below run in chunks on all threads; what they
// reduce (counts, min, max, the first offending triangle) is the same in any order.
void ScaleAndOrient(WorldBuild& b) {
  const Scene& scene = b.scene;
  std::vector<double>& pos = b.pos;
  const std::size_t n_vertices = pos.size() / 3;
  ParallelForBlocks(BlockCount(n_vertices, kChunk), [&](std::size_t blk) {
    for (std::size_t i = blk * kChunk, i1 = std::min(n_vertices, i + kChunk); i < i1; ++i) {
      const std::size_t v = 3 * i;
      double x = pos[v] * scene.scale, y = pos[v + 1] * scene.scale, z = pos[v + 2] * scene.scale;
      if (scene.up_axis == UpAxis::kY) {
        const double y_up = y;
        y = -z;
        z = y_up;
      }
      // A coordinate finite in the file that the scale overflows lies beyond kMaxCoordinate
      // (an error below), not at infinity (a skipped, degenerate triangle).
      for (const int k : {0, 1, 2})
        if (std::isfinite(pos[v + k])) {
          double& out = k == 0 ? x : k == 1 ? y : z;
          if (!std::isfinite(out)) out = std::copysign(std::numeric_limits<double>::max(), out);
        }
      pos[v] = x, pos[v + 1] = y, pos[v + 2] = z;
    }
  });
  b.w.input_triangles = b.tris.size() / 3;
}

// The mesh that triangle t (an index into all meshes' triangles) comes from.
std::size_t MeshOf(const WorldBuild& b, std::size_t t) {
  std::size_t mi = 0;
  while (mi + 1 < b.mesh_first_triangle.size() && b.mesh_first_triangle[mi + 1] <= t) ++mi;
  return mi;
}

// Per chunk of triangles: the triangles skipped, the box of the kept ones' vertices, and the
// first kept triangle with a vertex too far out (the error names the first in the file).
constexpr std::size_t kNone = ~std::size_t{0};
struct TriangleChunk {
  std::size_t skipped = 0;
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  std::size_t too_far = kNone;  // triangle
  int too_far_vertex = 0;       // its first vertex beyond kMaxCoordinate (0, 1, 2)
};

// 2. Degenerate triangles: a non-finite coordinate or zero area in double (engine/README.md).
std::vector<TriangleChunk> ClassifyTriangles(WorldBuild& build) {
  const std::vector<double>& pos = build.pos;
  const std::vector<std::uint32_t>& tris = build.tris;
  std::vector<char>& keep = build.keep;
  const std::size_t input_triangles = build.w.input_triangles;
  auto vertex = [&](std::uint32_t i) { return Vec3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]); };
  ReserveLarge(keep, input_triangles);
  keep.resize(input_triangles);
  std::vector<TriangleChunk> chunks(BlockCount(input_triangles, kChunk));
  ParallelForBlocks(chunks.size(), [&](std::size_t blk) {
    TriangleChunk& ch = chunks[blk];
    for (std::size_t t = blk * kChunk, t1 = std::min(input_triangles, t + kChunk); t < t1; ++t) {
      const Vec3 a = vertex(tris[3 * t]), b = vertex(tris[3 * t + 1]), c = vertex(tris[3 * t + 2]);
      const bool finite = a.allFinite() && b.allFinite() && c.allFinite();
      keep[t] = finite && !ZeroAreaInDouble(a, b, c);
      // A finite vertex so far out that the area test overflows (1e300) is too far, not
      // degenerate.
      if (!keep[t] && !(finite && AreaTestOverflows(a, b, c))) {
        ++ch.skipped;
        continue;
      }
      const Vec3* corners[3] = {&a, &b, &c};
      for (int k = 0; k < 3; ++k) {
        if (corners[k]->cwiseAbs().maxCoeff() > kMaxCoordinate) {
          ch.too_far = t, ch.too_far_vertex = k;
          return;  // the rest of the chunk does not matter
        }
        ch.lo = ch.lo.cwiseMin(*corners[k]);
        ch.hi = ch.hi.cwiseMax(*corners[k]);
      }
    }
  });
  return chunks;
}

// The chunks' counts and boxes in chunk order; the far-vertex check (the first triangle in the
// file with a vertex beyond kMaxCoordinate is refused); no usable triangle is an error.
void ReduceTriangleChunks(WorldBuild& b, const std::vector<TriangleChunk>& chunks) {
  World& w = b.w;
  for (const TriangleChunk& ch : chunks) {
    if (ch.too_far != kNone) {
      const std::size_t t = ch.too_far, mi = MeshOf(b, t);
      const std::uint32_t i = b.tris[3 * t + static_cast<std::size_t>(ch.too_far_vertex)];
      const Vec3 v(b.pos[3 * i], b.pos[3 * i + 1], b.pos[3 * i + 2]);
      throw InputError(b.names[mi], "triangle " + std::to_string(t - b.mesh_first_triangle[mi]),
                       "coordinate (" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) +
                           ") lies more than 1e7 m from the origin (check scene.scale)");
    }
    w.skipped_triangles += ch.skipped;
    b.lo = b.lo.cwiseMin(ch.lo);
    b.hi = b.hi.cwiseMax(ch.hi);
  }
  b.kept = w.input_triangles - w.skipped_triangles;
  if (b.kept == 0)
    throw InputError(b.names.empty() ? b.scene.FileName() : b.names[0], "scene.mesh",
                     "the mesh has no usable triangles (all " + std::to_string(w.input_triangles) +
                         " are degenerate)");
  if (w.skipped_triangles > 0)
    w.warnings.push_back("skipped " + std::to_string(w.skipped_triangles) +
                         " degenerate triangle(s) (zero area or non-finite vertex)");
}

void SkipDegenerateTriangles(WorldBuild& b) {
  std::vector<TriangleChunk> chunks = ClassifyTriangles(b);
  ReduceTriangleChunks(b, chunks);
}

// 3. Origin: the bounding box centre (auto) or the scene's; local = file − origin (double).
void SetOrigin(WorldBuild& b) {
  World& w = b.w;
  w.origin = b.scene.origin ? *b.scene.origin : Vec3((b.lo + b.hi) / 2);
  if ((b.lo - w.origin).cwiseAbs().maxCoeff() > kMaxCoordinate ||
      (b.hi - w.origin).cwiseAbs().maxCoeff() > kMaxCoordinate)
    throw InputError(b.scene.FileName(), "scene.origin",
                     "the mesh lies more than 1e7 m from the scene origin");
  w.bounds_min = b.lo - w.origin;
  w.bounds_max = b.hi - w.origin;
}

// 4. Compact the vertices used by kept triangles, in first-use order.
void CompactVertices(WorldBuild& b) {
  World& w = b.w;
  const std::vector<double>& pos = b.pos;
  const std::vector<std::uint32_t>& tris = b.tris;
  const std::vector<char>& keep = b.keep;
  std::vector<std::uint32_t> remap;
  ReserveLarge(remap, pos.size() / 3);
  remap.assign(pos.size() / 3, 0xFFFFFFFFu);
  ReserveLarge(w.triangles, 3 * b.kept);
  w.triangles.resize(3 * b.kept);
  ReserveLarge(w.vertices, pos.size());
  std::size_t out = 0;
  if (!b.surface.empty()) w.surface.reserve(b.kept);
  for (std::size_t t = 0; t < w.input_triangles; ++t) {
    if (!keep[t]) {
      w.skipped_input.push_back(t);
      continue;
    }
    if (!b.surface.empty()) w.surface.push_back(b.surface[t]);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tris[3 * t + k];
      if (remap[v] == 0xFFFFFFFFu) {
        remap[v] = static_cast<std::uint32_t>(w.vertices.size() / 3);
        for (int d = 0; d < 3; ++d) w.vertices.push_back(pos[3 * v + d] - w.origin[d]);
      }
      w.triangles[out++] = remap[v];
    }
  }
  std::vector<double>().swap(b.pos);
  std::vector<std::uint32_t>().swap(b.tris);
  std::vector<std::uint32_t>().swap(remap);
  std::vector<char>().swap(b.keep);
  std::vector<std::uint8_t>().swap(b.surface);
}

// The float copy of the vertices (Embree's) and the largest local coordinate.
void MakeFloatVertices(World& w) {
  w.vertices_f.resize(w.vertices.size() + 1);  // written whole below (no zero-fill first)
  std::vector<double> chunk_max(BlockCount(w.vertices.size(), kChunk), 0.0);
  ParallelForBlocks(chunk_max.size(), [&](std::size_t blk) {
    double m = 0;
    for (std::size_t i = blk * kChunk, i1 = std::min(w.vertices.size(), i + kChunk); i < i1; ++i) {
      w.vertices_f[i] = static_cast<float>(w.vertices[i]);
      m = std::max(m, std::abs(w.vertices[i]));
    }
    chunk_max[blk] = m;
  });
  for (const double m : chunk_max) w.max_abs_coord = std::max(w.max_abs_coord, m);
  w.vertices_f.back() = 0.0f;  // Embree reads 16 bytes at the last vertex
}

// The task point arrays for n_points (not zero-filled where every point is written), the φ
// values of the relevance boxes.
void AllocateTaskPoints(const Scene& scene, bool split, std::size_t n_points, TaskPoints& tp) {
  for (auto* v : {&tp.cx, &tp.cy, &tp.cz, &tp.nx, &tp.ny, &tp.nz, &tp.area}) {
    ReserveLarge(*v, n_points);
    v->resize(n_points);
  }
  FLASHCOV_CHECK_LT(scene.relevance.size(), std::size_t{0xFFFF});  // the scene parser's limit
  tp.phi_values.assign(1, 1.0);
  for (const RelevanceBox& r : scene.relevance) tp.phi_values.push_back(r.phi);
  if (!scene.relevance.empty()) tp.phi_index.resize(n_points);
  if (split) tp.triangle.resize(n_points), tp.corners.resize(9 * n_points);
}

// One task point per kept triangle, on all threads.
template <class SetPoint>
void PointPerTriangle(const World& w, std::size_t kept, const SetPoint& set_point) {
  ParallelForBlocks(BlockCount(kept, kChunk), [&](std::size_t blk) {
    const std::size_t t1 = std::min(kept, (blk + 1) * kChunk);
    for (std::size_t t = blk * kChunk; t < t1; ++t) {
      set_point(t, w.LocalVertex(w.triangles[3 * t]), w.LocalVertex(w.triangles[3 * t + 1]),
                w.LocalVertex(w.triangles[3 * t + 2]), static_cast<std::uint32_t>(t));
    }
  });
}

// One task point per leaf of each kept triangle's max_edge subdivision, in triangle order, with
// where each triangle's points begin.
template <class SetPoint>
void SubdivisionPoints(const Scene& scene, std::size_t kept, std::size_t n_points, World& w,
                       const SetPoint& set_point) {
  TaskPoints& tp = w.points;
  w.point_begin.resize(kept + 1);
  std::vector<double> leaves;
  std::size_t i = 0;
  for (std::size_t t = 0; t < kept; ++t) {
    w.point_begin[t] = static_cast<std::uint32_t>(i);
    leaves.clear();
    SubdivideTriangle(w.LocalVertex(w.triangles[3 * t]), w.LocalVertex(w.triangles[3 * t + 1]),
                      w.LocalVertex(w.triangles[3 * t + 2]), scene.max_edge, leaves);
    FLASHCOV_CHECK_LE(i + leaves.size() / 9, n_points);
    for (std::size_t l = 0; l < leaves.size(); l += 9, ++i) {
      set_point(i, Vec3(leaves[l], leaves[l + 1], leaves[l + 2]),
                Vec3(leaves[l + 3], leaves[l + 4], leaves[l + 5]),
                Vec3(leaves[l + 6], leaves[l + 7], leaves[l + 8]), static_cast<std::uint32_t>(t));
      std::copy(leaves.begin() + l, leaves.begin() + l + 9, tp.corners.begin() + 9 * i);
    }
  }
  // Every point was written (the arrays are not zero-filled first): the subdivision made
  // exactly the leaves SubdivisionLeafCount counted.
  FLASHCOV_CHECK_EQ(i, n_points);
  w.point_begin[kept] = static_cast<std::uint32_t>(n_points);
}

// Task point i of `tp` from the corners (local) of its triangle or leaf, on kept triangle `tri`
// (stored where the points carry their triangle).
void SetTaskPoint(const Scene& scene, const Vec3& origin, TaskPoints& tp, std::size_t i,
                  const Vec3& a, const Vec3& b, const Vec3& c, std::uint32_t tri) {
  const Vec3 cross = (b - a).cross(c - a);
  const double norm = cross.norm();
  const Vec3 centroid = (a + b + c) / 3.0;
  const Vec3 n = cross / norm;
  tp.cx[i] = centroid.x(), tp.cy[i] = centroid.y(), tp.cz[i] = centroid.z();
  tp.nx[i] = n.x(), tp.ny[i] = n.y(), tp.nz[i] = n.z();
  tp.area[i] = norm / 2.0;
  if (!tp.triangle.empty()) tp.triangle[i] = tri;
  // eq. 29 relevance: the φ of the last box containing the centroid (file coordinates).
  if (!scene.relevance.empty()) {
    std::uint16_t phi = 0;
    const Vec3 file_centroid = centroid + origin;
    for (std::size_t k = 0; k < scene.relevance.size(); ++k)
      if (scene.relevance[k].box.Contains(file_centroid)) phi = static_cast<std::uint16_t>(k + 1);
    tp.phi_index[i] = phi;
  }
}

// 5. Task points: centroid, unit normal, area per kept triangle or subdivision leaf.
void MakeTaskPoints(const Scene& scene, std::size_t kept, World& w) {
  TaskPoints& tp = w.points;
  const bool split = scene.max_edge > 0;
  std::size_t n_points = kept;
  if (split) n_points = SplitPointCount(scene, w);
  AllocateTaskPoints(scene, split, n_points, tp);
  auto set_point = [&](std::size_t i, const Vec3& a, const Vec3& b, const Vec3& c,
                       std::uint32_t tri) { SetTaskPoint(scene, w.origin, tp, i, a, b, c, tri); };
  if (!split)
    PointPerTriangle(w, kept, set_point);
  else
    SubdivisionPoints(scene, kept, n_points, w, set_point);
}

// A part of the world (BuildWorldPart): the kept triangles of the whole in input order, read
// from the gathered arrays without compacting them.
struct KeptTriangles {
  const WorldBuild& b;
  std::vector<std::uint32_t> input;  // kept triangle k is input triangle input[k]
  Vec3 Corner(std::size_t k, int c) const {
    const std::size_t v = b.tris[3 * std::size_t{input[k]} + static_cast<std::size_t>(c)];
    return {b.pos[3 * v] - b.w.origin[0], b.pos[3 * v + 1] - b.w.origin[1],
            b.pos[3 * v + 2] - b.w.origin[2]};
  }
  Vec3 Centroid(std::size_t k) const { return (Corner(k, 0) + Corner(k, 1) + Corner(k, 2)) / 3.0; }
};

// Where each kept triangle's task points begin, with max_edge (and the end last), refused as
// SplitPointCount refuses.
std::vector<std::uint32_t> SplitPointBegins(const Scene& scene, double max_abs_coord,
                                            const KeptTriangles& kept, std::size_t n_kept,
                                            double share) {
  std::vector<std::uint32_t> first;
  SplitPointCountOf(
      scene, max_abs_coord, n_kept, [&](std::size_t t, int k) { return kept.Corner(t, k); }, &first,
      share);
  std::uint32_t sum = 0;
  for (std::uint32_t& x : first) {
    const std::uint32_t count = x;
    x = sum;
    sum += count;
  }
  first.push_back(sum);
  return first;
}

// The kept triangles' input indices, the skipped ones' list, and R (the largest local
// coordinate of a kept triangle's vertex: the whole world's MakeFloatVertices value).
KeptTriangles ListKept(WorldBuild& b) {
  KeptTriangles k{b, {}};
  ReserveLarge(k.input, b.kept);
  for (std::size_t t = 0; t < b.w.input_triangles; ++t) {
    if (b.keep[t])
      k.input.push_back(static_cast<std::uint32_t>(t));
    else
      b.w.skipped_input.push_back(t);
  }
  std::vector<double> chunk_max(BlockCount(b.kept, kChunk), 0.0);
  ParallelForBlocks(chunk_max.size(), [&](std::size_t blk) {
    double m = 0;
    for (std::size_t t = blk * kChunk, t1 = std::min(b.kept, t + kChunk); t < t1; ++t)
      for (int c = 0; c < 3; ++c) m = std::max(m, k.Corner(t, c).cwiseAbs().maxCoeff());
    chunk_max[blk] = m;
  });
  for (const double m : chunk_max) b.w.max_abs_coord = std::max(b.w.max_abs_coord, m);
  return k;
}

// The part's triangles (held, in kept order) compacted with the vertices they use, in
// first-use order; `held_index` receives each held kept triangle's index in the part.
void CompactHeld(WorldBuild& b, const KeptTriangles& kept, const std::vector<char>& held,
                 std::vector<std::uint32_t>& held_index) {
  World& w = b.w;
  const std::size_t n_input_vertices = b.pos.size() / 3;
  std::vector<std::uint32_t> remap;
  ReserveLarge(remap, n_input_vertices);
  remap.assign(n_input_vertices, 0xFFFFFFFFu);
  held_index.assign(b.kept, 0xFFFFFFFFu);
  std::uint32_t n_triangles = 0, n_vertices = 0;
  for (std::size_t k = 0; k < b.kept; ++k) {
    if (!held[k]) continue;
    held_index[k] = n_triangles++;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = b.tris[3 * std::size_t{kept.input[k]} + static_cast<std::size_t>(c)];
      if (remap[v] == 0xFFFFFFFFu) remap[v] = n_vertices++;
    }
  }
  w.triangles.resize(3 * std::size_t{n_triangles});
  w.vertices.resize(3 * std::size_t{n_vertices});
  if (!b.surface.empty()) w.surface.resize(n_triangles);
  for (std::size_t k = 0; k < b.kept; ++k) {
    if (held_index[k] == 0xFFFFFFFFu) continue;
    const std::size_t t = kept.input[k], out = held_index[k];
    if (!b.surface.empty()) w.surface[out] = b.surface[t];
    for (int c = 0; c < 3; ++c)
      w.triangles[3 * out + static_cast<std::size_t>(c)] =
          remap[b.tris[3 * t + static_cast<std::size_t>(c)]];
  }
  for (std::size_t v = 0; v < n_input_vertices; ++v)
    if (remap[v] != 0xFFFFFFFFu)
      for (int d = 0; d < 3; ++d)
        w.vertices[3 * std::size_t{remap[v]} + d] = b.pos[3 * v + d] - w.origin[d];
}

// SpatialOrder's key of a centroid within the box [lo, hi]: 21 bits per axis, interleaved into
// a 63-bit Morton key.
struct MortonKey {
  Vec3 lo, extent;
  MortonKey(const Vec3& min, const Vec3& max)
      : lo(min), extent(Vec3::Constant(std::max((max - min).maxCoeff(), 1e-9))) {}
  static std::uint64_t Spread(std::uint64_t x) {
    x &= 0x1FFFFF;
    x = (x | x << 32) & 0x1F00000000FFFFull;
    x = (x | x << 16) & 0x1F0000FF0000FFull;
    x = (x | x << 8) & 0x100F00F00F00F00Full;
    x = (x | x << 4) & 0x10C30C30C30C30C3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
  }
  std::uint64_t operator()(const Vec3& c) const {
    std::uint64_t key = 0;
    for (int d = 0; d < 3; ++d) {
      const double u = std::clamp((c[d] - lo[d]) / extent[d], 0.0, 1.0);
      key |= Spread(static_cast<std::uint64_t>(u * 2097151.0)) << d;
    }
    return key;
  }
};
// The indices sorted by (key, index).
std::vector<std::uint32_t> OrderOfKeys(const Buffer<std::uint64_t>& keys);

}  // namespace

namespace {

// What BuildWorldPart's steps share: the whole world's build (its kept triangles), how its task
// points are numbered, where each stands in the spatial order, and, once compacted, where each
// held kept triangle lies in the part.
struct PartBuild {
  WorldBuild& b;
  KeptTriangles kept;
  bool split;
  // With max_edge: kept triangle k holds the points [first[k], first[k + 1]).
  std::vector<std::uint32_t> first;
  std::size_t n_kept = 0, n = 0;          // kept triangles, task points of the whole world
  Buffer<std::uint32_t> at;               // at[t]: point t's place in the spatial order
  std::vector<std::uint32_t> held_index;  // per kept triangle: its index in the part, or ~0
  std::size_t p0 = 0, p1 = 0;             // the part's places in the order
  std::vector<std::uint32_t> triangle_global, triangle_points;  // WorldPart's

  explicit PartBuild(WorldBuild& build)
      : b(build), kept(ListKept(build)), split(build.scene.max_edge > 0), n_kept(build.kept) {}

  bool Owned(std::size_t t) const { return at[t] >= p0 && at[t] < p1; }

  // The points of kept triangles [k0, k1): f(point, k, a, b, c) with the corners of its leaf;
  // once the held triangles are compacted (held_index set), of the held ones alone, their
  // corners read from the part (the same doubles).
  template <class F>
  void ForPoints(std::size_t k0, std::size_t k1, const F& f) const {
    const World& w = b.w;
    std::vector<double> leaves;
    for (std::size_t k = k0; k < k1; ++k) {
      Vec3 a, c1, c2;
      if (held_index.empty()) {
        a = kept.Corner(k, 0), c1 = kept.Corner(k, 1), c2 = kept.Corner(k, 2);
      } else {
        const std::size_t h = held_index[k];
        if (h == 0xFFFFFFFFu) continue;
        a = w.LocalVertex(w.triangles[3 * h]), c1 = w.LocalVertex(w.triangles[3 * h + 1]);
        c2 = w.LocalVertex(w.triangles[3 * h + 2]);
      }
      if (!split) {
        f(k, k, a, c1, c2);
        continue;
      }
      leaves.clear();
      SubdivideTriangle(a, c1, c2, b.scene.max_edge, leaves);
      // The leaves SplitPointBegins counted (the arrays below are not zero-filled first).
      FLASHCOV_CHECK_EQ(leaves.size() / 9, std::size_t{first[k + 1] - first[k]});
      for (std::size_t l = 0, t = first[k]; l < leaves.size(); l += 9, ++t)
        f(t, k, Vec3(leaves[l], leaves[l + 1], leaves[l + 2]),
          Vec3(leaves[l + 3], leaves[l + 4], leaves[l + 5]),
          Vec3(leaves[l + 6], leaves[l + 7], leaves[l + 8]));
    }
  }
  // ForPoints over every kept triangle, in chunks on all threads.
  template <class F>
  void ForAllPoints(const F& f) const {
    ParallelForBlocks(BlockCount(n_kept, kChunk), [&](std::size_t blk) {
      ForPoints(blk * kChunk, std::min(n_kept, (blk + 1) * kChunk), f);
    });
  }
};

// 5. The whole world's task points as BuildWorld numbers them: one per kept triangle, or its
// subdivision's leaves.
void NumberPoints(PartBuild& pb, double share) {
  if (pb.split)
    pb.first = SplitPointBegins(pb.b.scene, pb.b.w.max_abs_coord, pb.kept, pb.n_kept, share);
  pb.n = pb.split ? pb.first.back() : pb.n_kept;
}

// 6. Their spatial order (SpatialOrder's keys and sort), kept as each point's place in it.
void OrderPoints(PartBuild& pb) {
  const std::size_t n = pb.n;
  pb.at.resize(n);  // written whole below
  Buffer<std::uint64_t> keys(n);
  const MortonKey key(pb.b.w.bounds_min, pb.b.w.bounds_max);
  pb.ForAllPoints([&](std::size_t t, std::size_t, const Vec3& a, const Vec3& c1, const Vec3& c2) {
    keys[t] = key((a + c1 + c2) / 3.0);
  });
  const std::vector<std::uint32_t> order = OrderOfKeys(keys);
  Buffer<std::uint64_t>().swap(keys);
  ParallelForBlocks(BlockCount(n, kChunk), [&](std::size_t blk) {
    for (std::size_t p = blk * kChunk, p1 = std::min(n, p + kChunk); p < p1; ++p)
      pb.at[order[p]] = static_cast<std::uint32_t>(p);
  });
}

// The box of each block's centroids: per thread, then merged (min and max: any order).
std::vector<Box> BlockBoxes(const PartBuild& pb, std::size_t block_size) {
  const std::size_t n_blocks = BlockCount(pb.n, block_size);
  const Box empty{Vec3::Constant(kInf), Vec3::Constant(-kInf)};
  tbb::enumerable_thread_specific<std::vector<Box>> boxes_tls(
      [&] { return std::vector<Box>(n_blocks, empty); });
  pb.ForAllPoints([&](std::size_t t, std::size_t, const Vec3& a, const Vec3& c1, const Vec3& c2) {
    Box& box = boxes_tls.local()[pb.at[t] / block_size];
    const Vec3 c = (a + c1 + c2) / 3.0;
    box.min = box.min.cwiseMin(c), box.max = box.max.cwiseMax(c);
  });
  std::vector<Box> boxes(n_blocks, empty);
  for (const std::vector<Box>& mine : boxes_tls)
    for (std::size_t blk = 0; blk < n_blocks; ++blk)
      boxes[blk].min = boxes[blk].min.cwiseMin(mine[blk].min),
      boxes[blk].max = boxes[blk].max.cwiseMax(mine[blk].max);
  return boxes;
}

// The held triangles (those `holds` keeps, and those of the owned points) compacted into the
// part; then the whole mesh goes, before the task points are made.
void HoldTriangles(PartBuild& pb, const PartChoice& part) {
  const std::size_t n_kept = pb.n_kept;
  std::vector<char> held(n_kept, 0);
  ParallelForBlocks(BlockCount(n_kept, kChunk), [&](std::size_t blk) {
    for (std::size_t k = blk * kChunk, k1 = std::min(n_kept, k + kChunk); k < k1; ++k) {
      const Vec3 a = pb.kept.Corner(k, 0), c1 = pb.kept.Corner(k, 1), c2 = pb.kept.Corner(k, 2);
      held[k] = part.holds(a.cwiseMin(c1).cwiseMin(c2), a.cwiseMax(c1).cwiseMax(c2));
      for (std::size_t t = pb.split ? pb.first[k] : k, t1 = pb.split ? pb.first[k + 1] : k + 1;
           t < t1; ++t)
        if (pb.Owned(t)) held[k] = 1;
    }
  });
  CompactHeld(pb.b, pb.kept, held, pb.held_index);
  for (std::size_t k = 0; k < n_kept; ++k) {
    if (!held[k]) continue;
    pb.triangle_global.push_back(static_cast<std::uint32_t>(k));
    if (pb.split)
      pb.triangle_points.insert(pb.triangle_points.end(), {pb.first[k], pb.first[k + 1]});
  }
  std::vector<double>().swap(pb.b.pos);
  std::vector<std::uint32_t>().swap(pb.b.tris);
  std::vector<std::uint8_t>().swap(pb.b.surface);
  std::vector<std::uint32_t>().swap(pb.kept.input);
}

// The owned task points, in the spatial order (the part's own order is the identity), each
// with its index in the whole world.
std::vector<std::uint32_t> MakePartPoints(const PartBuild& pb) {
  const Scene& scene = pb.b.scene;
  World& w = pb.b.w;
  const std::size_t count = pb.p1 - pb.p0;
  TaskPoints& tp = w.points;
  // With max_edge each point keeps its leaf's corners, as the whole world's do (coverage.ply).
  AllocateTaskPoints(scene, pb.split, count, tp);
  tp.triangle.resize(count);
  std::vector<std::uint32_t> global(count);
  pb.ForAllPoints([&](std::size_t t, std::size_t k, const Vec3& a, const Vec3& c1, const Vec3& c2) {
    if (!pb.Owned(t)) return;
    const std::size_t i = pb.at[t] - pb.p0;
    SetTaskPoint(scene, w.origin, tp, i, a, c1, c2, pb.held_index[k]);
    if (pb.split)
      for (int j = 0; j < 3; ++j) {
        const Vec3& c = j == 0 ? a : j == 1 ? c1 : c2;
        for (int d = 0; d < 3; ++d) tp.corners[9 * i + 3 * j + d] = c[d];
      }
    global[i] = static_cast<std::uint32_t>(t);
  });
  tp.order.resize(count);
  for (std::size_t i = 0; i < count; ++i) tp.order[i] = static_cast<std::uint32_t>(i);
  return global;
}

}  // namespace

World BuildWorldPart(const Scene& scene, std::vector<RawMesh> meshes,
                     const std::vector<std::string>& names, std::size_t block_size, double share,
                     const ChoosePart& choose) {
  World w;
  WorldBuild b(scene, names, w);
  GatherSurfaces(b, meshes);  // 1.–3. as BuildWorld: the same facts of the whole world
  GatherMeshes(b, meshes);
  ScaleAndOrient(b);
  SkipDegenerateTriangles(b);
  SetOrigin(b);
  w.mesh_first_triangle = b.mesh_first_triangle;
  PartBuild pb(b);  // the kept triangles, R
  std::vector<char>().swap(b.keep);
  NumberPoints(pb, share);  // 5. the whole world's task points, numbered
  OrderPoints(pb);          // 6. their spatial order
  const PartChoice part = choose(scene, w, BlockBoxes(pb, block_size));  // the part's blocks
  FLASHCOV_CHECK_LE(part.first_block, part.end_block);
  FLASHCOV_CHECK_LE(part.end_block, BlockCount(pb.n, block_size));
  pb.p0 = std::min(pb.n, part.first_block * block_size);
  pb.p1 = std::min(pb.n, part.end_block * block_size);
  HoldTriangles(pb, part);                                 // its triangles, the mesh freed
  std::vector<std::uint32_t> global = MakePartPoints(pb);  // its task points
  const double R = w.max_abs_coord;
  MakeFloatVertices(w);
  w.max_abs_coord = R;  // the whole world's
  w.part = WorldPart{part.first_block,
                     part.end_block,
                     pb.n,
                     pb.n_kept,
                     std::move(global),
                     std::move(pb.triangle_global),
                     std::move(pb.triangle_points),
                     scene.max_edge};
  return w;
}

World BuildWorld(const Scene& scene, std::vector<RawMesh> meshes,
                 const std::vector<std::string>& names) {
  World w;
  WorldBuild b(scene, names, w);
  GatherSurfaces(b, meshes);         // 1. surface classes and the readers' warnings,
  GatherMeshes(b, meshes);           //    file coordinates, one array for all meshes,
  ScaleAndOrient(b);                 //    scaled, up axis z
  SkipDegenerateTriangles(b);        // 2. degenerate triangles; the far-vertex check
  SetOrigin(b);                      // 3. origin and local bounds
  CompactVertices(b);                // 4. the kept triangles' vertices, re-centred,
  MakeFloatVertices(w);              //    and their float copy
  MakeTaskPoints(scene, b.kept, w);  // 5. task points (max_edge: subdivision leaves)
  w.points.order = SpatialOrder(w.points, w.bounds_min, w.bounds_max);  // 6. spatial order
  w.mesh_first_triangle = std::move(b.mesh_first_triangle);
  return w;
}

void InputFacesOfPoints(const World& w, std::uint32_t* mesh, std::uint64_t* face) {
  // Kept triangle k is input triangle k + (the skipped ones before it); points run through
  // the kept triangles in order, so one pass merges them with the skipped list.
  std::size_t skipped_before = 0, mi = 0;
  const std::size_t n = w.points.size();
  for (std::size_t t = 0; t < n; ++t) {
    std::size_t input = w.TriangleOfPoint(t) + skipped_before;
    while (skipped_before < w.skipped_input.size() && w.skipped_input[skipped_before] <= input)
      ++skipped_before, ++input;
    while (mi + 1 < w.mesh_first_triangle.size() && w.mesh_first_triangle[mi + 1] <= input) ++mi;
    mesh[t] = static_cast<std::uint32_t>(mi);
    face[t] = input - (w.mesh_first_triangle.empty() ? 0 : w.mesh_first_triangle[mi]);
  }
}

namespace {

std::vector<std::uint32_t> OrderOfKeys(const Buffer<std::uint64_t>& keys) {
  const std::size_t n = keys.size();
  FLASHCOV_CHECK_LE(n, std::size_t{0xFFFFFFFFu});
  // The order sorts the pairs (key, index), which are unique: one result, whatever the sort.
  // The points go to buckets by the key's top bits (a counting pass and a scatter over
  // ranges of the indices, index order kept within a bucket), then each bucket is sorted on
  // its own; a bucket is small, and in cache, where a sort of all the pairs is neither.
  constexpr int kBucketBits = 12;
  constexpr std::size_t kBuckets = std::size_t{1} << kBucketBits;
  constexpr int kShift = 63 - kBucketBits;  // the keys have 63 bits
  constexpr std::size_t kRanges = 16;
  const auto range_begin = [n](std::size_t r) { return r * n / kRanges; };
  std::vector<std::size_t> slot(kRanges * kBuckets, 0);  // counts, then where each range writes
  ParallelForBlocks(kRanges, [&](std::size_t r) {
    std::size_t* count = &slot[r * kBuckets];
    for (std::size_t t = range_begin(r); t < range_begin(r + 1); ++t) ++count[keys[t] >> kShift];
  });
  const std::vector<std::size_t> bucket_begin = BucketOffsets(slot, kRanges, kBuckets);
  std::vector<std::uint32_t> order;
  ReserveLarge(order, n);
  order.resize(n);
  ParallelForBlocks(kRanges, [&](std::size_t r) {
    std::size_t* next = &slot[r * kBuckets];
    for (std::size_t t = range_begin(r); t < range_begin(r + 1); ++t)
      order[next[keys[t] >> kShift]++] = static_cast<std::uint32_t>(t);
  });
  ParallelForBlocks(kBuckets, [&](std::size_t b) {
    const std::size_t b0 = bucket_begin[b], b1 = bucket_begin[b + 1];
    if (b1 - b0 < 2) return;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs(b1 - b0);
    for (std::size_t j = b0; j < b1; ++j) pairs[j - b0] = {keys[order[j]], order[j]};
    // (A scene whose points crowd into one bucket, such as a city with one stray vertex far
    // out, sorts it on all threads, as all pairs were before; its pairs then take 16 bytes
    // a point beside the keys, 28 in all against the 20 of one sort of all pairs.)
    if (pairs.size() > (std::size_t{1} << 20))
      tbb::parallel_sort(pairs.begin(), pairs.end());
    else
      std::sort(pairs.begin(), pairs.end());
    for (std::size_t j = b0; j < b1; ++j) order[j] = pairs[j - b0].second;
  });
  return order;
}

}  // namespace

std::vector<std::uint32_t> SpatialOrder(const TaskPoints& tp, const Vec3& lo, const Vec3& hi) {
  // Ties of the key keep the index order.
  const std::size_t n = tp.size();
  const MortonKey key(lo, hi);
  Buffer<std::uint64_t> keys(n);  // written whole below (no zero-fill first)
  ParallelForBlocks(BlockCount(n, kChunk), [&](std::size_t blk) {
    for (std::size_t t = blk * kChunk, t1 = std::min(n, t + kChunk); t < t1; ++t)
      keys[t] = key(Vec3(tp.cx[t], tp.cy[t], tp.cz[t]));
  });
  return OrderOfKeys(keys);
}

namespace {

std::vector<RawMesh> ReadMeshes(const Scene& scene, std::vector<std::string>& names) {
  std::vector<RawMesh> meshes;
  for (const auto& p : scene.meshes) {
    meshes.push_back(ReadMeshFile(p, {.citygml_lod = scene.citygml_lod}));
    names.push_back(p.string());
  }
  return meshes;
}

}  // namespace

World LoadWorld(const Scene& scene) {
  std::vector<std::string> names;
  std::vector<RawMesh> meshes = ReadMeshes(scene, names);
  return BuildWorld(scene, std::move(meshes), names);
}

World LoadWorldPart(const Scene& scene, std::size_t block_size, double share,
                    const ChoosePart& choose) {
  std::vector<std::string> names;
  std::vector<RawMesh> meshes = ReadMeshes(scene, names);
  return BuildWorldPart(scene, std::move(meshes), names, block_size, share, choose);
}

}  // namespace flashcov
