#include "engine/images/draw.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "sensors/error.h"

namespace flashcov::draw {

namespace {
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kMinFontScale = 0.25;  // below this Hershey text is unreadable
}  // namespace

cv::Size TextSize(const std::string& s, double scale, int thickness, int* baseline) {
  int b = 0;
  const cv::Size size = cv::getTextSize(s, kFont, scale, thickness, &b);
  if (baseline) *baseline = b;
  return size;
}

double FitScale(const std::string& s, double scale, int thickness, int max_width) {
  if (max_width <= 0) return scale;
  const int w = TextSize(s, scale, thickness).width;
  if (w <= max_width) return scale;
  // Hershey text width is proportional to the scale (thickness aside): one step, then trim.
  double fitted = std::max(kMinFontScale, scale * max_width / w);
  while (fitted > kMinFontScale && TextSize(s, fitted, thickness).width > max_width) fitted *= 0.95;
  return std::max(kMinFontScale, fitted);
}

int Text(cv::Mat& img, const std::string& s, cv::Point org, double scale, const cv::Scalar& colour,
         int thickness, int max_width) {
  const double fitted = FitScale(s, scale, thickness, max_width);
  cv::putText(img, s, org, kFont, fitted, colour, thickness, cv::LINE_AA);
  return TextSize(s, fitted, thickness).width;
}

double NiceFloor(double x) {
  FLASHCOV_CHECK(x > 0 && std::isfinite(x));
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x * (1 + 1e-12)) return m * p;
  return p;
}

double NiceStep(double span, int target) {
  if (!(span > 0) || !std::isfinite(span)) return 1.0;
  const double raw = span / std::max(1, target);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw * (1 - 1e-12)) return m * p;
  return 10 * p;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo)) {
    ticks.push_back(lo);
    return ticks;
  }
  const double step = NiceStep(hi - lo, target);
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0;; ++i) {
    const double t = first + i * step;
    if (t > hi + 1e-9 * step) break;
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

std::string FormatSignificant(double v, int significant, bool keep_zeros) {
  char buf[48];
  std::snprintf(buf, sizeof buf, keep_zeros ? "%#.*g" : "%.*g", std::clamp(significant, 1, 17), v);
  return buf;
}

int DigitsToSeparate(double lo, double hi, double step) {
  const double mag = std::max(std::abs(lo), std::abs(hi));
  if (!(step > 0) || !(mag > 0)) return 3;
  const int d = static_cast<int>(std::ceil(std::log10(mag / step) - 1e-9)) + 1;
  return std::clamp(d, 2, 10);
}

void ColourBar(cv::Mat& img, const cv::Rect& bar, const std::function<cv::Vec3b(double)>& colour_at,
               const std::vector<double>& tick_f, const std::vector<std::string>& labels,
               const Style& st, double font) {
  for (int r = 0; r < bar.height; ++r) {
    const double f = bar.height > 1 ? 1.0 - static_cast<double>(r) / (bar.height - 1) : 1.0;
    const cv::Vec3b c = colour_at(f);
    cv::line(img, {bar.x, bar.y + r}, {bar.x + bar.width - 1, bar.y + r},
             cv::Scalar(c[0], c[1], c[2]));
  }
  cv::rectangle(img, bar, kBlack, 1);
  const int thick = st.Thick();
  int baseline = 0;
  const int text_h = TextSize("0", font, thick, &baseline).height;
  for (std::size_t i = 0; i < tick_f.size(); ++i) {
    const int y = bar.y + static_cast<int>(std::lround((1.0 - tick_f[i]) * (bar.height - 1)));
    cv::line(img, {bar.x + bar.width, y}, {bar.x + bar.width + st.Px(5), y}, kBlack, thick);
    if (i < labels.size())
      Text(img, labels[i], {bar.x + bar.width + st.Px(8), y + text_h / 2}, font, kBlack, thick);
  }
}

void Swatch(cv::Mat& img, cv::Point top_left, int size, const cv::Scalar& fill) {
  const cv::Rect r(top_left.x, top_left.y, size, size);
  cv::rectangle(img, r, fill, cv::FILLED);
  cv::rectangle(img, r, kDarkGrey, 1);
}

std::string EncodePng(const cv::Mat& img) {
  std::vector<unsigned char> buf;
  // zlib level 3: on a 2048-px map 0.15 s and 12 % larger than level 6 (0.23 s); 9 takes 1.2 s.
  if (!cv::imencode(".png", img, buf, {cv::IMWRITE_PNG_COMPRESSION, 3}))
    throw std::runtime_error("PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

}  // namespace flashcov::draw
