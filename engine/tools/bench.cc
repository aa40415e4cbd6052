#include "engine/tools/bench.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <string>
#include <thread>

#include "engine/base/json.h"
#include "engine/base/parallel.h"
#include "engine/coverage/evaluator.h"
#include "engine/coverage/session.h"
#include "engine/optimize/optimizer.h"
#include "engine/tools/gencity.h"
#include "sensors/error.h"

namespace flashcov {

namespace {

using Clock = std::chrono::steady_clock;

// Task points per block of the candidate analysis (any fixed size: only counts come out).
constexpr std::size_t kAnalysisBlock = 1024;

// The segments in chunks of `chunk`, one chunk per parallel task; occluded[i] per segment.
template <class Cast>
double TimeReplay(const std::vector<Segment>& segments, std::size_t chunk,
                  std::vector<std::uint8_t>& occluded, const Cast& cast) {
  occluded.assign(segments.size(), 0);
  const auto t0 = Clock::now();
  ParallelForBlocks(BlockCount(segments.size(), chunk), [&](std::size_t b) {
    const std::size_t s0 = b * chunk, n = std::min(chunk, segments.size() - s0);
    cast(segments.data() + s0, n, occluded.data() + s0);
  });
  return SecondsSince(t0);
}

std::uint64_t CountOccluded(const std::vector<std::uint8_t>& occluded) {
  return static_cast<std::uint64_t>(std::count(occluded.begin(), occluded.end(), std::uint8_t{1}));
}

struct NaiveCount {
  std::uint64_t segments = 0, occluded = 0;
};

// One segment per (task point, sensor) pair, block by block: a block of points × every
// sensor, sensor-major (coherent origins), generated and cast by the task that owns it.
NaiveCount NaiveCast(const World& world, const Scene& scene, const RayScene& rays,
                     const std::vector<PlacedSensor>& sensors, std::size_t chunk) {
  const TaskPoints& tp = world.points;
  const std::size_t S = std::max<std::size_t>(1, sensors.size());
  const std::size_t block = std::max<std::size_t>(1, chunk / S);
  const std::size_t n_blocks = BlockCount(tp.size(), block);
  std::vector<NaiveCount> counts(n_blocks);
  ParallelForBlocks(n_blocks, [&](std::size_t b) {
    // Per task, not per thread: one small allocation per ~4096 rays, off the hot loop.
    std::vector<Segment> segments;
    segments.reserve(block * S);
    const std::size_t p0 = b * block, p1 = std::min(tp.size(), p0 + block);
    for (const PlacedSensor& s : sensors)
      for (std::size_t t = p0; t < p1; ++t) {
        Segment seg;
        if (MakeVisibilitySegment(s.pose.position, tp.Centroid(t), tp.Normal(t),
                                  scene.app.segment_margin, world.max_abs_coord, seg))
          segments.push_back(seg);
      }
    std::vector<std::uint8_t> occluded(segments.size());
    rays.Occluded(segments.data(), segments.size(), occluded.data());
    counts[b].segments = segments.size();
    counts[b].occluded =
        static_cast<std::uint64_t>(std::count(occluded.begin(), occluded.end(), 1));
  });
  NaiveCount total;
  for (const NaiveCount& c : counts) total.segments += c.segments, total.occluded += c.occluded;
  return total;
}

// Pairs worth a ray under the evaluator's rule (sensors/README.md, "Coverage floor"): points
// without any.
struct CandidateCount {
  std::uint64_t with = 0, without = 0;
};

CandidateCount CountCandidates(const World& world, const Scene& scene,
                               const std::vector<PlacedSensor>& sensors) {
  const TaskPoints& tp = world.points;
  const std::vector<SensorFrameT<double>> frames = SensorFrames(sensors);
  const std::size_t n_blocks = BlockCount(tp.size(), kAnalysisBlock);
  std::vector<std::uint64_t> with(n_blocks, 0);
  ParallelForBlocks(n_blocks, [&](std::size_t b) {
    const std::size_t p0 = b * kAnalysisBlock, p1 = std::min(tp.size(), p0 + kAnalysisBlock);
    for (std::size_t t = p0; t < p1; ++t) {
      for (std::size_t i = 0; i < sensors.size(); ++i) {
        const auto m = MeasurePoint<double>(scene.geometry[sensors[i].model], frames[i],
                                            tp.Centroid(t), tp.Normal(t));
        if ((m.coverage > 0 && m.coverage >= scene.app.coverage_floor) ||
            GeometricallyCovered(m.gamma, m.psi)) {
          ++with[b];
          break;
        }
      }
    }
  });
  CandidateCount c;
  c.with = std::accumulate(with.begin(), with.end(), std::uint64_t{0});
  c.without = tp.size() - c.with;
  return c;
}

// The machine reference (BenchResult::reference_ns_per_pair): for every task point and sensor,
// whether the point lies inside the four planes of the sensor's receiver pyramid (eq. 13:
// |p_x| ≤ tan(θ_a / 2) p_z, |p_y| ≤ tan(θ_e / 2) p_z with p = Rᵀ (x − r_s)), as four affine
// tests w · x + b ≤ 0 in the world frame, over blocks of kReferenceBlock points (in L1) ×
// every sensor, on all threads. Fixed code that shares nothing with the evaluator, so that its
// time measures the machine, not flashcov. Returns the pairs inside.
constexpr std::size_t kReferenceBlock = 1024;

struct ReferencePlanes {
  double w[4][3];
  double b[4];
};

// The points j < n inside the four planes, in AVX2 lanes where the CPU has them (as the
// evaluator's kernels): the constants in registers and no branch, a loop the compiler
// vectorises.
__attribute__((target_clones("avx2", "default"))) std::uint64_t CountInside(
    const ReferencePlanes& pl, const double* x, const double* y, const double* z, std::size_t n) {
  const double b0 = pl.b[0], b1 = pl.b[1], b2 = pl.b[2], b3 = pl.b[3];
  const double a0 = pl.w[0][0], a1 = pl.w[0][1], a2 = pl.w[0][2];
  const double c0 = pl.w[1][0], c1 = pl.w[1][1], c2 = pl.w[1][2];
  const double d0 = pl.w[2][0], d1 = pl.w[2][1], d2 = pl.w[2][2];
  const double e0 = pl.w[3][0], e1 = pl.w[3][1], e2 = pl.w[3][2];
  double in = 0;  // a count (exact in a double)
  for (std::size_t j = 0; j < n; ++j) {
    const double px = x[j], py = y[j], pz = z[j];
    const double f0 = ((b0 + a0 * px) + a1 * py) + a2 * pz;
    const double f1 = ((b1 + c0 * px) + c1 * py) + c2 * pz;
    const double f2 = ((b2 + d0 * px) + d1 * py) + d2 * pz;
    const double f3 = ((b3 + e0 * px) + e1 * py) + e2 * pz;
    in += std::max(std::max(f0, f1), std::max(f2, f3)) <= 0 ? 1.0 : 0.0;
  }
  return static_cast<std::uint64_t>(in);
}

std::uint64_t ReferenceMembership(const TaskPoints& tp, const Scene& scene,
                                  const std::vector<PlacedSensor>& sensors) {
  std::vector<ReferencePlanes> planes(sensors.size());
  const std::vector<SensorFrameT<double>> frames = SensorFrames(sensors);
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const SensingRegion& region = scene.geometry[static_cast<std::size_t>(sensors[i].model)].region;
    const double ta = region.tan_half_az, te = region.tan_half_el;
    const Mat3& r = frames[i].world_from_sensor;
    const Vec3 w[4] = {r.col(0) - ta * r.col(2), -r.col(0) - ta * r.col(2),
                       r.col(1) - te * r.col(2), -r.col(1) - te * r.col(2)};
    for (int k = 0; k < 4; ++k) {
      for (int d = 0; d < 3; ++d) planes[i].w[k][d] = w[k][d];
      planes[i].b[k] = -w[k].dot(frames[i].position);
    }
  }
  const std::size_t n_blocks = BlockCount(tp.size(), kReferenceBlock);
  std::vector<std::uint64_t> inside(n_blocks, 0);
  ParallelForBlocks(n_blocks, [&](std::size_t blk) {
    const std::size_t p0 = blk * kReferenceBlock, n = std::min(tp.size() - p0, kReferenceBlock);
    const double* x = &tp.cx[p0];
    const double* y = &tp.cy[p0];
    const double* z = &tp.cz[p0];
    std::uint64_t count = 0;
    for (const ReferencePlanes& pl : planes) count += CountInside(pl, x, y, z, n);
    inside[blk] = count;
  });
  return std::accumulate(inside.begin(), inside.end(), std::uint64_t{0});
}

// A deterministic Fisher-Yates shuffle (splitmix64, no standard distribution).
void Shuffle(std::vector<std::uint32_t>& v, std::uint64_t seed) {
  SplitMix64 rng(seed);
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.Below(i)]);
}

double Ratio(double a, double b) {
  return b > 0 ? a / b : 0.0;
}

}  // namespace

double Median(std::vector<double> v) {
  FLASHCOV_CHECK(!v.empty());
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::uint64_t PeakRssBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) {
      const std::uint64_t kib = std::stoull(line.substr(6));  // "VmHWM:   123456 kB"
      return kib * 1024;
    }
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::uint64_t>(usage.ru_maxrss) * 1024;  // kilobytes on Linux
}

std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) != 0) continue;  // "model name\t: Intel(R) Xeon(R) …"
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) break;
    const std::size_t first = line.find_first_not_of(" \t", colon + 1);
    if (first == std::string::npos) break;
    return line.substr(first, line.find_last_not_of(" \t\r") + 1 - first);
  }
  return "unknown";
}

int ActiveThreads() {
  return static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

namespace {

// What RunBench's steps share: the options, the progress (`step` of `steps` done), the session
// of the last timed repeat with its sensors and evaluation, and the result being filled.
struct BenchState {
  BenchState(const BenchOptions& o, BenchResult& result)
      : options(o), K(o.repeat), steps(ProgressSteps(o)), r(result) {}

  // Steps for the progress fraction: per repeat open, geometric, evaluate without rays,
  // evaluate, gradient; then the recording, K × 3 replays, max(K, kMinPairedTriples) paired
  // triples, K naive casts, K optimizer runs when asked for, and the analysis.
  static double ProgressSteps(const BenchOptions& o) {
    const int K = o.repeat;
    return 5.0 * K + 1 + 3.0 * K + std::max(K, kMinPairedTriples) + K +
           (o.optimizer_steps > 0 ? K : 0) + 1;
  }

  void Report(const std::string& stage, double within = 0) const {
    if (options.progress) options.progress(stage, std::min(1.0, (step + within) / steps));
  }

  const BenchOptions& options;
  const int K;  // repeats
  const double steps;
  double step = 0;
  BenchResult& r;
  std::unique_ptr<Session> session;
  Evaluation ev;
  std::vector<PlacedSensor> sensors;
};

// " k/K" after a stage's name.
std::string OfRepeats(int k, int K) {
  return " " + std::to_string(k + 1) + "/" + std::to_string(K);
}

void DescribeMachine(BenchResult& r) {
  r.threads = ActiveThreads();
  r.cpu_model = CpuModel();
  // hardware_concurrency() may be 0 ("not computable"); the online CPUs then.
  r.logical_cpus = static_cast<int>(std::thread::hardware_concurrency());
  if (r.logical_cpus <= 0)
    r.logical_cpus = static_cast<int>(std::max(0L, sysconf(_SC_NPROCESSORS_ONLN)));
  r.simd = BestSimdLevel() == SimdLevel::kAvx2   ? "avx2"
           : BestSimdLevel() == SimdLevel::kSse2 ? "sse2"
                                                 : "scalar";
}

// Repeat k of the timed steps: open (load + BVH), geometric pass, evaluation without rays,
// evaluation, gradient. The session, its sensors and the evaluation stay in `s`.
void TimedRepeat(const std::filesystem::path& scene_file, const SessionOptions& so, int k,
                 BenchState& s) {
  BenchResult& r = s.r;
  const std::string of = OfRepeats(k, s.K);
  s.Report("load + bvh" + of);
  s.ev = Evaluation{};
  s.session.reset();  // one world in memory at a time
  s.session = OpenSession(scene_file, so);
  s.step += 1;
  r.load_samples.push_back(s.session->load_s);
  r.bvh_samples.push_back(s.session->bvh_s);
  const Evaluator evaluator = s.session->MakeEvaluator();
  s.sensors = PlaceSensors(s.session->scene.sensors, s.session->world);

  s.Report("geometric" + of);
  auto t0 = Clock::now();
  r.geometric_checksum = evaluator.GeometricPassChecksum(s.sensors);
  r.geometric_samples.push_back(SecondsSince(t0));
  s.step += 1;

  // The evaluation without rays (V = 1): geometric pass, candidate bookkeeping, reasons
  // and reductions; evaluate_s minus this is what the rays cost inside the evaluator.
  s.Report("evaluate without rays" + of);
  EvaluateOptions no_rays;
  no_rays.occlusion = false;
  t0 = Clock::now();
  evaluator.Evaluate(s.sensors, no_rays);
  r.evaluate_no_rays_samples.push_back(SecondsSince(t0));
  s.step += 1;

  EvaluateOptions eo;
  eo.occlusion = s.session->scene.app.occlusion_enabled;
  const std::string stage = "evaluate" + of;
  eo.progress = [&](double f) { s.Report(stage, f); };
  s.Report(stage);
  t0 = Clock::now();
  s.ev = evaluator.Evaluate(s.sensors, eo);
  r.evaluate_samples.push_back(SecondsSince(t0));
  s.step += 1;

  s.Report("gradient" + of);
  t0 = Clock::now();
  const std::vector<Vec6> gradient = evaluator.Gradient(s.sensors, s.ev.points);
  r.gradient_samples.push_back(SecondsSince(t0));
  s.step += 1;
  FLASHCOV_CHECK_EQ(gradient.size(), s.sensors.size());
}

void TimedRepeats(const std::filesystem::path& scene_file, BenchState& s) {
  SessionOptions so;
  so.threads = s.options.threads;
  for (int k = 0; k < s.K; ++k) TimedRepeat(scene_file, so, k, s);
}

// The counts of the scene and of the last timed evaluation.
void CopyEvaluationCounts(BenchState& s) {
  BenchResult& r = s.r;
  const Evaluation& ev = s.ev;
  r.triangles = s.session->world.input_triangles;
  r.task_points = s.session->world.points.size();
  r.sensors = s.sensors.size();
  r.rays_cast = ev.rays_cast;
  r.pairs = ev.pairs;
  r.culled_pairs = ev.culled_pairs;
  r.candidate_pairs = ev.candidate_pairs;
  r.requested_pairs = ev.requested_pairs;
  r.reason_measures = ev.reason_measures;
  r.naive_rays = r.task_points * r.sensors;
  r.H = ev.H;
  r.covered_fraction = ev.covered_fraction;
  r.points_by_reason.assign(kReasonCount, 0);
  for (std::uint8_t reason : ev.points.reason) {
    FLASHCOV_CHECK_LT(reason, kReasonCount);  // an evaluation with reasons
    ++r.points_by_reason[reason];
  }
}

// The replay configuration chosen as raw_replay_s, for the paired triples.
enum class Replay { kCoherent, kShuffled, kSingle };

// What the replay steps share: the evaluator's recorded segments, their shuffled copy through
// `perm`, the first coherent replay's answers (`reference`) and the latest ones (`occluded`).
struct ReplayState {
  std::vector<Segment> recorded;
  std::vector<std::uint32_t> perm;
  std::vector<Segment> shuffled;
  std::vector<std::uint8_t> reference, occluded;
  Replay chosen = Replay::kCoherent;
};

// Replays in chunks: rtcOccluded1M over streams, and rtcOccluded1 one ray at a time.
double TimeStream(const RayScene& rays, const std::vector<Segment>& segments, std::size_t chunk,
                  std::vector<std::uint8_t>& occluded) {
  return TimeReplay(
      segments, chunk, occluded,
      [&](const Segment* s, std::size_t n, std::uint8_t* o) { rays.Occluded(s, n, o); });
}

double TimeSingle(const RayScene& rays, const std::vector<Segment>& segments, std::size_t chunk,
                  std::vector<std::uint8_t>& occluded) {
  return TimeReplay(
      segments, chunk, occluded,
      [&](const Segment* s, std::size_t n, std::uint8_t* o) { rays.OccludedSingle(s, n, o); });
}

// The evaluator's own segments, in cast order (untimed).
void RecordSegments(BenchState& s, const Evaluator& evaluator, ReplayState& rs) {
  s.Report("record");
  s.ev = Evaluation{};  // one evaluation in memory at a time
  rs.recorded.reserve(s.r.rays_cast);
  EvaluateOptions eo;
  eo.occlusion = s.session->scene.app.occlusion_enabled;
  eo.record_segments = &rs.recorded;
  {
    const Evaluation again = evaluator.Evaluate(s.sensors, eo);
    FLASHCOV_CHECK_EQ(rs.recorded.size(), again.rays_cast);
    FLASHCOV_CHECK_EQ(again.rays_cast, s.r.rays_cast);
  }  // one evaluation in memory at a time (the paired ones below)
  s.step += 1;
}

// The shuffled copy through a permutation, so that answers can be compared segment by
// segment: Embree's packet and single-ray kernels may disagree on a ray that grazes an edge.
void ShuffleRecorded(std::uint64_t seed, ReplayState& rs) {
  FLASHCOV_CHECK_LT(rs.recorded.size(), std::size_t{0xFFFFFFFFu});
  rs.perm.resize(rs.recorded.size());
  std::iota(rs.perm.begin(), rs.perm.end(), 0u);
  Shuffle(rs.perm, seed);
  rs.shuffled.resize(rs.recorded.size());
  for (std::size_t k = 0; k < rs.perm.size(); ++k) rs.shuffled[k] = rs.recorded[rs.perm[k]];
}

// K × (coherent, shuffled, single-ray) replays, each compared with the first coherent one; the
// fastest configuration becomes raw_replay_s.
void TimeReplays(BenchState& s, const RayScene& rays, ReplayState& rs) {
  BenchResult& r = s.r;
  const std::size_t chunk = s.options.replay_chunk;
  std::vector<double> coherent, random, single;
  for (int k = 0; k < s.K; ++k) {
    const std::string of = OfRepeats(k, s.K);
    s.Report("replay coherent" + of);
    coherent.push_back(TimeStream(rays, rs.recorded, chunk, rs.occluded));
    if (k == 0) {
      rs.reference = rs.occluded;
      r.replay_occluded = CountOccluded(rs.reference);
    }
    s.step += 1;
    s.Report("replay shuffled" + of);
    random.push_back(TimeStream(rays, rs.shuffled, chunk, rs.occluded));
    std::uint64_t differ = 0;
    for (std::size_t i = 0; i < rs.perm.size(); ++i)
      differ += rs.occluded[i] != rs.reference[rs.perm[i]];
    r.replay_mismatch_shuffled = std::max(r.replay_mismatch_shuffled, differ);
    s.step += 1;
    s.Report("replay rtcOccluded1" + of);
    single.push_back(TimeSingle(rays, rs.recorded, chunk, rs.occluded));
    differ = 0;
    for (std::size_t i = 0; i < rs.occluded.size(); ++i)
      differ += rs.occluded[i] != rs.reference[i];
    r.replay_mismatch_single = std::max(r.replay_mismatch_single, differ);
    s.step += 1;
  }
  r.replay_coherent_s = Median(coherent);
  r.replay_shuffled_s = Median(random);
  r.replay_single_s = Median(single);
  r.raw_replay_s = r.replay_coherent_s;
  r.raw_replay_config = "coherent rtcOccluded1M";
  r.replay_samples = coherent;
  if (r.replay_shuffled_s < r.raw_replay_s) {
    r.raw_replay_s = r.replay_shuffled_s;
    r.raw_replay_config = "shuffled rtcOccluded1M";
    r.replay_samples = random;
    rs.chosen = Replay::kShuffled;
  }
  if (r.replay_single_s < r.raw_replay_s) {
    r.raw_replay_s = r.replay_single_s;
    r.raw_replay_config = "coherent rtcOccluded1";
    r.replay_samples = single;
    rs.chosen = Replay::kSingle;
  }

  // The permutation and the shuffled copy only serve the shuffled replay: released unless
  // it is the chosen one (less memory resident during the triples).
  std::vector<std::uint32_t>().swap(rs.perm);
  if (rs.chosen != Replay::kShuffled) std::vector<Segment>().swap(rs.shuffled);
}

// Paired triples: the geometric pass, the evaluation (as timed above) and the chosen
// replay of the recorded segments, back to back; at least kMinPairedTriples of them, as
// their median is the figure to quote on a drifting machine.
void PairedTriples(BenchState& s, const Evaluator& evaluator, const RayScene& rays,
                   ReplayState& rs) {
  BenchResult& r = s.r;
  const std::size_t chunk = s.options.replay_chunk;
  const int P = std::max(s.K, kMinPairedTriples);
  for (int k = 0; k < P; ++k) {
    s.Report("paired " + std::to_string(k + 1) + "/" + std::to_string(P));
    auto t0 = Clock::now();
    const double checksum = evaluator.GeometricPassChecksum(s.sensors);
    const double geometric = SecondsSince(t0);
    FLASHCOV_CHECK_EQ(checksum, r.geometric_checksum);
    EvaluateOptions pe;
    pe.occlusion = s.session->scene.app.occlusion_enabled;
    pe.progress = [&](double) {};  // as the timed evaluation (which reports progress)
    double evaluate = 0;
    {
      t0 = Clock::now();
      const Evaluation paired = evaluator.Evaluate(s.sensors, pe);
      evaluate = SecondsSince(t0);
      FLASHCOV_CHECK_EQ(paired.rays_cast, r.rays_cast);
    }  // freed before the replay, as in the repeats
    double replay = 0;
    if (rs.chosen == Replay::kSingle)
      replay = TimeSingle(rays, rs.recorded, chunk, rs.occluded);
    else if (rs.chosen == Replay::kShuffled)
      replay = TimeStream(rays, rs.shuffled, chunk, rs.occluded);
    else
      replay = TimeStream(rays, rs.recorded, chunk, rs.occluded);
    r.paired_ratio_samples.push_back(Ratio(std::max(0.0, evaluate - geometric), replay));
    r.paired_geometric_samples.push_back(geometric);
    r.paired_evaluate_samples.push_back(evaluate);
    r.paired_replay_samples.push_back(replay);
    s.step += 1;
  }
  r.paired_ratio = Median(r.paired_ratio_samples);
}

// The naive baseline: one segment per (task point, sensor) pair, K times.
void NaiveBaseline(BenchState& s, const RayScene& rays) {
  BenchResult& r = s.r;
  for (int k = 0; k < s.K; ++k) {
    s.Report("naive " + std::to_string(k + 1) + "/" + std::to_string(s.K));
    const auto t0 = Clock::now();
    const NaiveCount c =
        NaiveCast(s.session->world, s.session->scene, rays, s.sensors, s.options.naive_chunk);
    r.naive_samples.push_back(SecondsSince(t0));
    r.naive_segments = c.segments;
    r.naive_occluded = c.occluded;
    s.step += 1;
  }
  r.naive_raw_s = Median(r.naive_samples);
}

// The machine reference, K times after a warm-up (its first pass pages the points in).
void MachineReference(BenchState& s) {
  BenchResult& r = s.r;
  const TaskPoints& points = s.session->world.points;
  const Scene& scene = s.session->scene;
  r.reference_inside = ReferenceMembership(points, scene, s.sensors);
  for (int k = 0; k < s.K; ++k) {
    const auto t0 = Clock::now();
    FLASHCOV_CHECK_EQ(ReferenceMembership(points, scene, s.sensors), r.reference_inside);
    r.reference_samples.push_back(SecondsSince(t0));
  }
  r.reference_ns_per_pair =
      Ratio(Median(r.reference_samples) * 1e9, static_cast<double>(r.naive_rays));
}

// The optimizer's steps, as `optimize` runs them (engine/optimize/optimizer.h).
void OptimizerSteps(BenchState& s) {
  BenchResult& r = s.r;
  const BenchOptions& options = s.options;
  const Scene& scene = s.session->scene;
  r.optimizer_steps = options.optimizer_steps;
  const Evaluator evaluator = s.session->MakeEvaluator();
  GradientRunOptions go;
  go.duration = options.optimizer_steps * ControlLawFrom(scene.optimize).dt;
  go.visibility_refresh_steps = scene.optimize.visibility_refresh_steps;
  go.keep_initial_points = false;  // as optimize runs it
  for (int k = 0; k < s.K; ++k) {
    s.Report("optimizer " + std::to_string(k + 1) + "/" + std::to_string(s.K));
    go.progress = [&](double t, double duration, double) {
      s.Report("optimizer " + std::to_string(k + 1) + "/" + std::to_string(s.K), t / duration);
    };
    const auto t0 = Clock::now();
    const GradientRunResult run = RunGradientOptimizer(evaluator, scene.sensors, go);
    r.optimizer_step_samples.push_back(SecondsSince(t0) / options.optimizer_steps);
    FLASHCOV_CHECK_EQ(run.trajectory.size(), static_cast<std::size_t>(options.optimizer_steps) + 1);
    r.optimizer_rays = run.rays_cast;
    r.optimizer_cache_pairs = run.cache_pairs, r.optimizer_cache_bytes = run.cache_bytes;
    s.step += 1;
  }
  r.optimizer_step_s = Median(r.optimizer_step_samples);
}

void CandidateAnalysis(BenchState& s) {
  s.Report("analysis");
  const CandidateCount cc = CountCandidates(s.session->world, s.session->scene, s.sensors);
  s.r.points_with_candidate = cc.with;
  s.r.points_without_candidate = cc.without;
  s.step += 1;
  s.Report("done");
}

// The medians and the figures derived from them; the peak memory of the whole run last.
void Summarize(BenchResult& r) {
  r.load_s = Median(r.load_samples);
  r.bvh_s = Median(r.bvh_samples);
  r.geometric_s = Median(r.geometric_samples);
  r.evaluate_s = Median(r.evaluate_samples);
  r.gradient_s = Median(r.gradient_samples);
  r.evaluate_no_rays_s = Median(r.evaluate_no_rays_samples);
  r.rays_s = std::max(0.0, r.evaluate_s - r.geometric_s);
  r.geometric_ns_per_pair = Ratio(r.geometric_s * 1e9, static_cast<double>(r.pairs));
  r.rays_per_s = Ratio(static_cast<double>(r.rays_cast), r.rays_s);
  r.task_points_per_s = Ratio(static_cast<double>(r.task_points), r.evaluate_s);
  r.bytes_per_triangle =
      Ratio(static_cast<double>(r.peak_rss_bytes), static_cast<double>(r.triangles));
  r.optimizer_step_over_evaluate = Ratio(r.optimizer_step_s, r.evaluate_s);
  r.peak_rss_total_bytes = PeakRssBytes();
}

}  // namespace

BenchResult RunBench(const std::filesystem::path& scene_file, const BenchOptions& options) {
  FLASHCOV_CHECK_LE(1, options.repeat);
  FLASHCOV_CHECK_LE(std::size_t{1}, options.replay_chunk);
  BenchResult r;
  BenchState s(options, r);
  r.repeat = s.K;
  DescribeMachine(r);
  TimedRepeats(scene_file, s);
  r.peak_rss_bytes = PeakRssBytes();
  CopyEvaluationCounts(s);

  if (s.session->rays) {
    const RayScene& rays = *s.session->rays;
    const Evaluator evaluator = s.session->MakeEvaluator();
    ReplayState rs;
    RecordSegments(s, evaluator, rs);
    ShuffleRecorded(options.shuffle_seed, rs);
    TimeReplays(s, rays, rs);
    PairedTriples(s, evaluator, rays, rs);
    std::vector<Segment>().swap(rs.shuffled);
    std::vector<Segment>().swap(rs.recorded);
    NaiveBaseline(s, rays);
  } else {
    r.raw_replay_config = "none (occlusion off)";
    s.step += 1 + 5.0 * s.K;
  }

  MachineReference(s);
  if (options.optimizer_steps > 0) OptimizerSteps(s);
  CandidateAnalysis(s);
  Summarize(r);
  return r;
}

std::string BenchJson(const BenchResult& r, const std::string& scene) {
  JsonWriter w;
  w.BeginObject();
  w.Key("load_s").Number(r.load_s);
  w.Key("bvh_s").Number(r.bvh_s);
  w.Key("geometric_s").Number(r.geometric_s);
  w.Key("rays_s").Number(r.rays_s);
  w.Key("gradient_s").Number(r.gradient_s);
  w.Key("evaluate_s").Number(r.evaluate_s);
  w.Key("rays_cast").Int(static_cast<long long>(r.rays_cast));
  w.Key("naive_rays").Int(static_cast<long long>(r.naive_rays));
  w.Key("raw_replay_s").Number(r.raw_replay_s);
  w.Key("naive_raw_s").Number(r.naive_raw_s);
  w.Key("pairs").Int(static_cast<long long>(r.pairs));
  w.Key("geometric_ns_per_pair").Number(r.geometric_ns_per_pair);
  w.Key("rays_per_s").Number(r.rays_per_s);
  w.Key("task_points_per_s").Number(r.task_points_per_s);
  w.Key("peak_rss_bytes").Int(static_cast<long long>(r.peak_rss_bytes));
  w.Key("bytes_per_triangle").Number(r.bytes_per_triangle);
  w.Key("triangles").Int(static_cast<long long>(r.triangles));
  w.Key("task_points").Int(static_cast<long long>(r.task_points));
  w.Key("sensors").Int(static_cast<long long>(r.sensors));
  w.Key("threads").Int(r.threads);
  w.Key("repeat").Int(r.repeat);
  // Extras.
  w.Key("scene").String(scene);
  w.Key("evaluate_no_rays_s").Number(r.evaluate_no_rays_s);
  w.Key("raw_replay_config").String(r.raw_replay_config);
  w.Key("replay_coherent_s").Number(r.replay_coherent_s);
  w.Key("replay_shuffled_s").Number(r.replay_shuffled_s);
  w.Key("replay_single_s").Number(r.replay_single_s);
  w.Key("replay_occluded").Int(static_cast<long long>(r.replay_occluded));
  w.Key("replay_mismatch_shuffled").Int(static_cast<long long>(r.replay_mismatch_shuffled));
  w.Key("replay_mismatch_single").Int(static_cast<long long>(r.replay_mismatch_single));
  w.Key("culled_pairs").Int(static_cast<long long>(r.culled_pairs));
  w.Key("reason_measures").Int(static_cast<long long>(r.reason_measures));
  w.Key("naive_segments").Int(static_cast<long long>(r.naive_segments));
  w.Key("naive_occluded").Int(static_cast<long long>(r.naive_occluded));
  w.Key("rays_ratio_evaluate_minus_geometric_over_raw_replay")
      .Number(Ratio(r.rays_s, r.raw_replay_s));
  w.Key("ratio_naive_raw_over_evaluate").Number(Ratio(r.naive_raw_s, r.evaluate_s));
  w.Key("rays_ratio_paired").Number(r.paired_ratio);
  w.Key("rays_ratio_paired_samples")
      .NumberArray(r.paired_ratio_samples.data(), r.paired_ratio_samples.size());
  w.Key("rays_saved")
      .Int(static_cast<long long>(r.naive_rays) - static_cast<long long>(r.rays_cast));
  w.Key("candidate_pairs").Int(static_cast<long long>(r.candidate_pairs));
  w.Key("requested_pairs").Int(static_cast<long long>(r.requested_pairs));
  w.Key("pairs_below_floor").Int(static_cast<long long>(r.naive_rays - r.candidate_pairs));
  w.Key("pairs_after_first_visible")
      .Int(static_cast<long long>(r.candidate_pairs - r.requested_pairs));
  w.Key("machine").BeginObject();
  w.Key("cpu").String(r.cpu_model);
  w.Key("logical_cpus").Int(r.logical_cpus);
  w.Key("simd").String(r.simd);
  w.EndObject();
  w.Key("reference_ns_per_pair").Number(r.reference_ns_per_pair);
  w.Key("geometric_over_reference").Number(Ratio(r.geometric_ns_per_pair, r.reference_ns_per_pair));
  w.Key("reference_inside").Int(static_cast<long long>(r.reference_inside));
  w.Key("optimizer_steps").Int(r.optimizer_steps);
  w.Key("optimizer_step_s").Number(r.optimizer_step_s);
  w.Key("optimizer_step_over_evaluate").Number(r.optimizer_step_over_evaluate);
  w.Key("optimizer_rays").Int(static_cast<long long>(r.optimizer_rays));
  w.Key("optimizer_cache_pairs").Int(static_cast<long long>(r.optimizer_cache_pairs));
  w.Key("optimizer_cache_bytes").Int(static_cast<long long>(r.optimizer_cache_bytes));
  w.Key("outputs_s").BeginObject();
  for (const auto& [name, seconds] : r.outputs_s) w.Key(name).Number(seconds);
  w.EndObject();
  w.Key("whole_s").Number(r.whole_s);
  w.Key("whole_over_evaluate").Number(Ratio(r.whole_s, r.evaluate_s));
  w.Key("peak_rss_total_bytes").Int(static_cast<long long>(r.peak_rss_total_bytes));
  w.Key("H").Number(r.H);
  w.Key("covered_fraction").Number(r.covered_fraction);
  w.Key("points_with_candidate").Int(static_cast<long long>(r.points_with_candidate));
  w.Key("points_without_candidate").Int(static_cast<long long>(r.points_without_candidate));
  w.Key("points_by_reason").BeginObject();
  for (int i = 0; i < kReasonCount; ++i)
    w.Key(ReasonName(static_cast<Reason>(i)))
        .Int(static_cast<long long>(r.points_by_reason[static_cast<std::size_t>(i)]));
  w.EndObject();
  w.Key("samples_s").BeginObject();
  const auto samples = [&](const char* key, const std::vector<double>& v) {
    w.Key(key).NumberArray(v.data(), v.size());
  };
  samples("load", r.load_samples);
  samples("bvh", r.bvh_samples);
  samples("geometric", r.geometric_samples);
  samples("evaluate", r.evaluate_samples);
  samples("gradient", r.gradient_samples);
  samples("evaluate_no_rays", r.evaluate_no_rays_samples);
  samples("raw_replay", r.replay_samples);
  samples("naive_raw", r.naive_samples);
  samples("reference", r.reference_samples);
  samples("optimizer_step", r.optimizer_step_samples);
  samples("paired_geometric", r.paired_geometric_samples);
  samples("paired_evaluate", r.paired_evaluate_samples);
  samples("paired_replay", r.paired_replay_samples);
  w.EndObject();
  w.EndObject();
  return w.str();
}

}  // namespace flashcov
