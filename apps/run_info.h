// run.json (apps/README.md): what varies with the run — version, command, threads, timings and the
// resolved scene — kept out of report.json so that report.json is identical for any thread count.
#pragma once

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "apps/cli.h"
#include "engine/world/scene.h"

namespace flashcov::cli {

// Seconds per output written (apps/README.md, "run.json": timings_s.outputs), in the order
// the outputs were produced; names of engine/base/output_names.h, and `per_point`.
using OutputTimes = std::vector<std::pair<std::string, double>>;

struct RunTimings {
  double load = 0, bvh = 0, evaluate = 0, gradient = 0, write = 0;
  double images = 0;  // beyond apps/README.md: the heatmaps (their time is also inside `write`)
  OutputTimes outputs;
  std::string mpi;  // run.json's `mpi` object under mpirun (apps/mpi.h), empty otherwise
};

// Runs `produce` and adds its wall time to `name`'s entry of `times` (made when absent: an
// output of several files, produced at several places, is one entry).
template <class Produce>
void TimeOutput(OutputTimes& times, const std::string& name, const Produce& produce) {
  const auto t0 = std::chrono::steady_clock::now();
  produce();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (auto& [n, seconds] : times)
    if (n == name) {
      seconds += s;
      return;
    }
  times.emplace_back(name, s);
}

std::string RunJson(const Args& args, const std::string& scene_file, const Scene& scene,
                    const RunTimings& t);

}  // namespace flashcov::cli
