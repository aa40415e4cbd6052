// sensors.ply (apps/README.md): each sensor's effective sensing region D_E (sensors/README.md) as a
// closed triangle mesh in the scene file's coordinates, coloured per sensor (the heatmap's
// colours).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/world/scene.h"
#include "sensors/region.h"

namespace flashcov {

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  // counter-clockwise seen from outside
};

// The boundary of D_E in the sensor frame, sampled radially from O_c: a UV sphere of directions
// (poles on the boresight), each vertex at O_c + l_i(v) v with l_i the exit distance of eq. 21.
// The directions are those of a unit sphere stretched by D_E's half-extents about O_c, so that
// a thin region (the VU8's 3° elevation) is sampled evenly. Closed, 2-manifold, outward
// winding (D_E is convex, so star-shaped about O_c).
TriangleMesh SensingRegionMesh(const SensingRegion& region, int rings = 48, int segments = 96);

// Binary little-endian PLY: vertex x, y, z (double, file coordinates), red, green, blue, sensor;
// face vertex_indices, sensor. One closed mesh per sensor.
std::string SensorsPly(const Scene& scene, const std::vector<SensorSpec>& sensors);
// The same bytes, handed to `sink` a sensor at a time.
void SensorsPly(const Scene& scene, const std::vector<SensorSpec>& sensors,
                const std::function<void(std::string_view)>& sink);

}  // namespace flashcov
