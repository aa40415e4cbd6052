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

// The most triangles drawn while the camera moves (orbit, pan, zoom): above it the page draws a
// reduced model (ViewerMotionModel) while the view changes and the whole surface once it rests.
// Software WebGL (SwiftShader, two cores) draws such a model of Linz at about 15 frames per
// second, the whole 2.9 M triangles at 2 (apps/viewer/README.md, "Size and speed").
inline constexpr std::size_t kViewerMovingBudget = 100'000;

// The surface drawn while the camera moves. The drawn triangles' corners are clustered in the
// cubes of edge `cell` of a grid from the vertices' minimum corner, each cluster at the mean of
// its corners; a triangle stays where its corners fall in three places, one per set of three
// places (the lowest drawn index). Around the covered triangles corners stay where they are
// (each its own place): with `keep` kZone, every vertex of a cube that holds a covered
// triangle's corner; with kCovered, the covered triangles' corners. The triangles between the
// two are kept too, so the surface has no gap where it turns from one to the other. The
// triangles are in drawn order; `source` is the drawn triangle whose colour each one takes.
struct ViewerMotionModel {
  std::vector<double> vertices;  // local, three per vertex
  std::vector<std::uint32_t> triangles;
  std::vector<std::uint32_t> source;
  double cell = 0;
  std::size_t kept = 0;  // triangles drawn as they are (three corners in place)
  std::size_t Count() const { return source.size(); }
};
enum class MotionKeep { kZone, kCovered, kNone };
ViewerMotionModel ClusterSurface(const ViewerSurface& s, const std::vector<char>& covered,
                                 MotionKeep keep, double cell);

// Per drawn triangle: its task point is covered (a merged rectangle's is not).
std::vector<char> DrawnCovered(const ViewerSurface& s, const Evaluation& ev);

// Empty when the surface has at most `budget` triangles. Else ClusterSurface with kZone, then
// kCovered, then kNone (the first two only while the covered fit in half the budget), at the
// smallest cell of h0 · 1.25^i (i of either sign) that leaves at most `budget` triangles: from
// h0 = sqrt(2 A / (budget - C)) for the drawn area A and the C covered (a surface clustered in
// cubes of edge h keeps about 2 A / h²), down while the finer cubes fit, or up until they do
// (to the surface's extent; kNone always ends there: one cube holds every corner). Empty too
// where that leaves no triangle.
ViewerMotionModel MakeMotionModel(const ViewerSurface& s, const std::vector<char>& covered,
                                  std::size_t budget = kViewerMovingBudget);

struct ViewerRequest {
  const Scene& scene;
  const World& world;
  const std::vector<SensorSpec>& sensors;  // file coordinates, as report.json has them
  const Evaluation& evaluation;
  std::string report_json;  // the run's report.json, shown in the summary panel
  std::string title;        // the scene file's name
  std::size_t budget = kViewerTriangleBudget;
  std::size_t moving_budget = kViewerMovingBudget;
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
