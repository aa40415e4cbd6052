// The progress of a whole command on one line of stderr: the stage it is in (load, BVH,
// evaluation, heatmap, sensor maps i/N, coverage.ply, …), that stage's progress and an estimate
// of the time it has left; at the end a summary of each stage's time. Shown only on a terminal
// and without --quiet; the stage times are kept either way (run.json reports them).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "engine/base/progress.h"

namespace flashcov::cli {

class JobProgress {
 public:
  explicit JobProgress(bool quiet);
  ~JobProgress();
  JobProgress(const JobProgress&) = delete;
  JobProgress& operator=(const JobProgress&) = delete;

  // Ends the current stage (its time goes into the summary) and starts `name`; nothing when
  // `name` is the current stage.
  void Stage(const std::string& name);
  // The current stage's fraction done (0 … 1, the largest seen counts) and a detail such as
  // "12/64". Safe from any thread; the line is redrawn at most every kRedrawSeconds.
  void Update(double fraction, const std::string& detail = "");
  // Update as an engine callback (engine/base/progress.h).
  ProgressFn Fn();
  // Prints `line` on `stream` (a warning on stderr, a result on stdout) without mixing it into
  // the progress line.
  void Message(const std::string& line, std::FILE* stream = stderr);
  // Ends the current stage and clears the line.
  void Finish();
  // "load 0.27 s, BVH 0.41 s, …": each finished stage's time.
  std::string Summary() const;
  const std::vector<std::pair<std::string, double>>& stages() const { return stages_; }
  // Prints the summary on stderr when the line is shown.
  void PrintSummary() const;

 private:
  using Clock = std::chrono::steady_clock;
  void Draw(bool force);
  void EndStage();

  bool enabled_;
  std::mutex mutex_;
  std::string stage_, detail_;
  Clock::time_point stage_start_{}, last_draw_{};
  std::atomic<double> fraction_{0};
  bool open_ = false;  // a line is on the terminal
  std::vector<std::pair<std::string, double>> stages_;
};

}  // namespace flashcov::cli
