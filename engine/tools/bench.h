// The benchmark of `flashcov bench` (apps/README.md, "bench JSON"): the evaluation and its
// stages timed over several repeats, against two raw-Embree baselines in the same process:
//
//   * replay: exactly the segments the evaluator cast (recorded in one extra, untimed
//     evaluation), through RayScene in chunks spread over the threads, in three
//     configurations: recorded (coherent) order with rtcOccluded1M, shuffled order with
//     rtcOccluded1M, recorded order with rtcOccluded1. raw_replay_s is the fastest.
//   * naive: one segment per (task point, sensor) pair (MakeVisibilitySegment, receiver only),
//     generated block by block and cast at once, never materialised for the whole scene.
//
// Each repeat opens a fresh session (scene parse, mesh read, task points: load_s; BVH build:
// bvh_s), then times the geometric pass, the evaluation without rays (an extra), the
// evaluation and the gradient on it. The replays
// and the naive cast run on the last repeat's session, `repeat` times each, and so do the
// optimizer's steps when asked for. Every figure is a median over the repeats; rays_s is
// median(evaluate_s) − median(geometric_s).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace flashcov {

// The fewest paired triples a bench run times (more with --repeat K > 5).
constexpr int kMinPairedTriples = 5;

struct BenchOptions {
  int repeat = 3;                   // ≥ 1
  int threads = 0;                  // BVH build threads (0 = all); the caller holds the ThreadLimit
  std::size_t replay_chunk = 4096;  // segments per parallel task in the replays
  std::size_t naive_chunk = 4096;   // about this many naive segments per parallel task
  std::uint64_t shuffle_seed = 1;   // the shuffled replay's permutation
  // > 0: also run the gradient optimizer (sensors/README.md, "Saturation of the control law",
  // `optimize`'s control law from the scene's sensors, with blockers) for this many steps, `repeat`
  // times, on the last session.
  int optimizer_steps = 0;
  // Called from the calling thread with a stage name and the overall fraction done (0 … 1).
  std::function<void(const std::string& stage, double fraction)> progress;
};

struct BenchResult {
  // apps/README.md "bench JSON", in its order. Seconds unless named otherwise.
  double load_s = 0, bvh_s = 0, geometric_s = 0, rays_s = 0, gradient_s = 0, evaluate_s = 0;
  std::uint64_t rays_cast = 0;   // segments the evaluator cast
  std::uint64_t naive_rays = 0;  // task points × sensors
  double raw_replay_s = 0;       // the fastest replay configuration
  double naive_raw_s = 0;
  std::uint64_t pairs = 0;           // (task point, sensor) pairs of the geometric pass
  double geometric_ns_per_pair = 0;  // geometric_s · 1e9 / pairs (wall clock, all threads)
  double rays_per_s = 0;             // rays_cast / rays_s
  double task_points_per_s = 0;      // task_points / evaluate_s
  std::uint64_t peak_rss_bytes = 0;  // VmHWM after the timed repeats (before the baselines)
  double bytes_per_triangle = 0;     // peak_rss_bytes / triangles
  std::uint64_t triangles = 0;       // input triangles of the scene's meshes
  std::uint64_t task_points = 0, sensors = 0;
  int threads = 0, repeat = 0;

  // Extras (documented in data/bench/README.md).
  double evaluate_no_rays_s = 0;      // Evaluate with occlusion off (V = 1): everything but rays
  std::string raw_replay_config;      // which configuration gave raw_replay_s
  double replay_coherent_s = 0;       // recorded order, rtcOccluded1M
  double replay_shuffled_s = 0;       // shuffled order, rtcOccluded1M
  double replay_single_s = 0;         // recorded order, rtcOccluded1
  std::uint64_t replay_occluded = 0;  // segments the coherent replay found occluded
  // Segments whose answer differs from the coherent replay's (the most over the repeats):
  // Embree's packet and single-ray kernels may disagree on a ray grazing an edge.
  std::uint64_t replay_mismatch_shuffled = 0, replay_mismatch_single = 0;
  std::uint64_t culled_pairs = 0;  // pairs the evaluator settled by its block bound, unmeasured
  // Evaluation::candidate_pairs and requested_pairs: naive_rays − candidate_pairs pairs get no
  // ray by the coverage floor (culled_pairs among them), candidate_pairs − requested_pairs by
  // early termination.
  std::uint64_t candidate_pairs = 0, requested_pairs = 0;
  std::uint64_t reason_measures = 0;  // Evaluation::reason_measures
  std::uint64_t naive_segments = 0;   // naive pairs with a non-empty segment (cast)
  std::uint64_t naive_occluded = 0;
  std::uint64_t peak_rss_total_bytes = 0;  // VmHWM at the end, baselines included
  // The ray-efficiency ratio from back-to-back triples (geometric pass, evaluation, the chosen
  // replay configuration; max(K, kMinPairedTriples) of them after the replays): each ratio's
  // three timings lie within a second, so the drift of a shared machine over a run cancels;
  // median and samples.
  double paired_ratio = 0;
  std::vector<double> paired_ratio_samples;
  double H = 0, covered_fraction = 0;  // of the evaluation, for a sanity check
  // Task points by reason (sensors/README.md, "Reason") (counts, not areas), in Reason order.
  std::vector<std::uint64_t> points_by_reason;
  std::uint64_t points_with_candidate = 0;     // points with at least one pair worth a ray
  std::uint64_t points_without_candidate = 0;  // no sensor can cover them: no ray at all
  // Per-repeat samples, in repeat order.
  std::vector<double> load_samples, bvh_samples, geometric_samples, evaluate_samples,
      gradient_samples, evaluate_no_rays_samples, replay_samples, naive_samples;
  // The three timings of each paired triple, in triple order (paired_ratio_samples[k] is
  // (evaluate − geometric) / replay of the k-th).
  std::vector<double> paired_geometric_samples, paired_evaluate_samples, paired_replay_samples;
  double geometric_checksum = 0;
  // The machine the figures came from (they are absolute, and machines differ 3-4×): the
  // CPU model (/proc/cpuinfo; "unknown" elsewhere), the logical CPUs, and the widest SIMD
  // level the evaluator's kernels use.
  std::string cpu_model;
  int logical_cpus = 0;
  std::string simd;
  // A reference kernel timed in the same run (bench.cc, ReferenceMembership): whether each
  // (task point, sensor) pair lies in the sensor's receiver pyramid, cache-blocked, on all
  // threads. Its ns per pair measure the machine; geometric_ns_per_pair over it, much less so.
  double reference_ns_per_pair = 0;
  std::uint64_t reference_inside = 0;  // pairs inside (a check that the work was done)
  std::vector<double> reference_samples;
  // With optimizer_steps > 0: the optimizer's run (its first evaluation, which fills the
  // visibility cache, and its steps: gradient, Euler step, frozen H, evaluation) per step, as
  // `optimize` reports it (timings_s.evaluate / steps); median and samples; the same over
  // evaluate_s, which the machine's speed cancels from; and the rays of one run.
  int optimizer_steps = 0;
  double optimizer_step_s = 0;
  std::vector<double> optimizer_step_samples;
  double optimizer_step_over_evaluate = 0;
  std::uint64_t optimizer_rays = 0;
  // The run's visibility cache at its largest: pairs stored and their bytes (a run's).
  std::uint64_t optimizer_cache_pairs = 0, optimizer_cache_bytes = 0;
  // With `flashcov bench --outputs LIST` (filled by the app after RunBench; empty and 0
  // without): one whole `evaluate` run of the scene writing those outputs into a temporary
  // folder, its seconds per output (run.json's timings_s.outputs, in the order written) and
  // its wall time from the scene parse to the commit.
  std::vector<std::pair<std::string, double>> outputs_s;
  double whole_s = 0;
};

// Runs the benchmark on a scene file. Throws InputError on bad input.
BenchResult RunBench(const std::filesystem::path& scene_file, const BenchOptions& options);

// apps/README.md's keys first, then the extras.
std::string BenchJson(const BenchResult& r, const std::string& scene);

// Peak resident set size of this process so far (VmHWM; getrusage as a fallback), bytes.
std::uint64_t PeakRssBytes();

// The CPU model of this machine ("model name" of /proc/cpuinfo), or "unknown".
std::string CpuModel();

// The number of threads parallel loops may use now.
int ActiveThreads();

// The median of a non-empty list (the mean of the middle two for an even count).
double Median(std::vector<double> v);

}  // namespace flashcov
