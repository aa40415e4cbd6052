// Value types of the flash LiDAR model and its derived ranges (sensors/README.md, paper Section
// II). Everything in SI units (metres, seconds, radians); the scene parser converts from degrees
// and nanoseconds once.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "sensors/types.h"

namespace flashcov {

// Intrinsics of one sensor model (a `models.M` entry of the scene file).
struct SensorModel {
  std::string name;
  double receiver_fov_azimuth = 0;    // θ_d,a, full angle (rad), in (0, π)
  double receiver_fov_elevation = 0;  // θ_d,e, full angle (rad), in (0, π)
  // Emitter divergence θ_l,a, θ_l,e (full angles, rad); absent: D_2 is the whole space.
  std::optional<std::array<double, 2>> emitter_divergence;
  Vec3 emitter_baseline = Vec3::Zero();  // b, emitter origin in the sensor frame (m)
  Vec3 emitter_rotation =
      Vec3::Zero();  // R_l as Euler angles (η, ω, γ) in rad, sensors/README.md, "Euler convention"
  int width_px = 0;                          // w, pixel columns (azimuth, sensor +x)
  int height_px = 0;                         // h, pixel rows (elevation, sensor +y)
  double pulse_width_s = 0;                  // T_w
  std::optional<double> timer_resolution_s;  // τ, default T_w
  double nominal_range = 0;                  // z_n (m)
  double saturation_range = 0;               // z_b (m)
  double configuration_range = 0;            // z_w (m)
  std::optional<Vec3> center;                // O_c in the sensor frame; default on the axis
  int render_width_px = 0;                   // depth render grid; 0 = pixels
  int render_height_px = 0;
  int samples_per_pixel = 1;  // S x S sub-rays per depth pixel
};

enum class ViewAngleMode { kBoresight, kRay };

// Application parameters (the `application` section, plus the scene's two_sided).
struct Application {
  std::optional<double> required_resolution;  // R_d (m); absent: z_h = z_v = ∞
  double acceptable_view_angle = 0;           // θ_a (rad), in (0, π)
  double decay = 0.01;                        // μ > 0
  double coverage_floor = 1e-12;              // engine/README.md: C below this counts as 0
  ViewAngleMode view_angle = ViewAngleMode::kBoresight;
  bool two_sided = false;  // use |cos θ_t| (engine/README.md)
  bool occlusion_enabled = true;
  bool occlusion_emitter = false;  // the emitter-to-point segment must be free too
  double segment_margin = 1e-4;    // relative (no unit): the segment stops m L short of its end
};

// Derived ranges of a model under an application (sensors/README.md).
struct DerivedRanges {
  double R_c = 0;                 // depth resolution, eq. 3
  double z_e = 0;                 // pulse-width blind zone = R_c, eq. 4
  double z_min = 0;               // eq. 4
  double z_h = kInf, z_v = kInf;  // eq. 6 (read as sensors/README.md)
  double z_max = 0;               // eq. 5
  Vec3 center = Vec3::Zero();     // O_c, eq. 19
};

// eq. 1: R_h(z) = 2 z tan(θ_d,a / 2) / w.
double LateralResolutionH(double fov_azimuth, int width_px, double depth);
// eq. 2: R_v(z) = 2 z tan(θ_d,e / 2) / h.
double LateralResolutionV(double fov_elevation, int height_px, double depth);
// eq. 3: R_c = c max(T_w, τ) / 2.
double DepthResolution(double pulse_width_s, double timer_resolution_s);
// eq. 4: z_min = max(z_w, z_e, z_b).
double MinimumRange(double z_w, double z_e, double z_b);
// eq. 6 (sensors/README.md reading, diagonal): the depth at which eq. 1/2 reach R_d: R_d n / (2
// tan(θ/2)).
double ResolutionLimitedRange(double required_resolution, double fov, int pixels);
// eq. 5: z_max = min(z_n, z_h, z_v).
double MaximumRange(double z_n, double z_h, double z_v);

// Derives R_c, z_min, z_max, z_h, z_v and O_c. No validation (see ValidateModel).
DerivedRanges DeriveRanges(const SensorModel& model, const Application& app);

// Checks the intrinsics, the application and the non-empty sensing region: throws InputError
// naming `file` and the key under `key_prefix` (e.g. "models.vu8").
void ValidateModel(const SensorModel& model, const Application& app, const std::string& file,
                   const std::string& key_prefix);
void ValidateApplication(const Application& app, const std::string& file);

}  // namespace flashcov
