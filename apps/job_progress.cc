#include "apps/job_progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace flashcov::cli {

namespace {

constexpr double kRedrawSeconds = 0.1;
constexpr double kMinFractionForEstimate = 0.02;  // below it the time left is a guess
constexpr int kBarWidth = 24;
constexpr int kLineWidth = 78;  // the line is padded to clear what a longer one left

std::string Seconds(double s) {
  char buf[32];
  if (s < 10)
    std::snprintf(buf, sizeof buf, "%.2f s", s);
  else if (s < 120)
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  else
    std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s) / 60,
                  static_cast<int>(s) % 60);
  return buf;
}

}  // namespace

JobProgress::JobProgress(bool quiet) : enabled_(!quiet && ::isatty(2)) {}

JobProgress::~JobProgress() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (enabled_ && open_) std::fprintf(stderr, "\r%*s\r", kLineWidth, "");
}

void JobProgress::EndStage() {
  if (stage_.empty()) return;
  stages_.emplace_back(stage_, std::chrono::duration<double>(Clock::now() - stage_start_).count());
  stage_.clear();
}

void JobProgress::Stage(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (name == stage_) return;  // already in it
  EndStage();
  stage_ = name;
  detail_.clear();
  fraction_ = 0;
  stage_start_ = Clock::now();
  Draw(true);
}

void JobProgress::Update(double fraction, const std::string& detail) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  double seen = fraction_.load();
  while (fraction > seen && !fraction_.compare_exchange_weak(seen, fraction)) {
  }
  if (!enabled_) return;
  // A worker that finds the line being drawn goes on with its work.
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  if (!detail.empty()) detail_ = detail;
  Draw(false);
}

ProgressFn JobProgress::Fn() {
  return [this](double f) { Update(f); };
}

void JobProgress::Draw(bool force) {
  if (!enabled_ || stage_.empty()) return;
  const Clock::time_point now = Clock::now();
  if (!force && std::chrono::duration<double>(now - last_draw_).count() < kRedrawSeconds) return;
  last_draw_ = now;
  const double f = fraction_.load();
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  const int fill = static_cast<int>(f * kBarWidth);
  std::string bar(static_cast<std::size_t>(fill), '#');
  bar.append(static_cast<std::size_t>(kBarWidth - fill), '.');
  std::string line = stage_;
  if (!detail_.empty()) line += " " + detail_;
  char pct[16];
  std::snprintf(pct, sizeof pct, "%5.1f %%", 100 * f);
  line += " [" + bar + "] " + pct + "  " + Seconds(elapsed);
  if (f >= kMinFractionForEstimate && f < 1)
    line += ", about " + Seconds(elapsed * (1 - f) / f) + " left";
  std::fprintf(stderr, "\r%-*s", kLineWidth, line.c_str());
  std::fflush(stderr);
  open_ = true;
}

void JobProgress::Message(const std::string& line, std::FILE* stream) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (enabled_ && open_) {
    std::fprintf(stderr, "\r%*s\r", kLineWidth, "");
    std::fflush(stderr);
  }
  std::fprintf(stream, "%s\n", line.c_str());
  std::fflush(stream);
  if (enabled_ && open_) Draw(true);
}

void JobProgress::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  EndStage();
  if (enabled_ && open_) {
    std::fprintf(stderr, "\r%*s\r", kLineWidth, "");
    std::fflush(stderr);
    open_ = false;
  }
}

std::string JobProgress::Summary() const {
  std::string s;
  double total = 0;
  for (const auto& [name, seconds] : stages_) {
    if (!s.empty()) s += ", ";
    s += name + " " + Seconds(seconds);
    total += seconds;
  }
  return s + (s.empty() ? "" : "; total " + Seconds(total));
}

void JobProgress::PrintSummary() const {
  if (enabled_ && !stages_.empty()) std::fprintf(stderr, "stages: %s\n", Summary().c_str());
}

}  // namespace flashcov::cli
