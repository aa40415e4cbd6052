// Tests for engine/bench and `flashcov bench`: the figures are there, consistent and finite.
// Nothing here checks a speed.
#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "engine/coverage/session.h"
#include "engine/optimize/optimizer.h"
#include "engine/tools/bench.h"
#include "engine/tools/gencity.h"
#include "sensors/region.h"
#include "test_util.h"

namespace flashcov {
namespace {

namespace fs = std::filesystem;

// The number after "key": in a JSON text; NaN when absent or not a number.
double JsonNumber(const std::string& json, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9][0-9.eE+-]*)");
  std::smatch m;
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

// A small generated city with its scene, in a temporary folder.
struct SmallCity {
  fs::path dir = test::TempDir("bench_city");
  fs::path scene = dir / "city.yaml";
  explicit SmallCity(int sensors = 3) {
    const auto r = test::RunCli(
        "gencity --triangles 20000 --seed 1 --out " + (dir / "city.ply").string() +
        " --sensor-count " + std::to_string(sensors) + " --scene " + scene.string() + " --quiet");
    EXPECT_EQ(r.status, 0) << r.err;
  }
  ~SmallCity() { fs::remove_all(dir); }
};

TEST(Bench, CliSmokeRunWritesEveryContractField) {
  SmallCity city;
  const fs::path json = city.dir / "out" / "bench.json";
  const auto r = test::RunCli("bench " + city.scene.string() + " --repeat 1 --json " +
                              json.string() + " --quiet --threads 1");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  for (const char* line : {"load", "bvh", "geometric", "rays", "evaluate", "gradient", "raw replay",
                           "naive raw", "ratios:", "saved", "peak RSS"})
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  const std::string j = test::ReadText(json);
  for (const char* key : {"load_s",         "bvh_s",
                          "geometric_s",    "rays_s",
                          "gradient_s",     "evaluate_s",
                          "rays_cast",      "naive_rays",
                          "raw_replay_s",   "naive_raw_s",
                          "pairs",          "geometric_ns_per_pair",
                          "rays_per_s",     "task_points_per_s",
                          "peak_rss_bytes", "bytes_per_triangle",
                          "triangles",      "task_points",
                          "sensors",        "threads",
                          "repeat"}) {
    const double v = JsonNumber(j, key);
    EXPECT_TRUE(std::isfinite(v)) << key << "\n" << j;
    EXPECT_GE(v, 0) << key;
  }
  EXPECT_EQ(JsonNumber(j, "sensors"), 3);
  EXPECT_EQ(JsonNumber(j, "repeat"), 1);
  EXPECT_EQ(JsonNumber(j, "threads"), 1);
  EXPECT_EQ(JsonNumber(j, "naive_rays"), JsonNumber(j, "task_points") * 3);
  EXPECT_EQ(JsonNumber(j, "pairs"), JsonNumber(j, "naive_rays"));
  EXPECT_GT(JsonNumber(j, "rays_cast"), 0);
  EXPECT_LT(JsonNumber(j, "rays_cast"), JsonNumber(j, "naive_rays"));
  // The work avoided adds up: naive = below the floor + after the first visible + asked.
  EXPECT_EQ(JsonNumber(j, "pairs_below_floor") + JsonNumber(j, "pairs_after_first_visible") +
                JsonNumber(j, "requested_pairs"),
            JsonNumber(j, "naive_rays"));
  EXPECT_EQ(JsonNumber(j, "candidate_pairs"),
            JsonNumber(j, "naive_rays") - JsonNumber(j, "pairs_below_floor"));
  EXPECT_GE(JsonNumber(j, "pairs_below_floor"), JsonNumber(j, "culled_pairs"));
  EXPECT_GE(JsonNumber(j, "requested_pairs"), JsonNumber(j, "rays_cast"));  // no emitter rays
  EXPECT_NE(r.out.find("work avoided:"), std::string::npos) << r.out;
  EXPECT_GT(JsonNumber(j, "peak_rss_bytes"), 1e6);
  EXPECT_NEAR(JsonNumber(j, "triangles"), 20000, 200);
  // The ratios the README quotes are finite.
  const double replay_ratio = JsonNumber(j, "rays_s") / JsonNumber(j, "raw_replay_s");
  const double naive_ratio = JsonNumber(j, "naive_raw_s") / JsonNumber(j, "evaluate_s");
  EXPECT_TRUE(std::isfinite(replay_ratio)) << j;
  EXPECT_TRUE(std::isfinite(naive_ratio)) << j;
  EXPECT_TRUE(std::isfinite(JsonNumber(j, "rays_ratio_evaluate_minus_geometric_over_raw_replay")));
  EXPECT_TRUE(std::isfinite(JsonNumber(j, "ratio_naive_raw_over_evaluate")));
  EXPECT_TRUE(std::isfinite(JsonNumber(j, "rays_ratio_paired")));
  EXPECT_GT(JsonNumber(j, "reference_ns_per_pair"), 0);
  EXPECT_GT(JsonNumber(j, "geometric_over_reference"), 0);
  EXPECT_TRUE(std::isfinite(JsonNumber(j, "geometric_over_reference")));
  EXPECT_NE(r.out.find("reference:"), std::string::npos) << r.out;
  EXPECT_GE(JsonNumber(j, "rays_ratio_paired"), 0);
  // The machine the figures came from.
  EXPECT_GE(JsonNumber(j, "logical_cpus"), 1);
  EXPECT_NE(j.find("\"machine\": {"), std::string::npos) << j;
  EXPECT_NE(j.find("\"cpu\": \"" + CpuModel() + "\""), std::string::npos) << j;
  EXPECT_NE(CpuModel(), "");
  EXPECT_NE(j.find("\"simd\": \""), std::string::npos) << j;
  EXPECT_NE(j.find("\"rays_ratio_paired_samples\": ["), std::string::npos) << j;
  EXPECT_NE(r.out.find("back-to-back triples"), std::string::npos) << r.out;
}

TEST(Bench, FiguresAreConsistent) {
  SmallCity city(4);
  BenchOptions o;
  o.repeat = 2;
  o.replay_chunk = 100;  // several chunks even on a small scene
  int calls = 0;
  double last = -1;
  bool monotone = true;
  o.progress = [&](const std::string&, double f) {
    ++calls;
    monotone = monotone && f >= last;
    last = f;
  };
  const BenchResult r = RunBench(city.scene, o);
  EXPECT_GT(calls, 10);
  EXPECT_TRUE(monotone);
  EXPECT_DOUBLE_EQ(last, 1.0);
  EXPECT_EQ(r.repeat, 2);
  EXPECT_EQ(r.load_samples.size(), 2u);
  EXPECT_EQ(r.naive_samples.size(), 2u);
  EXPECT_EQ(r.evaluate_no_rays_samples.size(), 2u);
  // At least kMinPairedTriples triples, each with its three timings.
  ASSERT_EQ(r.paired_ratio_samples.size(), static_cast<std::size_t>(kMinPairedTriples));
  ASSERT_EQ(r.paired_geometric_samples.size(), r.paired_ratio_samples.size());
  ASSERT_EQ(r.paired_evaluate_samples.size(), r.paired_ratio_samples.size());
  ASSERT_EQ(r.paired_replay_samples.size(), r.paired_ratio_samples.size());
  for (std::size_t k = 0; k < r.paired_ratio_samples.size(); ++k) {
    const double x = r.paired_ratio_samples[k];
    EXPECT_TRUE(std::isfinite(x) && x >= 0) << x;
    const double g = r.paired_geometric_samples[k], e = r.paired_evaluate_samples[k],
                 p = r.paired_replay_samples[k];
    EXPECT_GT(e, 0);
    EXPECT_GT(p, 0);
    EXPECT_DOUBLE_EQ(x, std::max(0.0, e - g) / p);
  }
  EXPECT_DOUBLE_EQ(r.paired_ratio, Median(r.paired_ratio_samples));
  EXPECT_GT(r.evaluate_no_rays_s, 0);
  EXPECT_EQ(r.sensors, 4u);
  EXPECT_EQ(r.naive_rays, r.task_points * 4);
  EXPECT_EQ(r.pairs, r.naive_rays);
  EXPECT_LE(r.naive_segments, r.naive_rays);
  EXPECT_GT(r.naive_segments, r.naive_rays * 9 / 10);
  EXPECT_LE(r.replay_occluded, r.rays_cast);
  EXPECT_LE(r.naive_occluded, r.naive_segments);
  EXPECT_DOUBLE_EQ(r.rays_s, std::max(0.0, r.evaluate_s - r.geometric_s));
  EXPECT_LE(r.raw_replay_s,
            std::min({r.replay_coherent_s, r.replay_shuffled_s, r.replay_single_s}));
  EXPECT_EQ(r.points_with_candidate + r.points_without_candidate, r.task_points);
  std::uint64_t by_reason = 0;
  for (std::uint64_t n : r.points_by_reason) by_reason += n;
  EXPECT_EQ(by_reason, r.task_points);
  // A point with no candidate sensor gets no ray; each other point at least one.
  EXPECT_GE(r.rays_cast, r.points_with_candidate);
  EXPECT_GT(r.H, 0);
  // The machine reference did its work: its count of the pairs inside the receiver pyramids
  // is InReceiverPyramid's (eq. 13, in the sensor frame) over every pair.
  {
    const auto session = OpenSession(city.scene, SessionOptions{});
    const std::vector<PlacedSensor> placed = PlaceSensors(session->scene.sensors, session->world);
    const std::vector<SensorFrameT<double>> frames = SensorFrames(placed);
    const TaskPoints& tp = session->world.points;
    std::uint64_t inside = 0;
    for (std::size_t i = 0; i < placed.size(); ++i)
      for (std::size_t t = 0; t < tp.size(); ++t)
        inside += InReceiverPyramid(
            session->scene.geometry[placed[i].model].region,
            frames[i].world_from_sensor.transpose() * (tp.Centroid(t) - frames[i].position));
    // The world-frame planes round differently from Rᵀ (x − r_s): a point within rounding of
    // a face may count on either side (none does in this scene; a few would be allowed).
    EXPECT_NEAR(static_cast<double>(r.reference_inside), static_cast<double>(inside), 2.0);
    EXPECT_GT(inside, 50u);
  }
  EXPECT_EQ(r.reference_samples.size(), 2u);
  EXPECT_GT(r.reference_ns_per_pair, 0);
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0}), 2.5);
}

// --optimizer-steps runs `optimize`'s gradient run itself: the same rays as
// RunGradientOptimizer over as many steps from the scene's sensors, per-step times from every
// run, their ratio to the evaluation; without it, none of that; a count below 1 is a usage
// error (exit 2).
TEST(Bench, OptimizerStepsAreTheOptimizersRun) {
  SmallCity city(3);
  BenchOptions o;
  o.repeat = 2;
  o.optimizer_steps = 3;
  const BenchResult r = RunBench(city.scene, o);
  EXPECT_EQ(r.optimizer_steps, 3);
  ASSERT_EQ(r.optimizer_step_samples.size(), 2u);
  for (double x : r.optimizer_step_samples) EXPECT_TRUE(std::isfinite(x) && x > 0) << x;
  EXPECT_DOUBLE_EQ(r.optimizer_step_s, Median(r.optimizer_step_samples));
  EXPECT_DOUBLE_EQ(r.optimizer_step_over_evaluate, r.optimizer_step_s / r.evaluate_s);
  {
    const auto session = OpenSession(city.scene, SessionOptions{});
    const Evaluator evaluator = session->MakeEvaluator();
    GradientRunOptions go;
    go.duration = 3 * session->scene.optimize.dt;
    const GradientRunResult run = RunGradientOptimizer(evaluator, session->scene.sensors, go);
    ASSERT_EQ(run.trajectory.size(), 4u);
    EXPECT_EQ(r.optimizer_rays, run.rays_cast);
    EXPECT_GT(run.rays_cast, r.rays_cast);  // the first evaluation's rays, and more
  }
  o.optimizer_steps = 0;
  o.repeat = 1;
  const BenchResult none = RunBench(city.scene, o);
  EXPECT_EQ(none.optimizer_steps, 0);
  EXPECT_TRUE(none.optimizer_step_samples.empty());
  EXPECT_EQ(none.optimizer_step_s, 0);

  const fs::path json = city.dir / "bench.json";
  const auto cli = test::RunCli("bench " + city.scene.string() +
                                " --repeat 1 --optimizer-steps 2 --quiet --json " + json.string());
  ASSERT_EQ(cli.status, 0) << cli.err;
  EXPECT_NE(cli.out.find("per step of 2"), std::string::npos) << cli.out;
  const std::string j = test::ReadText(json);
  EXPECT_EQ(JsonNumber(j, "optimizer_steps"), 2);
  EXPECT_GT(JsonNumber(j, "optimizer_step_s"), 0);
  EXPECT_GT(JsonNumber(j, "optimizer_step_over_evaluate"), 0);
  EXPECT_GT(JsonNumber(j, "optimizer_rays"), 0);
  EXPECT_NE(j.find("\"optimizer_step\": ["), std::string::npos) << j;
  const auto bad = test::RunCli("bench " + city.scene.string() + " --optimizer-steps 0 --quiet");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--optimizer-steps"), std::string::npos) << bad.err;
}

TEST(Bench, SkipMissingData) {
  const fs::path dir = test::TempDir("bench_missing");
  test::WriteText(dir / "scene.yaml", R"(scene:
  mesh: [absent.ply]
models:
  m: {receiver_fov_deg: [90, 30], pixels: [8, 2], pulse_width_ns: 10, nominal_range: 20}
application:
  acceptable_view_angle_deg: 70
sensors:
  - {model: m, position: [0, 0, 5], rotation_deg: [180, 0, 0]}
)");
  const auto skipped =
      test::RunCli("bench " + (dir / "scene.yaml").string() + " --skip-missing --quiet");
  EXPECT_EQ(skipped.status, 0) << skipped.err;
  EXPECT_NE(skipped.out.find("skipped: data absent"), std::string::npos) << skipped.out;
  const auto failed = test::RunCli("bench " + (dir / "scene.yaml").string() + " --quiet");
  EXPECT_EQ(failed.status, 2);
  EXPECT_NE(failed.err.find("absent.ply"), std::string::npos) << failed.err;
  const auto bad = test::RunCli("bench " + (dir / "scene.yaml").string() + " --repeat 0");
  EXPECT_EQ(bad.status, 2);
  fs::remove_all(dir);
}

// data/bench/linz_fine.yaml is what data/bench/make.sh writes from linz.yaml: a comment line,
// then linz.yaml with `max_edge: 4` first in its scene section.
TEST(Bench, LinzFineIsLinzWithMaxEdgeFour) {
  const fs::path bench = fs::path(FLASHCOV_SOURCE_DIR) / "data" / "bench";
  const std::string linz = test::ReadText(bench / "linz.yaml");
  const std::string fine = test::ReadText(bench / "linz_fine.yaml");
  ASSERT_FALSE(linz.empty());
  const std::string header =
      "# linz.yaml with scene.max_edge: 4 (task points of at most 4 m); written by "
      "data/bench/make.sh.\n";
  const std::string expected = header + test::Sub(linz, "\nscene:\n", "\nscene:\n  max_edge: 4\n");
  EXPECT_EQ(fine, expected);
  const Scene a = ParseScene(linz, "linz.yaml", bench, {}, /*check_mesh_files=*/false);
  const Scene b = ParseScene(fine, "linz_fine.yaml", bench, {}, /*check_mesh_files=*/false);
  EXPECT_EQ(a.max_edge, 0);
  EXPECT_EQ(b.max_edge, 4);
  EXPECT_EQ(b.meshes, a.meshes);
  EXPECT_EQ(b.sensors.size(), a.sensors.size());
}

}  // namespace
}  // namespace flashcov
