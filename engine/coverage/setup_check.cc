#include "engine/coverage/setup_check.h"

#include <atomic>
#include <cmath>
#include <cstdio>

#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "sensors/region.h"

namespace flashcov {

namespace {

std::string Metres(double x) {
  char buf[48];
  if (std::abs(x) >= 1e4)
    std::snprintf(buf, sizeof buf, "%.1f km", x / 1e3);
  else
    std::snprintf(buf, sizeof buf, "%.4g m", x);  // no exponent below 10 km
  return buf;
}

// An extent of the summary: 4 significant digits, whole metres from 10 km (no exponent).
std::string ExtentText(double x) {
  char buf[48];
  std::snprintf(buf, sizeof buf, std::abs(x) >= 1e4 ? "%.0f" : "%.4g", x);
  return buf;
}

std::string G(double x, int digits = 6) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

std::string Point(const Vec3& p) {
  return "[" + G(p.x(), 9) + ", " + G(p.y(), 9) + ", " + G(p.z(), 9) + "]";
}

// Whether any task point's centroid lies in the D_E of any sensor (parallel, stops early).
bool AnyPointInReach(const Scene& scene, const World& world) {
  const std::vector<PlacedSensor> placed = PlaceSensors(scene.sensors, world);
  std::vector<SensorFrameT<double>> frames;
  for (const PlacedSensor& s : placed) frames.push_back(MakeSensorFrame<double>(s.pose));
  const TaskPoints& tp = world.points;
  constexpr std::size_t kBlock = 4096;
  std::atomic<bool> found{false};
  ParallelForBlocks(BlockCount(tp.size(), kBlock), [&](std::size_t b) {
    const std::size_t end = std::min(tp.size(), (b + 1) * kBlock);
    for (std::size_t t = b * kBlock; t < end && !found.load(std::memory_order_relaxed); ++t)
      for (std::size_t i = 0; i < placed.size(); ++i) {
        const SensingRegion& r = scene.geometry[placed[i].model].region;
        if (InSensingRegion(r, SensorFromWorld(frames[i], tp.Centroid(t)))) {
          found = true;
          break;
        }
      }
  });
  return found;
}

// The unit normal (right-hand rule) of kept triangle `prim`, local frame.
Vec3 TriangleNormal(const World& w, std::uint32_t prim) {
  const Vec3 a = w.LocalVertex(w.triangles[3 * prim]);
  const Vec3 b = w.LocalVertex(w.triangles[3 * prim + 1]);
  const Vec3 c = w.LocalVertex(w.triangles[3 * prim + 2]);
  return (b - a).cross(c - a).normalized();
}

// The 6 axes and 8 diagonals: no closed building lets all of them out. kUp is +Z's index.
constexpr std::size_t kUp = 4;
std::vector<Vec3> ProbeDirections() {
  std::vector<Vec3> d = {Vec3::UnitX(),  -Vec3::UnitX(), Vec3::UnitY(),
                         -Vec3::UnitY(), Vec3::UnitZ(),  -Vec3::UnitZ()};
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      for (int sz : {-1, 1}) d.push_back(Vec3(sx, sy, sz).normalized());
  return d;
}

// The 14 probes of sensor `i` at local position `p`: the first hit of each direction.
void ProbeSensor(const World& w, const RayScene& rays, const Vec3& p, SetupProbe* out) {
  const std::vector<Vec3> dirs = ProbeDirections();
  std::vector<Ray> batch(dirs.size());
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      batch[k].org[c] = static_cast<float>(p[c]);
      batch[k].dir[c] = static_cast<float>(dirs[k][c]);
    }
    batch[k].tfar = std::numeric_limits<float>::infinity();
  }
  std::vector<Hit> hits(dirs.size());
  rays.Intersect(batch.data(), batch.size(), hits.data());
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    if (hits[k].prim == kNoHit) continue;
    const Vec3 n = TriangleNormal(w, hits[k].prim);
    out[k] = SetupProbe{hits[k].t, n.dot(dirs[k]) > 0, n.z() > 0};
  }
}

// The warning about sensor `i` at `file_position` from its probes, or "".
std::string SensorPlacementWarning(std::size_t i, const SetupProbe* probes,
                                   const Vec3& file_position) {
  const std::size_t n_dirs = ProbeDirections().size();
  std::size_t backs = 0;
  for (std::size_t k = 0; k < n_dirs; ++k) backs += probes[k].back;
  const std::string where = "sensor " + std::to_string(i) + " at " + Point(file_position);
  if (backs == n_dirs)
    return where +
           " stands inside a closed mesh (a building?): its rays in all 14 directions meet the "
           "inside of a surface";
  const SetupProbe& up = probes[kUp];
  if (up.t < std::numeric_limits<float>::infinity() && up.faces_up)
    return where + " stands below the surface above it (ground or roof " + Metres(up.t) +
           " higher, facing up): is its z right?";
  return "";
}

}  // namespace

std::string SetupCheck::Summary() const {
  const Vec3 e = Extent();
  char area_text[48];
  if (area >= 1e6)
    std::snprintf(area_text, sizeof area_text, "%.3g km²", area / 1e6);
  else
    std::snprintf(area_text, sizeof area_text, area >= 100 ? "%.0f m²" : "%.3g m²", area);
  return "mesh: " + ExtentText(e.x()) + " x " + ExtentText(e.y()) + " x " + ExtentText(e.z()) +
         " m (x, y, z) from " + Point(min) + " to " + Point(max) + "; " +
         std::to_string(triangles) + " triangles, " + std::to_string(task_points) +
         " task points, " + area_text + ", up axis " + (up_axis == UpAxis::kZ ? "z" : "y");
}

SetupCheck CheckSetup(const Scene& scene, const World& world, const RayScene* rays,
                      const SetupCombine* combine) {
  SetupCheck c;
  c.min = world.ToFile(world.bounds_min);
  c.max = world.ToFile(world.bounds_max);
  c.triangles = world.part ? world.part->total_triangles : world.TriangleCount();
  c.task_points = world.part ? world.part->total_points : world.points.size();
  const TaskPoints& tp = world.points;
  for (std::size_t t = 0; t < tp.size(); ++t) c.area += tp.area[t];
  if (combine) c.area = combine->sum(c.area);
  c.up_axis = scene.up_axis;

  const Vec3 e = c.Extent();
  if (e.z() > e.x() && e.z() > e.y()) {
    const char* other = scene.up_axis == UpAxis::kZ ? "y" : "z";
    c.warnings.push_back("the mesh is taller (z " + Metres(e.z()) + ") than it is wide (x " +
                         Metres(e.x()) + ", y " + Metres(e.y()) + "): a mesh with " + other +
                         " up read with up_axis " + (scene.up_axis == UpAxis::kZ ? "z" : "y") +
                         "? (scene.up_axis: " + other + ")");
  }
  if (std::max(e.x(), e.y()) > kSuspectWidth && e.z() > kSuspectHeight)
    c.warnings.push_back("the mesh is " + Metres(std::max(e.x(), e.y())) + " wide and " +
                         Metres(e.z()) +
                         " tall: centimetres or millimetres read as metres? (scene.scale: 0.01 "
                         "for cm, 0.001 for mm)");

  if (!scene.sensors.empty()) {
    c.sensors_checked = true;
    bool in_reach = AnyPointInReach(scene, world);
    if (combine) in_reach = combine->any(in_reach);
    if (!in_reach)
      c.warnings.push_back(
          "no task point lies within any sensor's reach (its sensing region D_E): every "
          "coverage will be 0; check the sensors' positions, rotations and z_max");
    if (rays && !scene.app.two_sided) {
      c.rays_checked = true;
      const std::size_t n_dirs = ProbeDirections().size();
      std::vector<SetupProbe> probes(scene.sensors.size() * n_dirs);
      for (std::size_t i = 0; i < scene.sensors.size(); ++i)
        ProbeSensor(world, *rays, world.ToLocal(scene.sensors[i].pose.position),
                    &probes[i * n_dirs]);
      if (combine) probes = combine->nearest(probes);
      for (std::size_t i = 0; i < scene.sensors.size(); ++i) {
        std::string w =
            SensorPlacementWarning(i, &probes[i * n_dirs], scene.sensors[i].pose.position);
        if (!w.empty()) c.warnings.push_back(std::move(w));
      }
    }
  }
  return c;
}

}  // namespace flashcov
