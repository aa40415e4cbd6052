#include "engine/output/sensor_mesh.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <optional>

#include "engine/base/palette.h"
#include "sensors/error.h"
#include "sensors/measure.h"

namespace flashcov {

static_assert(std::endian::native == std::endian::little,
              "PLY output assumes a little-endian host");

TriangleMesh SensingRegionMesh(const SensingRegion& region, int rings, int segments) {
  FLASHCOV_CHECK(rings >= 2 && segments >= 3);
  // Half-extents of D_E about O_c along the sensor axes: the stretch of the direction sphere.
  Vec3 stretch;
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = Vec3::Unit(k);
    stretch[k] = std::max(ExitDistance(region, e), ExitDistance(region, -e));
  }
  TriangleMesh m;
  auto boundary_point = [&](const Vec3& unit_sphere) {
    const Vec3 v = stretch.cwiseProduct(unit_sphere).normalized();
    return Vec3(region.center + ExitDistance(region, v) * v);  // eq. 21: l_i along v
  };
  m.vertices.push_back(boundary_point(Vec3(0, 0, 1)));  // pole on the far side (+z)
  for (int j = 1; j < rings; ++j) {
    const double theta = kPi * j / rings;
    for (int k = 0; k < segments; ++k) {
      const double phi = 2 * kPi * k / segments;
      m.vertices.push_back(boundary_point(
          Vec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta))));
    }
  }
  m.vertices.push_back(boundary_point(Vec3(0, 0, -1)));  // near pole (−z)
  const auto top = 0u, bottom = static_cast<std::uint32_t>(m.vertices.size() - 1);
  auto ring = [&](int j, int k) {  // ring j ∈ [1, rings − 1], segment k (wraps)
    return static_cast<std::uint32_t>(1 + (j - 1) * segments + (k % segments));
  };
  for (int k = 0; k < segments; ++k) m.triangles.push_back({top, ring(1, k), ring(1, k + 1)});
  for (int j = 1; j + 1 < rings; ++j)
    for (int k = 0; k < segments; ++k) {
      m.triangles.push_back({ring(j, k), ring(j + 1, k), ring(j + 1, k + 1)});
      m.triangles.push_back({ring(j, k), ring(j + 1, k + 1), ring(j, k + 1)});
    }
  for (int k = 0; k < segments; ++k)
    m.triangles.push_back({bottom, ring(rings - 1, k + 1), ring(rings - 1, k)});
  return m;
}

std::string SensorsPly(const Scene& scene, const std::vector<SensorSpec>& sensors) {
  std::string all;
  SensorsPly(scene, sensors, [&](std::string_view chunk) { all += chunk; });
  return all;
}

void SensorsPly(const Scene& scene, const std::vector<SensorSpec>& sensors,
                const std::function<void(std::string_view)>& sink) {
  // One mesh per model in its sensor frame; each sensor's copy is made as it is written, so
  // that ten thousand sensors take the memory of their models, not of their meshes.
  std::vector<std::optional<TriangleMesh>> model_mesh(scene.models.size());
  std::size_t nv = 0, nf = 0;
  for (const SensorSpec& s : sensors) {
    std::optional<TriangleMesh>& m = model_mesh[s.model_index];
    if (!m) m = SensingRegionMesh(scene.geometry[s.model_index].region);
    nv += m->vertices.size();
    nf += m->triangles.size();
  }
  sink(
      "ply\nformat binary_little_endian 1.0\ncomment flashcov sensors: the effective sensing "
      "region D_E of each sensor, closed mesh, scene file coordinates\nelement vertex " +
      std::to_string(nv) +
      "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nproperty int sensor\nelement face " +
      std::to_string(nf) +
      "\nproperty list uchar int vertex_indices\nproperty int sensor\nend_header\n");
  constexpr std::size_t kVertexBytes = 3 * 8 + 3 + 4, kFaceBytes = 1 + 3 * 4 + 4;
  std::string buf;
  char* p = nullptr;
  auto put = [&p](const void* src, std::size_t bytes) {
    std::memcpy(p, src, bytes);
    p += bytes;
  };
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const TriangleMesh& m = *model_mesh[sensors[i].model_index];
    buf.resize(m.vertices.size() * kVertexBytes);
    p = buf.data();
    const Rgb c = SensorColour(i);
    const auto id = static_cast<std::int32_t>(i);
    // Sensor frame → file coordinates: r = R p_s + r_s (eq. 9 inverted).
    const Mat3 world_from_sensor = RotationFromEuler<double>(sensors[i].pose.euler);
    for (const Vec3& v_sensor : m.vertices) {
      const Vec3 v = world_from_sensor * v_sensor + sensors[i].pose.position;
      put(v.data(), 24);
      put(c.data(), 3);
      put(&id, 4);
    }
    sink(buf);
  }
  std::uint32_t base = 0;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const TriangleMesh& m = *model_mesh[sensors[i].model_index];
    buf.resize(m.triangles.size() * kFaceBytes);
    p = buf.data();
    const auto id = static_cast<std::int32_t>(i);
    for (const auto& t : m.triangles) {
      const unsigned char three = 3;
      put(&three, 1);
      for (std::uint32_t v : t) {
        const auto index = static_cast<std::int32_t>(base + v);
        put(&index, 4);
      }
      put(&id, 4);
    }
    sink(buf);
    base += static_cast<std::uint32_t>(m.vertices.size());
  }
}

}  // namespace flashcov
