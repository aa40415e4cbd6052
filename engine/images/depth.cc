#include "engine/images/depth.h"

#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "engine/base/json.h"
#include "engine/base/limits.h"
#include "engine/base/parallel.h"
#include "engine/images/draw.h"
#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/region.h"

namespace flashcov {

namespace {

constexpr double kMaxPngValue = 65535;
constexpr std::size_t kRowsPerBlock = 4;  // render rows per parallel block (fixed)
// A range recomputed in double from the hit triangle's plane is kept when it agrees with
// Embree's float t to this relative tolerance (else the float t stands).
constexpr double kRefineTolerance = 1e-4;
// Preview: grids smaller than this are upscaled (nearest) to about this many pixels.
constexpr int kPreviewTargetWidth = 640, kPreviewTargetHeight = 480;
constexpr int kCellLabelMinWidth = 56;  // px per cell from which each cell shows its range
constexpr int kGridLineMinCell = 8;     // px per cell from which cells get a border
// Memory of a depth render: per pixel the range and the value, the 16-bit PNG (rows and
// encoded bytes) and the preview (RGB rows and encoded bytes); per sub-ray of the rows a
// thread renders at once, its ray, sensor-frame direction and hit.
constexpr double kBytesPerDepthPixel =
    sizeof(double) + sizeof(std::uint16_t) + 2 * sizeof(std::uint16_t) + 2 * 3;
constexpr double kBytesPerSubRay = sizeof(Ray) + sizeof(Vec3) + sizeof(Hit);

// Refuses (InputError naming the model's depth_render, or pixels where it has none) a render
// grid whose memory is over the budget, before anything is allocated.
void RequireDepthMemory(const Scene& scene, const SensorModel& model, std::size_t width,
                        std::size_t height, int samples) {
  const double pixels = static_cast<double>(width) * static_cast<double>(height);
  const double threads = tbb::this_task_arena::max_concurrency();
  const double sub_rays = threads * kRowsPerBlock * static_cast<double>(width) * samples * samples;
  const bool own_grid = model.render_width_px > 0;
  const std::string key = "models." + model.name + (own_grid ? ".depth_render" : ".pixels");
  RequireMemory(scene.FileName(), key,
                std::string(own_grid ? "depth_render [" : "pixels [") + std::to_string(width) +
                    ", " + std::to_string(height) + "] with " + std::to_string(samples) + " x " +
                    std::to_string(samples) + " samples per pixel",
                pixels * kBytesPerDepthPixel + sub_rays * kBytesPerSubRay);
}

std::string Printf(const char* fmt, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

}  // namespace

Vec3 DepthRayDirection(double tan_half_az, double tan_half_el, int width, int height, double col,
                       double row) {
  // sensors/README.md, "Depth image": (tan(θ_d,a/2)(2u − 1), tan(θ_d,e/2)(2v − 1), 1), u = col / W,
  // v = row / H.
  return Vec3(tan_half_az * (2.0 * col / width - 1.0), tan_half_el * (2.0 * row / height - 1.0),
              1.0)
      .normalized();
}

double DepthScaleFor(double max_range) {
  if (max_range / kDefaultDepthScale <= kMaxPngValue) return kDefaultDepthScale;
  for (double decade = kDefaultDepthScale;; decade *= 10)
    for (double m : {2.0, 5.0, 10.0})
      if (max_range / (m * decade) <= kMaxPngValue) return m * decade;
}

DepthImage RenderDepth(const Scene& scene, const World& world, const RayScene& rays, int sensor) {
  FLASHCOV_CHECK(sensor >= 0 && sensor < static_cast<int>(scene.sensors.size()));
  const SensorSpec& spec = scene.sensors[sensor];
  const SensorModel& model = scene.models[spec.model_index];
  const DerivedRanges& ranges = scene.ranges[spec.model_index];
  const SensingRegion& region = scene.geometry[spec.model_index].region;

  DepthImage img;
  img.sensor = sensor;
  img.width = model.render_width_px > 0 ? model.render_width_px : model.width_px;
  img.height = model.render_height_px > 0 ? model.render_height_px : model.height_px;
  img.samples_per_pixel = std::max(1, model.samples_per_pixel);
  img.R_c = ranges.R_c;
  img.z_min = ranges.z_min;
  img.z_max = ranges.z_max;
  const double ta = region.tan_half_az, te = region.tan_half_el;
  img.max_range = ranges.z_max * std::sqrt(1 + ta * ta + te * te);
  img.depth_scale = DepthScaleFor(img.max_range);
  const std::size_t W = static_cast<std::size_t>(img.width),
                    H = static_cast<std::size_t>(img.height);
  const int S = img.samples_per_pixel;
  RequireDepthMemory(scene, model, W, H, S);
  img.range.assign(W * H, 0.0);
  img.value.assign(W * H, 0);

  Pose local = spec.pose;
  local.position = world.ToLocal(spec.pose.position);
  const SensorFrameT<double> frame = MakeSensorFrame<double>(local);
  const Vec3& origin = frame.position;

  ParallelForBlocks(BlockCount(H, kRowsPerBlock), [&](std::size_t block) {
    const std::size_t j0 = block * kRowsPerBlock, j1 = std::min(H, j0 + kRowsPerBlock);
    const std::size_t per_pixel = static_cast<std::size_t>(S) * S;
    std::vector<Ray> batch((j1 - j0) * W * per_pixel);
    std::vector<Vec3> dir_sensor(batch.size());
    std::vector<Hit> hits(batch.size());
    std::size_t n = 0;
    for (std::size_t j = j0; j < j1; ++j)
      for (std::size_t i = 0; i < W; ++i)
        for (int b = 0; b < S; ++b)
          for (int a = 0; a < S; ++a, ++n) {
            // Sub-ray (a, b) at the centre of its cell of the S × S sub-grid.
            const Vec3 d = DepthRayDirection(ta, te, img.width, img.height, i + (a + 0.5) / S,
                                             j + (b + 0.5) / S);
            dir_sensor[n] = d;
            const Vec3 dw = frame.world_from_sensor * d;
            Ray& r = batch[n];
            for (int k = 0; k < 3; ++k) {
              r.org[k] = static_cast<float>(origin[k]);
              r.dir[k] = static_cast<float>(dw[k]);
            }
            // Nothing beyond the far face of D_E can return (z = z_max at range z_max / d_z).
            r.tfar = static_cast<float>(ranges.z_max / d.z() * (1 + 1e-6) + 1e-3);
          }
    rays.Intersect(batch.data(), batch.size(), hits.data());
    n = 0;
    for (std::size_t j = j0; j < j1; ++j)
      for (std::size_t i = 0; i < W; ++i) {
        double first = kInf;
        for (std::size_t s = 0; s < per_pixel; ++s, ++n) {
          const Hit& hit = hits[n];
          if (hit.prim == kNoHit) continue;
          // The range in double from the hit triangle's plane (Embree's t is float).
          double r = hit.t;
          const Vec3 dw = frame.world_from_sensor * dir_sensor[n];
          const std::uint32_t* tri = &world.triangles[3 * static_cast<std::size_t>(hit.prim)];
          const Vec3 v0 = world.LocalVertex(tri[0]);
          const Vec3 nrm = (world.LocalVertex(tri[1]) - v0).cross(world.LocalVertex(tri[2]) - v0);
          const double den = nrm.dot(dw);
          if (den != 0) {
            const double refined = nrm.dot(v0 - origin) / den;
            if (std::isfinite(refined) && std::abs(refined - r) <= kRefineTolerance * (1 + r))
              r = refined;
          }
          // A return needs the hit in D_E (sensor frame: the receiver sits at the origin).
          if (InSensingRegion(region, r * dir_sensor[n])) first = std::min(first, r);
        }
        if (!std::isfinite(first)) continue;
        const double r_q =
            img.R_c * std::floor(first / img.R_c);  // timer bins (sensors/README.md, "Depth image")
        const std::size_t pixel = j * W + i;
        img.range[pixel] = r_q;
        img.value[pixel] =
            static_cast<std::uint16_t>(std::min(kMaxPngValue, std::round(r_q / img.depth_scale)));
      }
  });
  return img;
}

std::string DepthPng(const DepthImage& image) {
  cv::Mat m(image.height, image.width, CV_16UC1);
  for (int j = 0; j < image.height; ++j)
    for (int i = 0; i < image.width; ++i) m.at<std::uint16_t>(j, i) = image.At(i, j);
  return draw::EncodePng(m);
}

std::string DepthJson(const Scene& scene, const DepthImage& image) {
  const SensorSpec& s = scene.sensors[image.sensor];
  const SensorModel& m = scene.models[s.model_index];
  int returns = 0;
  for (std::uint16_t v : image.value) returns += v > 0;
  JsonWriter w;
  w.BeginObject();
  w.Key("depth_scale").Number(image.depth_scale);
  w.Key("R_c").Number(image.R_c);
  w.Key("width").Int(image.width);
  w.Key("height").Int(image.height);
  w.Key("sensor").Int(image.sensor);
  w.Key("model").String(m.name);
  const double fov[2] = {RadToDeg(m.receiver_fov_azimuth), RadToDeg(m.receiver_fov_elevation)};
  w.Key("receiver_fov_deg").NumberArray(fov, 2);
  w.Key("position").NumberArray(s.pose.position.data(), 3);
  const Vec3 deg = s.pose.euler * (180.0 / kPi);
  w.Key("rotation_deg").NumberArray(deg.data(), 3);
  w.Key("z_min").Number(image.z_min);
  w.Key("z_max").Number(image.z_max);
  w.Key("max_range").Number(image.max_range);
  w.Key("samples_per_pixel").Int(image.samples_per_pixel);
  const double pixels[2] = {static_cast<double>(m.width_px), static_cast<double>(m.height_px)};
  w.Key("sensor_pixels").NumberArray(pixels, 2);
  w.Key("returns").Int(returns);
  w.Key("no_return_value").Int(0);
  w.Key("value").String(
      "round(r_q / depth_scale), r_q = R_c * floor(r / R_c), r = range along "
      "the pixel's ray from the receiver origin (m), the smallest over the "
      "pixel's sub-rays that return; 0 = no return");
  w.Key("pixel_direction")
      .String(
          "sensor frame (x right, y down, z forward = boresight): normalize(tan(fov_a/2) * (2 * (i "
          "+ 0.5) / width - 1), tan(fov_e/2) * (2 * (j + 0.5) / height - 1), 1); column i = 0 at "
          "-x, "
          "row j = 0 (top of the image) at -y; sub-rays at the centres of an S x S sub-grid");
  w.Key("pose").String(
      "world = R p_sensor + position, R = Rz(gamma) Ry(omega) Rx(eta) of "
      "rotation_deg = [eta, omega, gamma]; scene file coordinates");
  w.EndObject();
  return w.str();
}

namespace {

// Near = warm (red), far = cool (blue): turbo reversed, f = 0 at the nearest range shown.
cv::Vec3b DepthColour(double f) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int k = 0; k < 256; ++k) ramp.at<std::uint8_t>(0, k) = static_cast<std::uint8_t>(255 - k);
    cv::Mat coloured;
    cv::applyColorMap(ramp, coloured, cv::COLORMAP_TURBO);
    return coloured;
  }();
  // The middle 80 % of turbo: its ends are nearly black, the colour of "no return".
  const int k = std::clamp(static_cast<int>(std::lround((0.1 + 0.8 * f) * 255)), 0, 255);
  return lut.at<cv::Vec3b>(0, k);
}

}  // namespace

std::string DepthPreviewPng(const Scene& scene, const DepthImage& image, const std::string& title) {
  const SensorSpec& s = scene.sensors[image.sensor];
  const SensorModel& m = scene.models[s.model_index];
  const int W = image.width, H = image.height;
  const int cell =
      std::max(1, std::min((kPreviewTargetWidth + W - 1) / W, (kPreviewTargetHeight + H - 1) / H));
  const int img_w = W * cell, img_h = H * cell;
  const draw::Style st{std::clamp(img_w / 1024.0, 1.0, 2.0)};
  const int left = st.Px(16), top = st.Px(64), right = st.Px(250), bottom = st.Px(40);
  const int panel_h = std::max(img_h, st.Px(260));
  cv::Mat canvas(top + panel_h + bottom, left + img_w + right, CV_8UC3, draw::kWhite);

  std::set<double> distinct;
  double lo = kInf, hi = -kInf;
  int returns = 0;
  for (double r : image.range)
    if (r > 0) lo = std::min(lo, r), hi = std::max(hi, r), distinct.insert(r), ++returns;
  auto colour_of = [&](double r) { return DepthColour(hi > lo ? (r - lo) / (hi - lo) : 0.0); };
  cv::Mat view = canvas(cv::Rect(left, top, img_w, img_h));
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const double r = image.RangeAt(i, j);
      const cv::Vec3b c = r > 0 ? colour_of(r) : cv::Vec3b(0, 0, 0);
      view(cv::Rect(i * cell, j * cell, cell, cell)).setTo(cv::Scalar(c[0], c[1], c[2]));
    }
  if (cell >= kGridLineMinCell) {
    for (int i = 0; i <= W; ++i)
      cv::line(view, {std::min(i * cell, img_w - 1), 0}, {std::min(i * cell, img_w - 1), img_h - 1},
               cv::Scalar(128, 128, 128), 1);
    for (int j = 0; j <= H; ++j)
      cv::line(view, {0, std::min(j * cell, img_h - 1)}, {img_w - 1, std::min(j * cell, img_h - 1)},
               cv::Scalar(128, 128, 128), 1);
  }
  if (cell >= kCellLabelMinWidth) {
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const double r = image.RangeAt(i, j);
        const std::string label = r > 0 ? Printf("%.3f m", r) : "none";
        const cv::Vec3b c = r > 0 ? colour_of(r) : cv::Vec3b(0, 0, 0);
        const bool dark = 0.114 * c[0] + 0.587 * c[1] + 0.299 * c[2] < 128;
        const int tw = draw::TextSize(label, st.Font(0.42), st.Thick(1)).width;
        draw::Text(canvas, label,
                   {left + i * cell + std::max(st.Px(2), (cell - tw) / 2),
                    top + j * cell + cell / 2 + st.Px(5)},
                   st.Font(0.42), dark ? draw::kWhite : draw::kBlack, st.Thick(1), cell - st.Px(4));
      }
  }
  cv::rectangle(canvas, cv::Rect(left - 1, top - 1, img_w + 2, img_h + 2), draw::kDarkGrey, 1);

  const int text_w = canvas.cols - 2 * left;
  draw::Text(
      canvas,
      Printf("%s | depth image of sensor %d (%s): %d x %d px, %d x %d rays per px", title.c_str(),
             image.sensor, m.name.c_str(), W, H, image.samples_per_pixel, image.samples_per_pixel),
      {left, st.Px(26)}, st.Font(0.6), draw::kBlack, st.Thick(1.5), text_w);
  draw::Text(canvas,
             Printf("r_q = R_c floor(r / R_c): the range lies in [r_q, r_q + R_c), R_c = %.4g m | "
                    "z_min %.4g m, z_max %.4g m | %d of %d px return | PNG unit %.4g m",
                    image.R_c, image.z_min, image.z_max, returns, W * H, image.depth_scale),
             {left, st.Px(52)}, st.Font(0.45), draw::kBlack, st.Thick(1.1), text_w);

  // Legend: colour bar in metres (ticks at each value when there are few), no-return swatch.
  const int px0 = left + img_w + st.Px(24);
  const int panel_w = canvas.cols - px0 - st.Px(8);
  int y = top + st.Px(14);
  draw::Text(canvas, "range r_q (m)", {px0, y}, st.Font(0.52), draw::kBlack, st.Thick(1.5),
             panel_w);
  y += st.Px(24);
  if (returns > 0) {
    std::vector<double> values;
    constexpr std::size_t kMaxListed = 8;
    if (distinct.size() <= kMaxListed)
      values.assign(distinct.begin(), distinct.end());
    else
      for (int k = 0; k <= 4; ++k) values.push_back(k == 4 ? hi : lo + (hi - lo) * k / 4);
    std::vector<double> f;
    std::vector<std::string> labels;
    const int bar_h = std::clamp(panel_h - st.Px(90), st.Px(100), st.Px(300));
    int last_y = -1000000;
    for (double v : values) {
      const double fv = hi > lo ? (v - lo) / (hi - lo) : 0.5;
      const int ty = static_cast<int>((1 - fv) * bar_h);
      if (std::abs(ty - last_y) < st.Px(14) && v != values.back()) continue;  // would overlap
      f.push_back(fv);
      labels.push_back(Printf("%.3f", v));
      last_y = ty;
    }
    draw::ColourBar(
        canvas, cv::Rect(px0, y, st.Px(22), bar_h), [&](double fv) { return DepthColour(fv); }, f,
        labels, st, st.Font(0.45));
    y += bar_h + st.Px(14);
  }
  draw::Swatch(canvas, {px0, y}, st.Px(16), draw::kBlack);
  draw::Text(canvas, "no return (PNG value 0)", {px0 + st.Px(24), y + st.Px(14)}, st.Font(0.45),
             draw::kBlack, st.Thick(1), panel_w - st.Px(24));
  draw::Text(canvas,
             Printf("column 0 = sensor -x (left), row 0 = -y (top) | each cell = one pixel%s",
                    cell > 1 ? Printf(", shown %d x enlarged", cell).c_str() : ""),
             {left, top + panel_h + st.Px(26)}, st.Font(0.4), draw::kDarkGrey, st.Thick(1), text_w);
  return draw::EncodePng(canvas);
}

}  // namespace flashcov
