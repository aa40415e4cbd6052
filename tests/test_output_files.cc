// engine/output: the streaming of coverage.ply and the per-point CSV (chunks, progress, errors).
#include <gtest/gtest.h>

#include <stdexcept>

#include "engine/base/parallel.h"
#include "engine/output/output.h"
#include "test_util.h"

namespace flashcov {
namespace {

// A 20 m ground and a wall under two sensors: results that vary from point to point.
std::unique_ptr<test::SceneFixture> Evaluated(Evaluation& ev, const std::string& scene_extra = "",
                                              int cells = 40) {
  RawMesh m;
  test::AddGrid(m, 0, 0, 20, 20, 0, cells);
  test::AddWallX(m, 8, 2, 18, 0, 3);
  auto f = test::MakeFixture(
      test::BiSceneText("", "",
                        "  - {model: bi, position: [5, 5, 6], rotation_deg: [180, 0, 0]}\n"
                        "  - {model: bi, position: [12, 10, 5], rotation_deg: [170, 10, 0]}\n",
                        scene_extra),
      m);
  ev = f->Eval().Evaluate(PlaceSensors(f->scene.sensors, f->world), {});
  return f;
}

// ---- streaming ----

// coverage.ply and the CSV: the same bytes for any thread count; chunks of about a megabyte
// (at most two) after the header; progress once per chunk, increasing, ending at 1.
TEST(StreamedOutputs, SameBytesForAnyThreadCountChunkedWithProgress) {
  Evaluation ev;
  const auto f = Evaluated(ev, "  max_edge: 0.2\n", 100);
  ASSERT_GT(f->world.points.size(), 60000u);
  const auto placed = PlaceSensors(f->scene.sensors, f->world);
  using Write = std::function<void(const OutputSet::Sink&, const ProgressFn&)>;
  const std::vector<Write> writes = {
      [&](auto& sink, auto& progress) { CoveragePly(f->world, ev, sink, progress); },
      [&](auto& sink, auto& progress) {
        PerPointCsv(f->scene, f->world, placed, ev, sink, progress);
      }};
  for (std::size_t i = 0; i < writes.size(); ++i) {
    std::string one;
    {
      ThreadLimit limit(1);
      writes[i]([&](std::string_view c) { one += c; }, {});
    }
    std::string all;
    std::vector<std::size_t> sizes;
    std::vector<double> fractions;
    writes[i](
        [&](std::string_view c) {
          all += c;
          sizes.push_back(c.size());
        },
        [&](double x) { fractions.push_back(x); });
    EXPECT_TRUE(all == one) << i;
    ASSERT_GT(sizes.size(), 3u) << i;
    EXPECT_EQ(fractions.size(), sizes.size() - 1) << i;  // one per chunk after the header
    for (std::size_t k = 1; k < sizes.size(); ++k) EXPECT_LE(sizes[k], 2u << 20) << i;
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end())) << i;
    EXPECT_EQ(fractions.back(), 1.0) << i;
  }
}

// A sink that throws (a full disk, a signal) stops the writing: the error comes out of the
// writer and the sink is not called again.
TEST(StreamedOutputs, ASinkThatThrowsStopsTheWriting) {
  Evaluation ev;
  const auto f = Evaluated(ev, "  max_edge: 0.2\n", 100);
  int calls = 0;
  const auto sink = [&](std::string_view) {
    if (++calls == 3) throw std::runtime_error("disk full");
  };
  EXPECT_THROW(CoveragePly(f->world, ev, sink), std::runtime_error);
  EXPECT_EQ(calls, 3);
  calls = 0;
  const auto placed = PlaceSensors(f->scene.sensors, f->world);
  EXPECT_THROW(PerPointCsv(f->scene, f->world, placed, ev, sink), std::runtime_error);
  EXPECT_EQ(calls, 3);
}

}  // namespace
}  // namespace flashcov
