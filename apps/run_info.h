// run.json (apps/README.md): what varies with the run — version, command, threads, timings and the
// resolved scene — kept out of report.json so that report.json is identical for any thread count.
#pragma once

#include <string>

#include "apps/cli.h"
#include "engine/world/scene.h"

namespace flashcov::cli {

struct RunTimings {
  double load = 0, bvh = 0, evaluate = 0, gradient = 0, write = 0;
  double images = 0;  // beyond apps/README.md: the heatmaps (their time is also inside `write`)
};

std::string RunJson(const Args& args, const std::string& scene_file, const Scene& scene,
                    const RunTimings& t);

}  // namespace flashcov::cli
