// Setups that look wrong before any evaluation (apps/README.md, "Setup summary and warnings"):
// the world's extent, triangle count, area and up axis, and one warning line per suspicion.
// A warning never stops a run: a tall tower is a valid mesh, a sensor in a tunnel may be meant.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"

namespace flashcov {

// Units look like centimetres or millimetres read as metres when the mesh is wider than this
// and taller than kSuspectHeight (no city is 10 km wide with 1 km buildings).
inline constexpr double kSuspectWidth = 10e3;  // m
inline constexpr double kSuspectHeight = 1e3;  // m

struct SetupCheck {
  Vec3 min = Vec3::Zero(), max = Vec3::Zero();  // file coordinates of the kept triangles
  std::size_t triangles = 0;                    // kept (the BVH's)
  std::size_t task_points = 0;
  double area = 0;  // m², of the task points
  UpAxis up_axis = UpAxis::kZ;
  bool sensors_checked = false;  // false without sensors (their warnings were not looked for)
  bool rays_checked = false;     // false without a BVH or with two_sided (winding unknown)
  std::vector<std::string> warnings;

  Vec3 Extent() const { return max - min; }
  // "mesh: 812 x 640 x 45.2 m (x, y, z), from [...] to [...]; 2894581 triangles, 1.23 km²,
  // up axis z".
  std::string Summary() const;
};

// The checks, each one line when it fires:
// - the vertical extent exceeds both horizontal ones (a Y-up mesh read as Z-up, or the reverse);
// - units that look like centimetres or millimetres (wider than kSuspectWidth and taller than
//   kSuspectHeight);
// - no task point centroid lies in any sensor's sensing region D_E (eq. 18, occlusion aside);
// - with `rays` and consistent winding (not two_sided): a sensor whose rays in 14 directions
//   all meet the back of a triangle (inside a closed building), or whose upward ray meets the
//   underside of an upward-facing surface (below the ground or a roof above it).
// Under mpirun each process holds a part of the world (World::part) and checks it; these combine
// the parts' answers, the same on every process.
struct SetupProbe {
  float t = std::numeric_limits<float>::infinity();  // the first hit's distance (none: inf)
  bool back = false;                                 // it meets the back of its triangle
  bool faces_up = false;                             // its triangle faces up
};
struct SetupCombine {
  std::function<double(double)> sum;  // the sum of every part's value
  std::function<bool(bool)> any;      // whether any part's value is true
  // Per probe, the nearest of every part's hits.
  std::function<std::vector<SetupProbe>(const std::vector<SetupProbe>&)> nearest;
};
SetupCheck CheckSetup(const Scene& scene, const World& world, const RayScene* rays,
                      const SetupCombine* combine = nullptr);

}  // namespace flashcov
