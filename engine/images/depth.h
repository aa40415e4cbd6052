// Synthetic depth image of one sensor (sensors/README.md, "Depth image"; apps/README.md
// depth_<I>.png, .json, _preview.png).
//
// Pixel (i, j) of a W × H grid (the model's pixels, or its depth_render grid) looks along
// (tan(θ_d,a/2)(2(i+½)/W − 1), tan(θ_d,e/2)(2(j+½)/H − 1), 1) normalised, in the sensor frame
// (x right, y down, z forward: column 0 at −x, row 0, the image's top, at −y). With
// samples_per_pixel S the pixel casts S × S sub-rays at the centres of a regular sub-grid and
// keeps the smallest range among those that return (the first return). A sub-ray returns when
// its first hit lies in D_E; its range r (along the ray, from the receiver origin) is
// quantized to the timer bins, r_q = R_c ⌊r / R_c⌋, and the 16-bit PNG holds
// round(r_q / depth_scale), 0 for no return.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/world/scene.h"
#include "engine/world/task_points.h"
#include "occlusion/occlusion.h"

namespace flashcov {

inline constexpr double kDefaultDepthScale =
    0.001;  // m per PNG unit (sensors/README.md, "Depth image")

struct DepthImage {
  int sensor = 0;
  int width = 0, height = 0;                // render grid (px)
  int samples_per_pixel = 1;                // S
  double depth_scale = kDefaultDepthScale;  // m per PNG unit
  double R_c = 0, z_min = 0, z_max = 0;
  double max_range = 0;              // z_max sqrt(1 + tan²(θ_d,a/2) + tan²(θ_d,e/2))
  std::vector<double> range;         // r_q per pixel (m), row-major; 0 = no return
  std::vector<std::uint16_t> value;  // round(r_q / depth_scale); 0 = no return
  std::uint16_t At(int i, int j) const { return value[static_cast<std::size_t>(j) * width + i]; }
  double RangeAt(int i, int j) const { return range[static_cast<std::size_t>(j) * width + i]; }
};

// The unit direction (sensor frame) through image position (col, row) in pixel units of a
// width × height grid: the centre of pixel (i, j) is (i + ½, j + ½).
Vec3 DepthRayDirection(double tan_half_az, double tan_half_el, int width, int height, double col,
                       double row);
// The depth scale: 0.001 m unless max_range / 0.001 > 65535, then the smallest of
// 0.002, 0.005, 0.01, 0.02, ... (1, 2, 5 × 10^k m) for which max_range fits.
double DepthScaleFor(double max_range);

// Renders sensor `sensor` of scene.sensors. `sensor` must be in range (the app checks it).
DepthImage RenderDepth(const Scene& scene, const World& world, const RayScene& rays, int sensor);

std::string DepthPng(const DepthImage& image);  // 16-bit grey PNG
// The sidecar: depth_scale, R_c, width, height, sensor, model, receiver_fov_deg, position,
// rotation_deg (file coordinates), z_min, z_max, and the conventions.
std::string DepthJson(const Scene& scene, const DepthImage& image);
// A colour-mapped preview with a legend in metres; no-return pixels black; tiny grids are
// upscaled (nearest) and, when the cells are large enough, labelled with their range.
std::string DepthPreviewPng(const Scene& scene, const DepthImage& image, const std::string& title);

}  // namespace flashcov
