// The vocabulary of outputs a run can be asked for (--outputs LIST, output.files in the scene;
// apps/README.md, "Choosing outputs"). Each command writes the names it knows; `report`
// (report.json and run.json) is written whether named or not.
#pragma once

#include <array>
#include <string>
#include <string_view>

namespace flashcov {

inline constexpr std::array<std::string_view, 11> kOutputNames = {
    "report",       // report.json, run.json
    "heatmap",      // heatmap.png (evaluate); before.png, after.png (optimize)
    "sensor_maps",  // sensor_<i>.png
    "coverage_ply",
    "sensors_ply",
    "trajectory",       // trajectory.csv, history.png, greedy.csv (optimize)
    "optimized_scene",  // optimized.yaml (optimize)
    "depth",            // depth_<i>.png, depth_<i>.json, depth_<i>_preview.png (depth)
    "geo",              // heatmap.tif, heatmap.pgw, sensors.geojson (evaluate, with scene.crs)
    "sensors_csv",      // sensors.csv (evaluate)
    "viewer",           // viewer.html, viewer_data.js (evaluate)
};

inline bool IsOutputName(std::string_view name) {
  for (std::string_view n : kOutputNames)
    if (n == name) return true;
  return false;
}

// "report, heatmap, …": the names, comma-separated, for messages.
inline std::string OutputNameList() {
  std::string s;
  for (std::string_view n : kOutputNames) {
    if (!s.empty()) s += ", ";
    s += n;
  }
  return s;
}

}  // namespace flashcov
