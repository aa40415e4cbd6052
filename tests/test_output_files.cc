// engine/output: coverage.ply's colour ramp (apps/README.md, "coverage.ply"), and the streaming
// of coverage.ply and the per-point CSV (chunks, progress, errors).
#include <gtest/gtest.h>

#include <array>
#include <charconv>
#include <cstring>
#include <set>
#include <stdexcept>

#include "engine/base/parallel.h"
#include "engine/coverage/session.h"
#include "engine/output/output.h"
#include "test_util.h"

namespace flashcov {
namespace {

namespace fs = std::filesystem;
using Rgb = std::array<unsigned char, 3>;
using Xyz = std::array<double, 3>;

template <class T>
T Get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// A coverage.ply (its bytes) split into its header lines and body, with its element counts.
struct Ply {
  std::string bytes;
  std::vector<std::string> header;
  std::size_t vertices = 0, faces = 0;
  std::size_t body_at = 0, body_bytes = 0;
  const char* Body() const { return bytes.data() + body_at; }
  bool HasLine(const std::string& line) const {
    return std::find(header.begin(), header.end(), line) != header.end();
  }
  std::string Line(const std::string& prefix) const {
    for (const std::string& l : header)
      if (l.rfind(prefix, 0) == 0) return l;
    return "";
  }
};

Ply ParsePly(std::string bytes) {
  Ply ply;
  std::size_t at = 0;
  while (true) {
    const std::size_t end = bytes.find('\n', at);
    if (end == std::string::npos) throw std::runtime_error("no end_header");
    ply.header.push_back(bytes.substr(at, end - at));
    at = end + 1;
    const std::string& l = ply.header.back();
    if (l.rfind("element vertex ", 0) == 0) ply.vertices = std::stoull(l.substr(15));
    if (l.rfind("element face ", 0) == 0) ply.faces = std::stoull(l.substr(13));
    if (l == "end_header") break;
  }
  ply.body_at = at;
  ply.body_bytes = bytes.size() - at;
  ply.bytes = std::move(bytes);
  return ply;
}

// The per-face layout: 3 n vertices (x, y, z, red, green, blue, coverage, k, best_sensor; 37
// bytes), then n faces (3, three indices, coverage, k, best_sensor; 23 bytes).
struct PerFaceRecords {
  explicit PerFaceRecords(const Ply& p) : ply(p) {
    EXPECT_EQ(ply.vertices, 3 * ply.faces);
    EXPECT_EQ(ply.body_bytes, 37 * ply.vertices + 23 * ply.faces);
  }
  const char* Vertex(std::size_t v) const { return ply.Body() + 37 * v; }
  const char* Face(std::size_t f) const { return ply.Body() + 37 * ply.vertices + 23 * f; }
  Xyz Position(std::size_t v) const {
    return {Get<double>(Vertex(v)), Get<double>(Vertex(v) + 8), Get<double>(Vertex(v) + 16)};
  }
  Rgb Colour(std::size_t v) const {
    return {Get<unsigned char>(Vertex(v) + 24), Get<unsigned char>(Vertex(v) + 25),
            Get<unsigned char>(Vertex(v) + 26)};
  }
  std::uint16_t K(std::size_t v) const { return Get<std::uint16_t>(Vertex(v) + 31); }
  std::string FaceFields(std::size_t f) const { return std::string(Face(f) + 13, 10); }
  const Ply& ply;
};

// The per-point results coverage.ply reads (coverage, cell, k) for n task points, zeros (no
// sensor sees any), to be filled in by hand.
Evaluation ZeroResults(std::size_t n) {
  Evaluation ev;
  ResizeZeroed(ev.points.coverage, n);
  ResizeZeroed(ev.points.cell, n);
  ResizeZeroed(ev.points.k, n);
  return ev;
}

// A world from `mesh` with its origin away from zero (file ≠ local coordinates).
World MakeWorld(const RawMesh& mesh, const std::string& scene_extra = "") {
  const std::string yaml =
      "scene:\n  mesh: m.obj\n  origin: [100.3, -200.7, 3.1]\n" + scene_extra +
      "models:\n  bi:\n    receiver_fov_deg: [60, 40]\n    pixels: [64, 32]\n"
      "    pulse_width_ns: 10\n    nominal_range: 8\n"
      "application:\n  acceptable_view_angle_deg: 60\n"
      "sensors:\n  - {model: bi, position: [0, 0, 5], rotation_deg: [180, 0, 0]}\n";
  return BuildWorld(ParseScene(yaml, "s.yaml", ".", {}, false), {mesh}, {"m.obj"});
}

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

constexpr Rgb kFirstAnchor{68, 1, 84}, kMiddleAnchor{33, 145, 140}, kLastAnchor{253, 231, 37};
constexpr Rgb kSeenGrey{110, 110, 110}, kUnseenGrey{150, 150, 150};

// ---- the ramp ----

// Six triangles, hand-set results: the ramp spans the covered points' coverage (0.5 … 0.9),
// whatever the uncovered points have; its ends are the first and last anchor colours.
TEST(CoveragePlyRamp, EndsAreTheCoveredPointsExtremes) {
  RawMesh m;
  test::AddGrid(m, 0, 0, 3, 1, 0, 1);  // 2 triangles
  test::AddGrid(m, 4, 0, 7, 1, 0, 1);
  test::AddGrid(m, 8, 0, 11, 1, 0, 1);
  const World w = MakeWorld(m);
  ASSERT_EQ(w.points.size(), 6u);
  Evaluation ev = ZeroResults(6);
  auto set = [&](std::size_t t, double coverage, int best, std::uint16_t k) {
    ev.points.coverage[t] = coverage;
    ev.points.cell[t] = static_cast<std::uint16_t>(best + 1);
    ev.points.k[t] = k;
  };
  set(0, 0.5, 0, 1);   // the covered minimum
  set(1, 0.9, 1, 2);   // the covered maximum
  set(2, 0.7, 0, 1);   // halfway: the middle anchor
  set(3, 0.1, 1, 0);   // seen, not covered, below every covered point: does not move the ramp
  set(4, 0.95, 0, 0);  // seen, not covered, above them: neither
  // point 5: no sensor sees it
  const Ply ply = ParsePly(CoveragePly(w, ev));
  EXPECT_TRUE(ply.HasLine("comment flashcov ramp: coverage 0.5 .. 0.9 (covered points)"));
  const PerFaceRecords r(ply);
  const Rgb want[6] = {kFirstAnchor, kLastAnchor, kMiddleAnchor, kSeenGrey, kSeenGrey, kUnseenGrey};
  for (std::size_t t = 0; t < 6; ++t)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(r.Colour(3 * t + j), want[t]) << t;
  // One covered value: the ramp is a point, at the last anchor. None: no ramp.
  set(1, 0.5, 1, 2);
  set(2, 0.5, 0, 1);
  const Ply one = ParsePly(CoveragePly(w, ev));
  EXPECT_TRUE(one.HasLine("comment flashcov ramp: coverage 0.5 .. 0.5 (covered points)"));
  EXPECT_EQ(PerFaceRecords(one).Colour(0), kLastAnchor);
  for (std::size_t t = 0; t < 3; ++t) ev.points.k[t] = 0;
  const Ply none = ParsePly(CoveragePly(w, ev));
  EXPECT_TRUE(none.HasLine("comment flashcov ramp: none (no covered points)"));
  EXPECT_EQ(PerFaceRecords(none).Colour(0), kSeenGrey);
}

// The benchmark's Linz (data/bench/linz.yaml: the shared Linz centre, the generated ground, 64
// pole sensors): its covered faces span a narrow range of coverage (0.9887 … 0.9932), which a
// ramp over every seen point squeezed into 6 colours. Needs ../shared/data.
TEST(CoveragePlyRamp, LinzCoveredFacesGetAtLeastThirtyColours) {
  const fs::path obj = fs::path(FLASHCOV_SHARED_DIR) / "data/linz_center_lod2/linz_center_lod2.obj";
  if (!fs::exists(obj)) GTEST_SKIP() << obj << " is absent";
  const fs::path dir = test::TempDir("linz_ramp");
  // data/bench/make.sh's command for the ground and the scene.
  const test::CliResult g =
      test::RunCli("gencity --ground-for " + obj.string() + " --seed 1 --sensor-count 64 --out " +
                   (dir / "linz_ground.ply").string() + " --scene " + (dir / "linz.yaml").string());
  ASSERT_EQ(g.status, 0) << g.err;
  const std::unique_ptr<Session> s = OpenSession(dir / "linz.yaml", {});
  const std::vector<PlacedSensor> placed = PlaceSensors(s->scene.sensors, s->world);
  const Evaluation ev = s->MakeEvaluator().Evaluate(placed, {});
  const Ply ply = ParsePly(CoveragePly(s->world, ev));
  const PerFaceRecords r(ply);
  std::set<Rgb> colours;
  double lo = kInf, hi = -kInf;
  for (std::size_t t = 0; t < ply.faces; ++t) {
    if (ev.points.k[t] == 0) continue;
    ASSERT_EQ(r.K(3 * t), ev.points.k[t]);
    colours.insert(r.Colour(3 * t));
    lo = std::min(lo, ev.points.coverage[t]), hi = std::max(hi, ev.points.coverage[t]);
  }
  EXPECT_GE(colours.size(), 30u);
  // The header's ends read back as the covered points' extremes, exactly.
  const std::string line = ply.Line("comment flashcov ramp: coverage ");
  double got_lo = 0, got_hi = 0;
  const std::size_t dots = line.find(" .. ");
  ASSERT_NE(dots, std::string::npos) << line;
  std::from_chars(line.data() + 32, line.data() + dots, got_lo);
  std::from_chars(line.data() + dots + 4, line.data() + line.size(), got_hi);
  EXPECT_EQ(got_lo, lo);
  EXPECT_EQ(got_hi, hi);
  fs::remove_all(dir);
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
