// flashcov bench: times the evaluation and its raw-Embree baselines (apps/README.md "bench JSON").
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/evaluate_job.h"
#include "engine/base/atomic_file.h"
#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "engine/coverage/session.h"
#include "engine/tools/bench.h"
#include "engine/world/scene.h"
#include "sensors/error.h"

namespace flashcov::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kHelp =
    "usage: flashcov bench SCENE.yaml [--repeat K] [--json FILE] [--skip-missing]\n"
    "                      [--optimizer-steps N] [--outputs LIST] [--threads N] [--quiet]\n"
    "Times the coverage evaluation of the scene's sensors and two raw-Embree baselines, and\n"
    "prints a table of medians over K repeats (default 3):\n"
    "  load, bvh    a fresh session per repeat: scene parse + mesh read + task points; BVH build\n"
    "  geometric    the evaluator's geometric steps alone, the same code: block culling, the\n"
    "               measure of every remaining pair, candidates, and the reason (nearest\n"
    "               sensor by d_s) of each point no sensor can cover; no rays\n"
    "  rays         evaluate - geometric (visibility rays, their bookkeeping, per-point\n"
    "               results, reasons of occluded points, reductions)\n"
    "  evaluate     the whole evaluation; gradient: dH/dq on its cells\n"
    "  no rays      the evaluation with occlusion off (everything but the rays)\n"
    "  raw replay   the evaluator's own segments (recorded in one extra, untimed evaluation)\n"
    "               through raw Embree: recorded order with rtcOccluded1M, shuffled with\n"
    "               rtcOccluded1M, recorded with rtcOccluded1; the fastest is raw_replay_s\n"
    "  naive raw    one segment per (task point, sensor) pair, streamed block by block\n"
    "with the ratios (evaluate - geometric) / raw_replay and naive_raw / evaluate, the rays\n"
    "saved, the task points by reason and the peak resident memory. The first ratio also\n"
    "comes from max(K, 5) back-to-back triples (geometric pass, evaluation, replay),\n"
    "robust to a shared machine's drift over the run.\n"
    "--optimizer-steps N also runs `optimize`'s control law from the scene's sensors for N\n"
    "steps, K times, and prints the time per step as `optimize` reports it (its first\n"
    "evaluation included) and over the evaluation's.\n"
    "--outputs LIST (evaluate's names: report, heatmap, sensor_maps, coverage_ply,\n"
    "sensors_ply) also runs `evaluate` once with those outputs into a temporary folder\n"
    "(removed afterwards) and prints the seconds of each output and of the whole run.\n"
    "--json FILE writes apps/README.md's bench JSON (plus documented extras, "
    "data/bench/README.md).\n"
    "--skip-missing: when a mesh of the scene does not exist, print 'skipped: data absent'\n"
    "and exit 0 (for the bundled scenes whose data is optional).";

// The scene's mesh files that do not exist (the scene file itself must).
std::vector<fs::path> MissingMeshes(const fs::path& scene_file) {
  std::ifstream in(scene_file, std::ios::binary);
  if (!in) throw InputError(scene_file.string(), "", "cannot open the scene file");
  std::stringstream text;
  text << in.rdbuf();
  SceneLoadOptions lo;
  lo.allow_no_sensors = true;
  const Scene scene = ParseScene(text.str(), scene_file, scene_file.parent_path(), lo,
                                 /*check_mesh_files=*/false);
  std::vector<fs::path> missing;
  for (const fs::path& m : scene.meshes)
    if (!fs::exists(m)) missing.push_back(m);
  return missing;
}

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.4f s" : "%.2f s", s);
  return buf;
}

std::string Millions(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f M", x * 1e-6);
  return buf;
}

double Ratio(double a, double b) {
  return b > 0 ? a / b : 0.0;
}

void PrintTable(const BenchResult& r, const std::string& scene) {
  const auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  std::printf("bench %s\n", scene.c_str());
  std::printf(
      "  %llu triangles, %llu task points, %llu sensors, %d threads, %d repeats (medians)\n",
      u(r.triangles), u(r.task_points), u(r.sensors), r.threads, r.repeat);
  std::printf("  machine: %s, %d logical CPUs, SIMD %s\n", r.cpu_model.c_str(), r.logical_cpus,
              r.simd.c_str());
  std::printf(
      "  reference: %.3f ns/pair (receiver-pyramid membership of every pair, cache-blocked);"
      " geometric pass %.1fx that\n",
      r.reference_ns_per_pair, Ratio(r.geometric_ns_per_pair, r.reference_ns_per_pair));
  std::printf("  %-12s %12s  %s\n", "load", Seconds(r.load_s).c_str(),
              "fresh session per repeat: scene parse + mesh read + task points");
  std::printf("  %-12s %12s  %s\n", "bvh", Seconds(r.bvh_s).c_str(), "Embree BVH build");
  std::printf(
      "  %-12s %12s  %llu pairs (%llu culled by block bounds), %.2f ns/pair (wall clock, all "
      "threads)\n",
      "geometric", Seconds(r.geometric_s).c_str(), u(r.pairs), u(r.culled_pairs),
      r.geometric_ns_per_pair);
  std::printf("  %-12s %12s  evaluate - geometric: %llu rays, %s rays/s\n", "rays",
              Seconds(r.rays_s).c_str(), u(r.rays_cast), Millions(r.rays_per_s).c_str());
  std::printf("  %-12s %12s  %s task points/s\n", "evaluate", Seconds(r.evaluate_s).c_str(),
              Millions(r.task_points_per_s).c_str());
  std::printf("  %-12s %12s  the evaluation with occlusion off (no rays): rays inside it cost %s\n",
              "no rays", Seconds(r.evaluate_no_rays_s).c_str(),
              Seconds(std::max(0.0, r.evaluate_s - r.evaluate_no_rays_s)).c_str());
  std::printf("  %-12s %12s\n", "gradient", Seconds(r.gradient_s).c_str());
  std::printf("  %-12s %12s  fastest: %s (%s rays/s)\n", "raw replay",
              Seconds(r.raw_replay_s).c_str(), r.raw_replay_config.c_str(),
              Millions(Ratio(static_cast<double>(r.rays_cast), r.raw_replay_s)).c_str());
  std::printf("  %-12s %12s  coherent rtcOccluded1M (%llu occluded)\n", "",
              Seconds(r.replay_coherent_s).c_str(), u(r.replay_occluded));
  std::printf("  %-12s %12s  shuffled rtcOccluded1M (%llu answers differ)\n", "",
              Seconds(r.replay_shuffled_s).c_str(), u(r.replay_mismatch_shuffled));
  std::printf("  %-12s %12s  coherent rtcOccluded1 (%llu answers differ)\n", "",
              Seconds(r.replay_single_s).c_str(), u(r.replay_mismatch_single));
  std::printf("  %-12s %12s  %llu segments (%llu occluded), %s rays/s\n", "naive raw",
              Seconds(r.naive_raw_s).c_str(), u(r.naive_segments), u(r.naive_occluded),
              Millions(Ratio(static_cast<double>(r.naive_segments), r.naive_raw_s)).c_str());
  std::printf("  ratios: (evaluate - geometric) / raw_replay = %.3f, naive_raw / evaluate = %.3f\n",
              Ratio(r.rays_s, r.raw_replay_s), Ratio(r.naive_raw_s, r.evaluate_s));
  if (!r.paired_ratio_samples.empty()) {
    const auto [lo, hi] =
        std::minmax_element(r.paired_ratio_samples.begin(), r.paired_ratio_samples.end());
    std::printf(
        "          the same from back-to-back triples (geometric, evaluate, replay) = %.3f "
        "(median of %zu, %.3f-%.3f)\n",
        r.paired_ratio, r.paired_ratio_samples.size(), *lo, *hi);
  }
  if (!r.outputs_s.empty()) {
    std::printf(
        "  %-12s %12s  one `evaluate` run with these outputs, parse to commit: %.3f x "
        "evaluate\n",
        "whole", Seconds(r.whole_s).c_str(), Ratio(r.whole_s, r.evaluate_s));
    for (const auto& [name, seconds] : r.outputs_s)
      std::printf("    %-12s %10s\n", name.c_str(), Seconds(seconds).c_str());
  }
  if (r.optimizer_steps > 0)
    std::printf(
        "  %-12s %12s  per step of %d (median of %zu runs, %llu rays a run); %.3f x the "
        "evaluation\n",
        "optimizer", Seconds(r.optimizer_step_s).c_str(), r.optimizer_steps,
        r.optimizer_step_samples.size(), u(r.optimizer_rays), r.optimizer_step_over_evaluate);
  if (r.optimizer_steps > 0)
    std::printf("  %-12s %llu pairs, %.1f MiB (%.1f bytes a pair)\n", "vis. cache",
                u(r.optimizer_cache_pairs),
                static_cast<double>(r.optimizer_cache_bytes) / (1 << 20),
                Ratio(static_cast<double>(r.optimizer_cache_bytes),
                      static_cast<double>(r.optimizer_cache_pairs)));
  std::printf(
      "  rays: naive %llu, cast %llu, saved %lld (%.2f %%)\n", u(r.naive_rays), u(r.rays_cast),
      static_cast<long long>(r.naive_rays) - static_cast<long long>(r.rays_cast),
      100.0 * (1.0 - Ratio(static_cast<double>(r.rays_cast), static_cast<double>(r.naive_rays))));
  std::printf(
      "  work avoided: %llu pairs below the coverage floor (%llu of them culled by block "
      "bounds), %llu candidates after a point's first visible one (early termination); "
      "%llu pairs asked\n",
      u(r.naive_rays - r.candidate_pairs), u(r.culled_pairs),
      u(r.candidate_pairs - r.requested_pairs), u(r.requested_pairs));
  std::printf("  task points: %llu with a candidate sensor, %llu without (no ray); by reason:",
              u(r.points_with_candidate), u(r.points_without_candidate));
  for (int i = 0; i < kReasonCount; ++i)
    std::printf(" %s %llu", ReasonName(static_cast<Reason>(i)),
                u(r.points_by_reason[static_cast<std::size_t>(i)]));
  std::printf("\n  H = %.6g, covered fraction = %.6g\n", r.H, r.covered_fraction);
  std::printf("  peak RSS %.1f MiB (%.1f bytes/triangle); with the baselines %.1f MiB\n",
              static_cast<double>(r.peak_rss_bytes) / (1 << 20), r.bytes_per_triangle,
              static_cast<double>(r.peak_rss_total_bytes) / (1 << 20));
}

// --outputs: one whole `evaluate` run of the scene writing `outputs` into a temporary folder,
// removed afterwards, timed from the scene parse to the commit.
void TimeWholeRun(const Args& args, const fs::path& scene_file, const OutputChoice& outputs,
                  BenchResult& r) {
  struct RemovedAfter {
    fs::path dir;
    ~RemovedAfter() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } tmp{fs::temp_directory_path() / ("flashcov-bench-" + std::to_string(::getpid()))};
  std::error_code ec;
  fs::remove_all(tmp.dir, ec);  // a reused pid's leftovers
  EvaluateJob job;
  job.scene_file = scene_file.string();
  job.out_dir = tmp.dir;
  job.outputs = outputs;
  job.quiet = args.quiet();
  const auto t0 = std::chrono::steady_clock::now();
  const EvaluateSummary sum = RunEvaluateJob(args, job, LoadScene(scene_file));
  r.whole_s = SecondsSince(t0);
  r.outputs_s = sum.timings.outputs;
}

}  // namespace

int Bench(int argc, char** argv) {
  Args args("bench", argc, argv, {"--repeat", "--json", "--optimizer-steps", "--outputs"},
            {"--skip-missing"});
  if (args.help()) {
    std::puts(kHelp);
    return 0;
  }
  const fs::path scene_file = args.One("scene file");
  BenchOptions bo;
  if (args.Has("--repeat")) {
    const long long k = args.Integer("--repeat");
    if (k < 1 || k > 1000) throw UsageError("flashcov bench: --repeat must be in [1, 1000]");
    bo.repeat = static_cast<int>(k);
  }
  if (args.Has("--optimizer-steps")) {
    const long long n = args.Integer("--optimizer-steps");
    if (n < 1 || n > 100000)
      throw UsageError("flashcov bench: --optimizer-steps must be in [1, 100000]");
    bo.optimizer_steps = static_cast<int>(n);
  }
  if (args.Has("--skip-missing")) {
    const std::vector<fs::path> missing = MissingMeshes(scene_file);
    if (!missing.empty()) {
      std::printf("bench %s: skipped: data absent (%s)\n", scene_file.string().c_str(),
                  missing.front().string().c_str());
      return 0;
    }
  }
  // The names are checked now, not after a long run.
  std::optional<OutputChoice> outputs;
  if (args.Has("--outputs")) outputs = ChooseOutputs(args, LoadScene(scene_file), kEvaluateOutputs);
  std::optional<fs::path> json;
  if (args.Has("--json")) {
    json = fs::path(args.Get("--json"));
    // Fail now, not after a long run, when the JSON cannot be written.
    if (json->has_parent_path()) EnsureWritableDir(json->parent_path());
  }
  ThreadLimit limit(args.threads());
  bo.threads = args.threads();
  Progress progress("bench", args.quiet());
  bo.progress = [&](const std::string& stage, double f) {
    progress.Update(f, stage + "          ");
  };
  BenchResult r = RunBench(scene_file, bo);
  progress.Done();
  if (outputs) TimeWholeRun(args, scene_file, *outputs, r);
  PrintTable(r, scene_file.string());
  if (json) WriteFileAtomic(*json, BenchJson(r, scene_file.string()));
  return 0;
}

}  // namespace flashcov::cli
