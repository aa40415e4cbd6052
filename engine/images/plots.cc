#include "engine/images/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/images/draw.h"
#include "sensors/error.h"
#include "sensors/types.h"

namespace flashcov {

namespace {

constexpr int kWidth = 1200, kHeight = 860;
constexpr int kLeft = 120, kRight = 40, kTop = 96, kBottom = 70, kGap = 80;
constexpr int kTargetTicks = 6;

struct Axis {
  double lo = 0, hi = 1, step = 1;
};

// Round axis limits around [lo, hi] (a flat series gets a small band around its value).
Axis MakeAxis(double lo, double hi) {
  if (!(lo <= hi)) lo = 0, hi = 1;
  if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
    const double pad = hi != 0 ? 0.05 * std::abs(hi) : 1.0;
    lo -= pad, hi += pad;
  }
  Axis a;
  a.step = draw::NiceStep(hi - lo, kTargetTicks);
  a.lo = std::floor(lo / a.step + 1e-9) * a.step;
  a.hi = std::ceil(hi / a.step - 1e-9) * a.step;
  return a;
}

// A tick label: fixed-point with the decimals the step needs ("31500", "0.25"), %g beyond.
std::string TickLabel(double v, double step) {
  char buf[64];
  if (std::abs(v) < 1e7 && step >= 1e-6) {
    const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
    std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < 0.5 * step ? 0.0 : v);
  } else {
    std::snprintf(buf, sizeof buf, "%.4g", v);
  }
  return buf;
}

std::string Printf(const char* fmt, auto... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

void Panel(cv::Mat& img, const cv::Rect& area, const std::vector<double>& t,
           const std::vector<double>& y, const Axis& ax, const std::string& ylabel,
           const cv::Scalar& colour, const std::string& x_label, const std::string& final_label) {
  std::vector<double> ys;
  for (double v : y)
    if (std::isfinite(v)) ys.push_back(v);
  const Axis ay = ys.empty() ? MakeAxis(0, 1)
                             : MakeAxis(*std::min_element(ys.begin(), ys.end()),
                                        *std::max_element(ys.begin(), ys.end()));
  auto X = [&](double v) { return area.x + (v - ax.lo) / (ax.hi - ax.lo) * area.width; };
  auto Y = [&](double v) {
    return area.y + area.height - (v - ay.lo) / (ay.hi - ay.lo) * area.height;
  };
  const double font = 0.5;
  // Grid and ticks.
  for (double v : draw::NiceTicks(ay.lo, ay.hi, kTargetTicks)) {
    const int py = static_cast<int>(std::lround(Y(v)));
    cv::line(img, {area.x, py}, {area.x + area.width, py}, draw::kGridGrey, 1);
    cv::line(img, {area.x - 6, py}, {area.x, py}, draw::kBlack, 1);
    const std::string s = TickLabel(v, ay.step);
    const int w = draw::TextSize(s, font, 1).width;
    draw::Text(img, s, {area.x - 10 - w, py + 5}, font, draw::kBlack, 1);
  }
  for (double v : draw::NiceTicks(ax.lo, ax.hi, kTargetTicks)) {
    const int px = static_cast<int>(std::lround(X(v)));
    cv::line(img, {px, area.y}, {px, area.y + area.height}, draw::kGridGrey, 1);
    cv::line(img, {px, area.y + area.height}, {px, area.y + area.height + 6}, draw::kBlack, 1);
    const std::string s = TickLabel(v, ax.step);
    const int w = draw::TextSize(s, font, 1).width;
    draw::Text(img, s, {px - w / 2, area.y + area.height + 24}, font, draw::kBlack, 1);
  }
  cv::rectangle(img, area, draw::kBlack, 1);
  draw::Text(img, ylabel, {area.x, area.y - 12}, 0.6, draw::kBlack, 2);
  if (!final_label.empty()) {
    const int w = draw::TextSize(final_label, 0.5, 1).width;
    draw::Text(img, final_label, {area.x + area.width - w, area.y - 12}, 0.5, draw::kDarkGrey, 1);
  }
  if (!x_label.empty()) {
    const std::string& s = x_label;
    const int w = draw::TextSize(s, 0.6, 2).width;
    draw::Text(img, s, {area.x + (area.width - w) / 2, area.y + area.height + 54}, 0.6,
               draw::kBlack, 2);
  }
  // The series (non-finite samples break the line).
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() == 1) cv::circle(img, run[0], 4, colour, cv::FILLED, cv::LINE_AA);
    if (run.size() > 1) cv::polylines(img, run, false, colour, 2, cv::LINE_AA);
    run.clear();
  };
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(y[i])) {
      flush();
      continue;
    }
    run.emplace_back(static_cast<int>(std::lround(X(t[i]))),
                     static_cast<int>(std::lround(Y(y[i]))));
  }
  flush();
}

}  // namespace

std::string HistoryPng(const std::vector<double>& t, const std::vector<double>& H,
                       const std::vector<double>& covered_fraction, const std::string& title,
                       const std::string& x_label, const std::string& covered_label) {
  FLASHCOV_CHECK_EQ(t.size(), H.size());
  FLASHCOV_CHECK_EQ(t.size(), covered_fraction.size());
  cv::Mat img(kHeight, kWidth, CV_8UC3, draw::kWhite);
  draw::Text(img, title, {kLeft, 40}, 0.75, draw::kBlack, 2, kWidth - kLeft - kRight);
  double t_lo = kInf, t_hi = -kInf;
  for (double v : t)
    if (std::isfinite(v)) t_lo = std::min(t_lo, v), t_hi = std::max(t_hi, v);
  // Time runs from the first to the last sample (from 0 when it starts within a tick of it).
  Axis ax = t_lo < t_hi    ? MakeAxis(t_lo, t_hi)
            : t_lo == t_hi ? MakeAxis(std::min(0.0, t_lo), std::max(0.0, t_hi) + 1)  // one sample
                           : MakeAxis(0, 1);
  if (t_lo < t_hi) {
    ax.lo = t_lo >= 0 && t_lo < ax.step ? 0.0 : t_lo;
    ax.hi = t_hi;
  }
  std::vector<double> pct(covered_fraction.size());
  for (std::size_t i = 0; i < pct.size(); ++i) pct[i] = 100 * covered_fraction[i];
  const int panel_h = (kHeight - kTop - kBottom - kGap) / 2;
  const cv::Rect top(kLeft, kTop, kWidth - kLeft - kRight, panel_h);
  const cv::Rect bottom(kLeft, kTop + panel_h + kGap, kWidth - kLeft - kRight, panel_h);
  auto last_finite = [](const std::vector<double>& v) {
    for (auto it = v.rbegin(); it != v.rend(); ++it)
      if (std::isfinite(*it)) return *it;
    return std::nan("");
  };
  const double h0 = H.empty() ? std::nan("") : H.front(), h1 = last_finite(H);
  const double c0 = pct.empty() ? std::nan("") : pct.front(), c1 = last_finite(pct);
  Panel(img, top, t, H, ax, "network coverage H (eq. 31)", cv::Scalar(180, 119, 31), "",
        std::isfinite(h0) && std::isfinite(h1) ? Printf("H: %.6g -> %.6g", h0, h1) : "");
  Panel(
      img, bottom, t, pct, ax, covered_label, cv::Scalar(14, 127, 255), x_label,
      std::isfinite(c0) && std::isfinite(c1) ? Printf("covered: %.2f %% -> %.2f %%", c0, c1) : "");
  return draw::EncodePng(img);
}

}  // namespace flashcov
