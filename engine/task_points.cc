#include "engine/task_points.h"

#include <algorithm>
#include <cmath>

#include "sensors/error.h"

namespace flashcov {

namespace {

constexpr double kMaxCoordinate = 1e7;                 // m from the scene origin (SPEC §5)
constexpr std::uint64_t kMaxTaskPoints = 400'000'000;  // guard for max_edge explosions

double LongestEdge(const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
}

std::string Num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// SPEC §5 "area exactly 0 in double precision", read against the rounding of the input: the
// coordinates were rounded to double when parsed (relative error 2^-53 of the largest
// coordinate M), so an edge cross product below 4 ε M (|e1| + |e2|) cannot be told from zero.
// A triangle collinear in the file's decimals at 447 km (Delft) has |e1 × e2| ≈ 3e-14 m² from
// that rounding alone; it is degenerate, like the exactly-zero ones.
bool ZeroAreaInDouble(const Vec3& a, const Vec3& b, const Vec3& c) {
  constexpr double kDoubleEpsilon = 0x1p-52;
  const Vec3 e1 = b - a, e2 = c - a;
  const double m = std::max({a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff(), c.cwiseAbs().maxCoeff()});
  return !(e1.cross(e2).norm() > 4 * kDoubleEpsilon * m * (e1.norm() + e2.norm()));
}

}  // namespace

void SubdivideTriangle(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge,
                       std::vector<double>& leaves) {
  if (max_edge <= 0 || LongestEdge(a, b, c) <= max_edge) {
    for (const Vec3* v : {&a, &b, &c}) leaves.insert(leaves.end(), v->data(), v->data() + 3);
    return;
  }
  const Vec3 m01 = (a + b) / 2, m12 = (b + c) / 2, m20 = (c + a) / 2;
  SubdivideTriangle(a, m01, m20, max_edge, leaves);
  SubdivideTriangle(m01, b, m12, max_edge, leaves);
  SubdivideTriangle(m20, m12, c, max_edge, leaves);
  SubdivideTriangle(m01, m12, m20, max_edge, leaves);
}

std::uint64_t SubdivisionLeafCount(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge) {
  if (max_edge <= 0 || LongestEdge(a, b, c) <= max_edge) return 1;
  // Every child has half its parent's edges, so all four need the same depth only for similar
  // triangles; count exactly, stopping early once beyond the guard.
  const Vec3 m01 = (a + b) / 2, m12 = (b + c) / 2, m20 = (c + a) / 2;
  std::uint64_t n = SubdivisionLeafCount(a, m01, m20, max_edge);
  if (n > kMaxTaskPoints) return n;
  n += SubdivisionLeafCount(m01, b, m12, max_edge);
  n += SubdivisionLeafCount(m20, m12, c, max_edge);
  n += SubdivisionLeafCount(m01, m12, m20, max_edge);
  return n;
}

World BuildWorld(const Scene& scene, const std::vector<RawMesh>& meshes,
                 const std::vector<std::string>& names) {
  World w;
  // 1. File coordinates in double: scale, then up_axis (SPEC §5: (x, y, z) → (x, −z, y)).
  std::size_t total_vertices = 0;
  for (const RawMesh& m : meshes) total_vertices += m.VertexCount();
  std::vector<double> pos;
  pos.reserve(3 * total_vertices);
  std::vector<std::uint32_t> tris;
  std::vector<std::uint32_t> tri_mesh;  // which input mesh each triangle came from
  for (std::size_t mi = 0; mi < meshes.size(); ++mi) {
    const RawMesh& m = meshes[mi];
    const std::uint32_t base = static_cast<std::uint32_t>(pos.size() / 3);
    if (pos.size() / 3 + m.VertexCount() > 0xFFFFFFF0ull)
      throw InputError(names[mi], "", "too many vertices (more than 2^32)");
    for (std::size_t v = 0; v < m.VertexCount(); ++v) {
      double x = m.positions[3 * v] * scene.scale, y = m.positions[3 * v + 1] * scene.scale,
             z = m.positions[3 * v + 2] * scene.scale;
      if (scene.up_axis == UpAxis::kY) {
        const double y_up = y;
        y = -z;
        z = y_up;
      }
      pos.push_back(x), pos.push_back(y), pos.push_back(z);
    }
    for (std::uint32_t idx : m.triangles) tris.push_back(base + idx);
    tri_mesh.insert(tri_mesh.end(), m.TriangleCount(), static_cast<std::uint32_t>(mi));
  }
  w.input_triangles = tris.size() / 3;

  // 2. Degenerate triangles: a non-finite coordinate or zero area in double (SPEC §5).
  auto vertex = [&](std::uint32_t i) { return Vec3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]); };
  std::vector<char> keep(w.input_triangles, 1);
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  for (std::size_t t = 0; t < w.input_triangles; ++t) {
    const Vec3 a = vertex(tris[3 * t]), b = vertex(tris[3 * t + 1]), c = vertex(tris[3 * t + 2]);
    if (!a.allFinite() || !b.allFinite() || !c.allFinite() || ZeroAreaInDouble(a, b, c)) {
      keep[t] = 0;
      ++w.skipped_triangles;
      continue;
    }
    for (const Vec3* v : {&a, &b, &c}) {
      if (v->cwiseAbs().maxCoeff() > kMaxCoordinate)
        throw InputError(names[tri_mesh[t]],
                         "triangle " + std::to_string(t - 0),
                         "coordinate (" + Num(v->x()) + ", " + Num(v->y()) + ", " + Num(v->z()) +
                             ") lies more than 1e7 m from the origin (check scene.scale)");
      lo = lo.cwiseMin(*v);
      hi = hi.cwiseMax(*v);
    }
  }
  const std::size_t kept = w.input_triangles - w.skipped_triangles;
  if (kept == 0)
    throw InputError(names.empty() ? scene.FileName() : names[0], "scene.mesh",
                     "the mesh has no usable triangles (all " + std::to_string(w.input_triangles) +
                         " are degenerate)");
  if (w.skipped_triangles > 0)
    w.warnings.push_back("skipped " + std::to_string(w.skipped_triangles) +
                         " degenerate triangle(s) (zero area or non-finite vertex)");

  // 3. Origin: the bounding box centre (auto) or the scene's; local = file − origin (double).
  w.origin = scene.origin ? *scene.origin : Vec3((lo + hi) / 2);
  if ((lo - w.origin).cwiseAbs().maxCoeff() > kMaxCoordinate ||
      (hi - w.origin).cwiseAbs().maxCoeff() > kMaxCoordinate)
    throw InputError(scene.FileName(), "scene.origin",
                     "the mesh lies more than 1e7 m from the scene origin");
  w.bounds_min = lo - w.origin;
  w.bounds_max = hi - w.origin;

  // 4. Compact the vertices used by kept triangles, in first-use order.
  std::vector<std::uint32_t> remap(pos.size() / 3, 0xFFFFFFFFu);
  w.triangles.reserve(3 * kept);
  for (std::size_t t = 0; t < w.input_triangles; ++t) {
    if (!keep[t]) continue;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tris[3 * t + k];
      if (remap[v] == 0xFFFFFFFFu) {
        remap[v] = static_cast<std::uint32_t>(w.vertices.size() / 3);
        for (int d = 0; d < 3; ++d) w.vertices.push_back(pos[3 * v + d] - w.origin[d]);
      }
      w.triangles.push_back(remap[v]);
    }
  }
  w.vertices_f.assign(w.vertices.begin(), w.vertices.end());
  w.vertices_f.push_back(0.0f);  // Embree reads 16 bytes at the last vertex
  for (double x : w.vertices) w.max_abs_coord = std::max(w.max_abs_coord, std::abs(x));

  // 5. Task points: centroid, unit normal, area per kept triangle or subdivision leaf.
  TaskPoints& tp = w.points;
  const bool split = scene.max_edge > 0;
  if (split) {
    std::uint64_t total = 0;
    for (std::size_t t = 0; t < kept; ++t) {
      total += SubdivisionLeafCount(w.LocalVertex(w.triangles[3 * t]),
                                    w.LocalVertex(w.triangles[3 * t + 1]),
                                    w.LocalVertex(w.triangles[3 * t + 2]), scene.max_edge);
      if (total > kMaxTaskPoints)
        throw InputError(scene.FileName(), "scene.max_edge",
                         "max_edge " + Num(scene.max_edge) + " m would make more than " +
                             std::to_string(kMaxTaskPoints) + " task points");
    }
  }
  w.point_begin.reserve(kept + 1);
  std::vector<double> leaves;
  auto push_point = [&](const Vec3& a, const Vec3& b, const Vec3& c, std::uint32_t tri) {
    const Vec3 cross = (b - a).cross(c - a);
    const double norm = cross.norm();
    const Vec3 centroid = (a + b + c) / 3.0;
    tp.cx.push_back(centroid.x()), tp.cy.push_back(centroid.y()), tp.cz.push_back(centroid.z());
    const Vec3 n = cross / norm;
    tp.nx.push_back(n.x()), tp.ny.push_back(n.y()), tp.nz.push_back(n.z());
    tp.area.push_back(norm / 2.0);
    tp.triangle.push_back(tri);
    // eq. 29 relevance: the φ of the last box containing the centroid (file coordinates).
    double phi = 1.0;
    const Vec3 file_centroid = centroid + w.origin;
    for (const RelevanceBox& r : scene.relevance)
      if (r.box.Contains(file_centroid)) phi = r.phi;
    tp.phi.push_back(phi);
  };
  for (std::size_t t = 0; t < kept; ++t) {
    w.point_begin.push_back(static_cast<std::uint32_t>(tp.size()));
    const Vec3 a = w.LocalVertex(w.triangles[3 * t]), b = w.LocalVertex(w.triangles[3 * t + 1]),
               c = w.LocalVertex(w.triangles[3 * t + 2]);
    if (!split) {
      push_point(a, b, c, static_cast<std::uint32_t>(t));
      continue;
    }
    leaves.clear();
    SubdivideTriangle(a, b, c, scene.max_edge, leaves);
    for (std::size_t l = 0; l < leaves.size(); l += 9) {
      const Vec3 la(leaves[l], leaves[l + 1], leaves[l + 2]);
      const Vec3 lb(leaves[l + 3], leaves[l + 4], leaves[l + 5]);
      const Vec3 lc(leaves[l + 6], leaves[l + 7], leaves[l + 8]);
      push_point(la, lb, lc, static_cast<std::uint32_t>(t));
      tp.corners.insert(tp.corners.end(), leaves.begin() + l, leaves.begin() + l + 9);
    }
  }
  w.point_begin.push_back(static_cast<std::uint32_t>(tp.size()));
  tp.order = SpatialOrder(tp, w.bounds_min, w.bounds_max);
  return w;
}

std::vector<std::uint32_t> SpatialOrder(const TaskPoints& tp, const Vec3& lo, const Vec3& hi) {
  // 21 bits per axis, interleaved into a 63-bit Morton key; ties keep the index order.
  auto spread = [](std::uint64_t x) {
    x &= 0x1FFFFF;
    x = (x | x << 32) & 0x1F00000000FFFFull;
    x = (x | x << 16) & 0x1F0000FF0000FFull;
    x = (x | x << 8) & 0x100F00F00F00F00Full;
    x = (x | x << 4) & 0x10C30C30C30C30C3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
  };
  const Vec3 extent = (hi - lo).cwiseMax(Vec3::Constant(1e-9));
  const std::size_t n = tp.size();
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  for (std::size_t t = 0; t < n; ++t) {
    std::uint64_t key = 0;
    const double c[3] = {tp.cx[t], tp.cy[t], tp.cz[t]};
    for (int d = 0; d < 3; ++d) {
      const double u = std::clamp((c[d] - lo[d]) / extent[d], 0.0, 1.0);
      key |= spread(static_cast<std::uint64_t>(u * 2097151.0)) << d;
    }
    keyed[t] = {key, static_cast<std::uint32_t>(t)};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> order(n);
  for (std::size_t t = 0; t < n; ++t) order[t] = keyed[t].second;
  return order;
}

World LoadWorld(const Scene& scene) {
  std::vector<RawMesh> meshes;
  std::vector<std::string> names;
  for (const auto& p : scene.meshes) {
    meshes.push_back(ReadMeshFile(p));
    names.push_back(p.string());
  }
  return BuildWorld(scene, meshes, names);
}

}  // namespace flashcov
