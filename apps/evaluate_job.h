// One `flashcov evaluate` run once its options are read (apps/README.md, "Outputs of
// evaluate", "Choosing outputs"): the output plan checked, the session opened, the evaluation,
// the chosen outputs staged, each timed, run.json last, and the set committed. `flashcov bench
// --outputs` runs the same job into a temporary folder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/run_info.h"
#include "engine/world/scene.h"

namespace flashcov::cli {

// The outputs `evaluate` writes, in the order of its help (apps/README.md, "Choosing outputs").
inline const std::vector<std::string> kEvaluateOutputs = {
    "report",       "heatmap",     "sensor_maps", "geo",
    "coverage_ply", "sensors_ply", "sensors_csv", "viewer"};

struct EvaluateJob {
  std::string scene_file;  // as given: run.json's `scene`, the maps' title
  std::filesystem::path out_dir;
  OutputChoice outputs;
  std::optional<std::filesystem::path> per_point;  // --per-point FILE, absolute
  bool gradient = false;                           // --gradient
  bool occlusion = true;                           // false: --no-occlusion (V = 1)
  bool quiet = true;                               // no progress bar
};

// What the run found and took, for the line `evaluate` prints and for `bench --outputs`.
struct EvaluateSummary {
  double H = 0, H_normalized = 0, total_area = 0, covered_area = 0, covered_fraction = 0;
  std::size_t task_points = 0, sensors = 0;
  std::uint64_t rays_cast = 0;
  RunTimings timings;  // as in run.json
};

// The file names of the chosen outputs for `n_sensors` sensors, in the order they are written
// (run.json last): the output plan's names. `geo`'s files only for a scene with a CRS
// (`georeferenced`).
std::vector<std::string> EvaluateFileNames(const OutputChoice& outputs, std::size_t n_sensors,
                                           bool georeferenced);

// Runs the job on a parsed scene. `args` are the calling command's (run.json's `command`,
// --threads). Throws InputError and UsageError on bad input, before any work where it can.
EvaluateSummary RunEvaluateJob(const Args& args, const EvaluateJob& job, Scene scene);

}  // namespace flashcov::cli
