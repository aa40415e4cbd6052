// Eigen aliases, named component indices and physical constants shared by every layer.
// sensors/README.md "Units": metres, seconds and radians everywhere inside the code.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>

namespace flashcov {

template <class T>
using Vec3T = Eigen::Matrix<T, 3, 1>;
template <class T>
using Mat3T = Eigen::Matrix<T, 3, 3>;
using Vec3 = Vec3T<double>;
using Mat3 = Mat3T<double>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// Pose components q = [x, y, z, eta, omega, gamma] (sensors/README.md, "Euler convention", eq. 7).
enum PoseIndex : int { kX = 0, kY = 1, kZ = 2, kEta = 3, kOmega = 4, kGamma = 5 };
inline constexpr const char* kPoseComponentNames[6] = {"x", "y", "z", "eta", "omega", "gamma"};

inline constexpr double kSpeedOfLight =
    299'792'458.0;  // m/s, sensors/README.md (not the paper's 3e8)
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kPi = std::numbers::pi;
inline constexpr double kFloatEpsilon =
    1.0 / (1 << 23);  // 2^-23, sensors/README.md, "Self-occlusion margin"
// The grazing floor of the visibility tests: cos θ ≥ 0.05 (θ ≤ 87.1°). Where a segment meets a
// surface at angle θ to its normal, a float32 rounding of the crossing's height moves the
// crossing along the segment by that rounding / cos θ. The self-occlusion margin caps that
// growth at 1 / 0.05 = 20 times its head-on size, and a blocker's re-check takes no crossing
// more grazing than the floor (occlusion/README.md, "Blockers").
inline constexpr double kGrazingCosFloor = 0.05;

inline constexpr double DegToRad(double deg) {
  return deg * (kPi / 180.0);
}
inline constexpr double RadToDeg(double rad) {
  return rad * (180.0 / kPi);
}
inline constexpr double NsToSeconds(double ns) {
  return ns * 1e-9;
}

}  // namespace flashcov
