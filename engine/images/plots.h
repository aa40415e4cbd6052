// Optimization plots (apps/README.md: optimize's history.png), like the paper's Fig. 11: the
// network coverage H and the covered fraction against time, in two panels sharing the time axis.
#pragma once

#include <string>
#include <vector>

namespace flashcov {

// PNG bytes of the history plot. `t` in seconds, `H` as in report.json, `covered_fraction` in
// [0, 1] (drawn in %); the three vectors have the same length (non-finite samples are skipped).
// Greedy's greedy.png passes the sensor count as `t`, with its own axis and panel labels.
std::string HistoryPng(const std::vector<double>& t, const std::vector<double>& H,
                       const std::vector<double>& covered_fraction, const std::string& title,
                       const std::string& x_label = "time t (s)",
                       const std::string& covered_label = "covered fraction (% of the area)");

}  // namespace flashcov
