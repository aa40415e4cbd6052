// The output `viewer` (apps/README.md, "viewer.html"): viewer.html, the page built from
// apps/viewer/ (three.js and the page's code in one classic script), and viewer_data.js, the
// evaluation it shows as one classic script assigning `window.flashcovViewerData`. Both open
// from the file system (file://) with no server and no network.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/base/atomic_file.h"
#include "engine/coverage/evaluator.h"

namespace flashcov {

// The most triangles the page draws: above it, uncovered horizontal ground is merged
// (ViewerSurface).
inline constexpr std::size_t kViewerTriangleBudget = 4'000'000;

// The surface the page draws: the task points' triangles, or with more task points than the
// budget, the uncovered horizontal grid squares of one reason merged into rectangles.
struct ViewerSurface {
  // Local coordinates (double), three per vertex; each drawn triangle's three vertex indices.
  std::vector<double> vertices;
  std::vector<std::uint32_t> triangles;
  // The task point of each drawn triangle, kMergedTriangle for a merged rectangle's; empty
  // when the drawn triangles are the task points in index order.
  std::vector<std::uint32_t> point;
  // The merged rectangles' reason, one per drawn triangle after the task points' own.
  std::vector<std::uint8_t> merged_reason;
  std::size_t merged_points = 0;  // task points drawn as parts of rectangles
  std::size_t DrawnCount() const { return triangles.size() / 3; }
};
inline constexpr std::uint32_t kMergedTriangle = 0xffffffffu;

// The drawn surface. Merging takes only squares made of two right triangles of one task point
// each, with corners at one height, normal up, k = 0 and the same reason (one colour in every
// field of the page), and joins rows of them first along x, then along y.
ViewerSurface MakeViewerSurface(const World& world, const Evaluation& ev,
                                std::size_t budget = kViewerTriangleBudget);

struct ViewerRequest {
  const Scene& scene;
  const World& world;
  const std::vector<SensorSpec>& sensors;  // file coordinates, as report.json has them
  const Evaluation& evaluation;
  std::string report_json;  // the run's report.json, shown in the summary panel
  std::string title;        // the scene file's name
  std::size_t budget = kViewerTriangleBudget;
};

// viewer_data.js, handed to `sink` in pieces; typed arrays as base64 (little-endian).
void ViewerDataJs(const ViewerRequest& request, const OutputSet::Sink& sink);
std::string ViewerDataJs(const ViewerRequest& request);

// The built page: `viewer/viewer.html` under share/flashcov beside the executable (or
// libflashcov), in the build tree, or in the install prefix; empty when none holds it (the
// build found no node). FLASHCOV_VIEWER_DIR, when set, is the only folder looked in.
std::filesystem::path FindViewerPage();
// The page's bytes; an InputError naming the file when it cannot be read.
std::string ReadViewerPage(const std::filesystem::path& page);

}  // namespace flashcov
