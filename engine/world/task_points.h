// The world: meshes re-centred in double precision, the float triangle arrays handed to the
// ray backend, and the task points of engine/README.md in structure-of-arrays form.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/base/buffer.h"
#include "engine/world/mesh_io.h"
#include "engine/world/scene.h"
#include "engine/world/surface.h"

namespace flashcov {

// Task points (engine/README.md, paper Section III-B): one per kept triangle, or one per leaf of
// the max_edge subdivision. Local (re-centred) coordinates, double precision.
struct TaskPoints {
  Buffer<double> cx, cy, cz;  // centroid
  Buffer<double> nx, ny, nz;  // unit normal from the winding (right-hand rule)
  Buffer<double> area;        // A_t (m²)
  // Relevance φ_t (eq. 29) as an index into phi_values: 0 is the default 1, k + 1 the φ of
  // scene.relevance[k]. Empty without relevance boxes (every φ_t = 1): 8 bytes per point less.
  std::vector<std::uint16_t> phi_index;
  std::vector<double> phi_values{1.0};
  // The kept (BVH) triangle each point lies on; empty without max_edge, where point t lies
  // on triangle t (use World::TriangleOfPoint).
  std::vector<std::uint32_t> triangle;
  // With max_edge: the corners of each leaf (9 doubles per point); empty otherwise, where a
  // point's triangle is its BVH triangle.
  std::vector<double> corners;
  // The evaluation order: task point indices sorted along a Morton (Z-order) curve of their
  // centroids, so that consecutive points are near each other (engine/coverage/evaluator.cc).
  std::vector<std::uint32_t> order;

  std::size_t size() const { return area.size(); }
  Vec3 Centroid(std::size_t i) const { return {cx[i], cy[i], cz[i]}; }
  Vec3 Normal(std::size_t i) const { return {nx[i], ny[i], nz[i]}; }
  double Phi(std::size_t i) const { return phi_index.empty() ? 1.0 : phi_values[phi_index[i]]; }
};

// A process's part of the world under mpirun (BuildWorldPart; engine/README.md, "Across
// processes"): the blocks of the whole world's spatial order whose task points it holds, and
// the whole world's counts.
struct WorldPart {
  std::size_t first_block = 0, end_block = 0;  // [first, end) of the spatial order's blocks
  std::size_t total_points = 0;                // task points of the whole world
  std::size_t total_triangles = 0;             // kept triangles of the whole world
  std::vector<std::uint32_t> global_index;     // per point of the part: its index in the whole
  // Per triangle held: its index among the whole world's kept triangles (increasing); with
  // max_edge also the whole world's first task point on it and the end after its last, two per
  // triangle (empty without). What the maps need to name the point a ray hits (heatmap.h).
  std::vector<std::uint32_t> triangle_global;
  std::vector<std::uint32_t> triangle_points;
  double max_edge = 0;  // the scene's, which splits a held triangle into its leaves again
};

struct World {
  Vec3 origin = Vec3::Zero();            // file coordinates of the local frame's origin
  std::vector<double> vertices;          // local coordinates, double (x, y, z per vertex)
  Buffer<float> vertices_f;              // the same as float32, for the BVH
  std::vector<std::uint32_t> triangles;  // kept triangles (3 indices each), BVH primitives
  // The Surface code of each kept triangle; empty when no mesh has classes (all kOther).
  std::vector<std::uint8_t> surface;
  // First task point of each kept triangle (+ end); empty without max_edge, where triangle t
  // holds point t alone (use World::PointsOfTriangle).
  std::vector<std::uint32_t> point_begin;
  TaskPoints points;
  std::size_t input_triangles = 0;
  std::size_t skipped_triangles = 0;  // zero area in double, or a non-finite coordinate
  // The input triangles skipped, as indices over all meshes' triangles one mesh after another,
  // increasing; and where each mesh's triangles begin in that numbering. With them a kept
  // triangle's input face is found (InputFacesOfPoints) without a word per triangle.
  std::vector<std::size_t> skipped_input;
  std::vector<std::size_t> mesh_first_triangle;
  double max_abs_coord = 0;  // R of engine/README.md's self-occlusion margin
  Vec3 bounds_min = Vec3::Zero(), bounds_max = Vec3::Zero();  // local, of kept triangles
  std::vector<std::string> warnings;
  // Set on a part of the world (BuildWorldPart): `points` are the part's, in the whole world's
  // spatial order (their own order is the identity, and each carries its triangle), and
  // `vertices`, `triangles` and `surface` the triangles it holds (the points' `corners`, with
  // max_edge, their leaves'); `point_begin` stays empty (nothing that reads it runs on a part).
  // Everything else (origin, bounds, max_abs_coord, the counts of input and skipped triangles,
  // warnings) is the whole world's.
  std::optional<WorldPart> part;

  std::size_t TriangleCount() const { return triangles.size() / 3; }
  std::uint32_t TriangleOfPoint(std::size_t t) const {
    return points.triangle.empty() ? static_cast<std::uint32_t>(t) : points.triangle[t];
  }
  // The surface class of task point t: its triangle's.
  Surface SurfaceOfPoint(std::size_t t) const {
    return surface.empty() ? Surface::kOther : static_cast<Surface>(surface[TriangleOfPoint(t)]);
  }
  // The task points [first, second) on kept triangle `tri`.
  std::pair<std::uint32_t, std::uint32_t> PointsOfTriangle(std::uint32_t tri) const {
    if (point_begin.empty()) return {tri, tri + 1};
    return {point_begin[tri], point_begin[tri + 1]};
  }
  Vec3 LocalVertex(std::uint32_t v) const {
    return {vertices[3 * v], vertices[3 * v + 1], vertices[3 * v + 2]};
  }
  Vec3 ToLocal(const Vec3& file_coords) const { return file_coords - origin; }
  Vec3 ToFile(const Vec3& local) const { return local + origin; }
};

// Reads the scene's meshes (engine/README.md): up_axis, scale, origin, degenerate counting, the
// 1e7 m guard, task points with max_edge and relevance.
World LoadWorld(const Scene& scene);
// The same from meshes already in memory (tests); `names` label errors.
World BuildWorld(const Scene& scene, std::vector<RawMesh> meshes,
                 const std::vector<std::string>& names);

// What BuildWorldPart asks its caller once the whole world's spatial order is known: the part's
// blocks, and which triangles it holds besides those of its own points (by each triangle's box,
// local coordinates).
struct PartChoice {
  std::size_t first_block = 0, end_block = 0;
  std::function<bool(const Vec3& lo, const Vec3& hi)> holds;
};
// Called with the scene, the world being built (origin, bounds and max_abs_coord set: the whole
// world's) and the box of each block's task point centroids (local), in block order.
using ChoosePart = std::function<PartChoice(const Scene& scene, const World& whole,
                                            const std::vector<Box>& blocks)>;

// A part of the world (World::part), from the same meshes BuildWorld reads: every fact of the
// whole world is found as BuildWorld finds it, and the part's task points and held triangles are
// the bits the whole world has. The blocks hold `block_size` points of the spatial order; with
// scene.max_edge, a point is a subdivision leaf, numbered as BuildWorld numbers them. `share`:
// about the fraction of the task points the part holds, which scene.max_edge's memory guard
// counts (with the whole world's sort keys), instead of every point as BuildWorld does.
World BuildWorldPart(const Scene& scene, std::vector<RawMesh> meshes,
                     const std::vector<std::string>& names, std::size_t block_size, double share,
                     const ChoosePart& choose);
World LoadWorldPart(const Scene& scene, std::size_t block_size, double share,
                    const ChoosePart& choose);

// Where each task point comes from: mesh[t], the index of its mesh in scene.mesh, and face[t],
// the index of its triangle in that mesh as read (before degenerate triangles were skipped and
// max_edge split them), for t < w.points.size().
void InputFacesOfPoints(const World& w, std::uint32_t* mesh, std::uint64_t* face);

// engine/README.md: the 1 → 4 split at edge midpoints, children (v0,m01,m20), (m01,v1,m12),
// (m20,m12,v2), (m01,m12,m20); `leaves` receives 9 doubles per leaf, depth-first.
void SubdivideTriangle(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge,
                       std::vector<double>& leaves);
// The Morton order of the task points' centroids within the box [lo, hi].
std::vector<std::uint32_t> SpatialOrder(const TaskPoints& points, const Vec3& lo, const Vec3& hi);

// SubdivisionLeafCount's answer when an edge stops halving before max_edge (max_edge below
// the precision of the coordinates): the recursion stops at a fixed depth.
inline constexpr std::uint64_t kSubdivisionRunaway = ~std::uint64_t{0};
// The leaves of SubdivideTriangle in exact arithmetic, 4^ceil(log2(L / max_edge)) for the
// longest edge L, in double (no recursion): what the guards read before counting.
double SubdivisionLeafEstimate(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge);
// Number of leaves SubdivideTriangle would make (for the size guard), early out beyond the
// guard, kSubdivisionRunaway when an edge stops halving.
std::uint64_t SubdivisionLeafCount(const Vec3& a, const Vec3& b, const Vec3& c, double max_edge);

}  // namespace flashcov
