// Drawing helpers shared by flashcov's images (heatmap, depth preview, optimization plots):
// text that fits, colour bars, legend swatches, round tick values, PNG encoding. Internal to
// engine/'s image files, the only place OpenCV is used (a habit of the code base: heavy
// dependencies at the edges).
#pragma once

#include <algorithm>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "engine/base/palette.h"

namespace flashcov::draw {

inline cv::Scalar Bgr(const Rgb& c) {
  return cv::Scalar(c[2], c[1], c[0]);
}
inline cv::Vec3b Bgr3(const Rgb& c) {
  return cv::Vec3b(c[2], c[1], c[0]);
}

inline const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255), kDarkGrey(80, 80, 80),
    kGridGrey(225, 225, 225);

// Decoration sizes scale with the image: `u` multiplies every length and font (1 for a map of
// about 1000 px, 2 for 2048 px).
struct Style {
  double u = 1;
  int Px(double base) const { return std::max(1, static_cast<int>(base * u + 0.5)); }
  int Thick(double base = 1) const { return std::max(1, static_cast<int>(base * u + 0.5)); }
  double Font(double base) const { return base * u; }
};

// Text in the Hershey simplex font (ASCII). `org` is the left end of the baseline. When
// `max_width` > 0 the font shrinks until the text fits. Returns the width drawn.
int Text(cv::Mat& img, const std::string& s, cv::Point org, double scale, const cv::Scalar& colour,
         int thickness, int max_width = 0);
cv::Size TextSize(const std::string& s, double scale, int thickness, int* baseline = nullptr);
// The largest font scale ≤ `scale` at which `s` is at most `max_width` px wide.
double FitScale(const std::string& s, double scale, int thickness, int max_width);

// "Round" numbers: the step of about `target` intervals over [lo, hi] among 1, 2, 5 × 10^k, and
// the multiples of it inside [lo, hi].
double NiceStep(double span, int target);
std::vector<double> NiceTicks(double lo, double hi, int target);
// The largest 1, 2, 5 × 10^k not above x (x > 0).
double NiceFloor(double x);

// A number with `significant` digits, without trailing zeros ("0.9", "0.925", "1.2e+04"), or
// with them when `keep_zeros` ("0.900", "1.000": the label shows its precision).
std::string FormatSignificant(double v, int significant, bool keep_zeros = false);
// The significant digits that tell apart values `step` apart around max(|lo|, |hi|) (2 … 10).
int DigitsToSeparate(double lo, double hi, double step);

// A vertical colour bar in `bar` (top = 1, bottom = 0) coloured by `colour_at(f)`, f ∈ [0, 1],
// with tick marks and labels right of it at fractions `tick_f`.
void ColourBar(cv::Mat& img, const cv::Rect& bar, const std::function<cv::Vec3b(double)>& colour_at,
               const std::vector<double>& tick_f, const std::vector<std::string>& labels,
               const Style& st, double font);

// A filled square with a dark border at `top_left`, `size` px.
void Swatch(cv::Mat& img, cv::Point top_left, int size, const cv::Scalar& fill);

// PNG bytes of an 8-bit BGR or 16-bit single-channel image (cv::imencode).
std::string EncodePng(const cv::Mat& img);

}  // namespace flashcov::draw
