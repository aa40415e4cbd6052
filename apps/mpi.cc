#include "apps/mpi.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <thread>

#include "apps/cli.h"
#include "engine/base/cancel.h"
#include "engine/base/json.h"
#include "engine/base/parallel.h"
#include "engine/output/output.h"
#include "sensors/error.h"

#ifdef FLASHCOV_HAVE_MPI
#include <mpi.h>
#endif

namespace flashcov::cli {

namespace {

bool g_active = false;
int g_rank = 0, g_size = 1;
#ifdef FLASHCOV_HAVE_MPI
// Set by an agreement that found a failure: no further collective but MPI_Finalize.
bool g_failure_agreed = false;
int g_job_status = 0;
int g_lowest_failing = -1;

// Waits for a non-blocking collective without spinning: a rank that waits for a slower one
// (oversubscribed ranks share cores) sleeps instead of taking the cores' time.
void Wait(MPI_Request& request) {
  int done = 0;
  MPI_Test(&request, &done, MPI_STATUS_IGNORE);
  while (!done) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
  }
}

// The all-reduce of an agreement: the largest status, and the lowest rank with a non-zero one.
void Agreement(int status) {
  int a[2] = {status, status != 0 ? g_size - g_rank : 0};
  MPI_Request request;
  MPI_Iallreduce(MPI_IN_PLACE, a, 2, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &request);
  Wait(request);
  g_job_status = a[0];
  if (a[1] != 0) {
    g_failure_agreed = true;
    g_lowest_failing = g_size - a[1];
  }
}
#endif

}  // namespace

void StartMpiIfLaunched(int* argc, char*** argv) {
#ifdef FLASHCOV_HAVE_MPI
  if (!std::getenv("OMPI_COMM_WORLD_SIZE")) return;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  g_active = true;
#else
  (void)argc, (void)argv;
#endif
}

bool MpiActive() {
  return g_active;
}
int MpiRank() {
  return g_rank;
}
int MpiSize() {
  return g_size;
}

int StatusOf(std::exception_ptr failure) {
  try {
    std::rethrow_exception(failure);
  } catch (const MpiPeersFailed& e) {
    return e.status;
  } catch (const Cancelled& e) {
    return 128 + (e.signal() > 0 ? e.signal() : SIGINT);
  } catch (const UsageError&) {
    return 2;
  } catch (const InputError&) {
    return 2;
  } catch (...) {
    return 1;
  }
}

void MpiAgree(std::exception_ptr failure, int status) {
#ifdef FLASHCOV_HAVE_MPI
  if (g_active) {
    if (g_failure_agreed) {  // a failure agreed on before: no further collective
      if (failure) std::rethrow_exception(failure);
      throw MpiPeersFailed{g_job_status};
    }
    Agreement(failure ? std::max(status, 1) : 0);
    if (g_failure_agreed && !failure) throw MpiPeersFailed{g_job_status};
  }
#else
  (void)status;
#endif
  if (failure) std::rethrow_exception(failure);
}

int MpiFinish(int status, bool& print) {
  print = true;
  if (!g_active) return status;
#ifdef FLASHCOV_HAVE_MPI
  // A rank that agreed on a failure already knows the job's status; the others agree now.
  if (!g_failure_agreed) Agreement(status);
  print = g_failure_agreed ? g_rank == g_lowest_failing : g_rank == 0;
  MPI_Finalize();
  g_active = false;
  return g_job_status;
#else
  return status;
#endif
}

void MpiShare::Agree(std::exception_ptr failure) const {
  MpiAgree(failure, failure ? StatusOf(failure) : 0);
}

namespace {

// Every rank's bytes into `flat`, in rank order, `at` their offsets and the end last: on every
// rank, or on rank 0 alone (`root_only`; both empty elsewhere).
void GatherFlat(const std::vector<std::uint8_t>& mine, bool root_only,
                std::vector<std::uint8_t>& flat, std::vector<std::size_t>& at) {
  at.assign(1, 0);
#ifdef FLASHCOV_HAVE_MPI
  if (g_active) {
    FLASHCOV_CHECK_LE(mine.size(), static_cast<std::size_t>(INT_MAX));
    int n = static_cast<int>(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(g_size)), offsets(counts.size());
    MPI_Request request;
    if (root_only)
      MPI_Igather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD, &request);
    else
      MPI_Iallgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD, &request);
    Wait(request);
    const bool receives = !root_only || g_rank == 0;
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += static_cast<std::size_t>(counts[r]);
      if (receives) at.push_back(total);
    }
    FLASHCOV_CHECK_LE(total, static_cast<std::size_t>(INT_MAX));
    flat.resize(receives ? total : 0);
    if (root_only)
      MPI_Igatherv(mine.data(), n, MPI_BYTE, flat.data(), counts.data(), offsets.data(), MPI_BYTE,
                   0, MPI_COMM_WORLD, &request);
    else
      MPI_Iallgatherv(mine.data(), n, MPI_BYTE, flat.data(), counts.data(), offsets.data(),
                      MPI_BYTE, MPI_COMM_WORLD, &request);
    Wait(request);
    if (!receives) at.clear();
    return;
  }
#else
  (void)root_only;
#endif
  flat = mine;
  at.push_back(mine.size());
}

}  // namespace

std::vector<std::vector<std::uint8_t>> MpiShare::AllGather(
    const std::vector<std::uint8_t>& mine) const {
  std::vector<std::uint8_t> flat;
  std::vector<std::size_t> at;
  GatherFlat(mine, false, flat, at);
  std::vector<std::vector<std::uint8_t>> all(static_cast<std::size_t>(g_size));
  for (std::size_t r = 0; r + 1 < at.size(); ++r)
    all[r].assign(flat.begin() + static_cast<std::ptrdiff_t>(at[r]),
                  flat.begin() + static_cast<std::ptrdiff_t>(at[r + 1]));
  return all;
}

void MpiShare::GatherToRoot(const std::vector<std::uint8_t>& mine, std::vector<std::uint8_t>& flat,
                            std::vector<std::size_t>& at) const {
  GatherFlat(mine, true, flat, at);
}

namespace {

std::vector<std::uint64_t> GatherCounts(const MpiShare& share, std::uint64_t mine) {
  std::vector<std::uint8_t> bytes(sizeof mine);
  std::memcpy(bytes.data(), &mine, sizeof mine);
  share.Agree(nullptr);
  std::vector<std::uint64_t> out;
  for (const auto& b : share.AllGather(bytes)) {
    std::uint64_t v = 0;
    FLASHCOV_CHECK_EQ(b.size(), sizeof v);
    std::memcpy(&v, b.data(), sizeof v);
    out.push_back(v);
  }
  return out;
}

}  // namespace

std::uint64_t MpiSum(std::uint64_t mine) {
  if (!g_active) return mine;
  std::uint64_t sum = 0;
  for (const std::uint64_t v : GatherCounts(MpiShare{}, mine)) sum += v;
  return sum;
}

std::string MpiShare::Json() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  peak_rss = GatherCounts(*this, static_cast<std::uint64_t>(u.ru_maxrss) * 1024);
  JsonWriter w;
  w.BeginObject();
  w.Key("ranks").Int(static_cast<long long>(triangles.size()));
  const auto list = [&](const char* key, const std::vector<std::uint64_t>& v) {
    w.Key(key).BeginArray();
    for (const std::uint64_t x : v) w.Int(static_cast<long long>(x));
    w.EndArray();
  };
  list("triangles", triangles);
  list("halo_triangles", halo_triangles);
  list("task_points", task_points);
  list("peak_rss_bytes", peak_rss);
  w.EndObject();
  return w.str();
}

namespace {

// Contiguous ranges of blocks, one per rank, of nearly equal summed weight: rank r's range ends
// at the first block where the running sum reaches (r + 1) / N of the total.
std::vector<std::size_t> BalancedStarts(const std::vector<double>& weight, std::size_t N) {
  double total = 0;
  for (const double x : weight) total += x;
  std::vector<std::size_t> starts(N + 1, weight.size());
  starts[0] = 0;
  double sum = 0;
  std::size_t r = 1;
  for (std::size_t b = 0; b < weight.size() && r < N; ++b) {
    sum += weight[b];
    while (r < N && sum >= total * static_cast<double>(r) / static_cast<double>(N))
      starts[r++] = b + 1;
  }
  return starts;
}

// Columns of the scene's xy box, each with the z range of the boxes marked over it.
struct ColumnGrid {
  static constexpr int kSide = 1024;
  Vec3 lo;
  double cell_x = 1, cell_y = 1;
  std::vector<float> z_lo, z_hi;
  ColumnGrid(const Vec3& min, const Vec3& max)
      : lo(min),
        cell_x(std::max(1e-9, (max.x() - min.x()) / kSide)),
        cell_y(std::max(1e-9, (max.y() - min.y()) / kSide)),
        z_lo(kSide * kSide, std::numeric_limits<float>::infinity()),
        z_hi(kSide * kSide, -std::numeric_limits<float>::infinity()) {}
  int Cell(double v, double origin, double cell) const {
    return std::clamp(static_cast<int>(std::floor((v - origin) / cell)), 0, kSide - 1);
  }
  template <class F>
  void ForCells(double x0, double y0, double x1, double y1, const F& f) const {
    for (int cy = Cell(y0, lo.y(), cell_y); cy <= Cell(y1, lo.y(), cell_y); ++cy)
      for (int cx = Cell(x0, lo.x(), cell_x); cx <= Cell(x1, lo.x(), cell_x); ++cx)
        if (f(cy * kSide + cx)) return;
  }
  void Mark(const Box& b) {
    ForCells(b.min.x(), b.min.y(), b.max.x(), b.max.y(), [&](int c) {
      z_lo[c] = std::min(z_lo[c], static_cast<float>(b.min.z()));
      z_hi[c] = std::max(z_hi[c], static_cast<float>(b.max.z()));
      return false;
    });
  }
};

}  // namespace

namespace {

// Rank boundaries balanced first by memory, then by work: boundary r lies where the running
// count of task points is within 2 % of a rank's share of r / N of them, at the block
// where the running work estimate comes nearest r / N of its total (the first such block on a
// tie).
std::vector<std::size_t> MemoryThenWorkStarts(const std::vector<double>& points,
                                              const std::vector<double>& work, std::size_t N) {
  const std::size_t n = points.size();
  std::vector<double> P(n + 1, 0.0), W(n + 1, 0.0);
  for (std::size_t b = 0; b < n; ++b) P[b + 1] = P[b] + points[b], W[b + 1] = W[b] + work[b];
  std::vector<std::size_t> starts(N + 1, n);
  starts[0] = 0;
  const double slack = 0.02 * P[n] / static_cast<double>(N);
  for (std::size_t r = 1; r < N; ++r) {
    const double p_goal = P[n] * static_cast<double>(r) / static_cast<double>(N);
    const double w_goal = W[n] * static_cast<double>(r) / static_cast<double>(N);
    std::size_t best = starts[r - 1];
    double best_gap = kInf;
    for (std::size_t b = starts[r - 1]; b <= n; ++b) {
      if (P[b] < p_goal - slack) continue;
      if (P[b] > p_goal + slack) break;
      const double gap = std::abs(W[b] - w_goal);
      if (gap < best_gap) best_gap = gap, best = b;
    }
    if (best_gap == kInf)  // no block boundary within the slack: the first past the goal
      while (best < n && P[best] < p_goal) ++best;
    starts[r] = best;
  }
  return starts;
}

}  // namespace

bool MpiHoldsParts(const OutputChoice& outputs, const Scene& scene) {
  if (!g_active) return false;
  return std::all_of(outputs.names().begin(), outputs.names().end(), [&](const std::string& n) {
    return n == "report" || n == "sensors_csv" || n == "sensors_ply" || n == "heatmap" ||
           n == "sensor_maps" || n == "geo" ||
           (n == "coverage_ply" && !scene.coverage_ply_shared_vertices);
  });
}

bool MpiMapPeers::Root() const {
  return g_rank == 0;
}

// Each reduction is an agreement first (apps/mpi.h): a rank that failed before it stops the
// others there instead of leaving them in the reduction.
#ifdef FLASHCOV_HAVE_MPI
namespace {
// MPI counts are int: a map has at most kMaxImagePixels pixels, 16 bytes each at most
// (heatmap.tif's four bands).
int CountOf(std::size_t n) {
  FLASHCOV_CHECK_LE(n, static_cast<std::size_t>(std::numeric_limits<int>::max()));
  return static_cast<int>(n);
}
void AllReduceDoubles(std::vector<double>& values, MPI_Op op) {
  if (g_active)
    MPI_Allreduce(MPI_IN_PLACE, values.data(), CountOf(values.size()), MPI_DOUBLE, op,
                  MPI_COMM_WORLD);
}
}  // namespace
#endif

void MpiMapPeers::NearestOfAll(std::vector<NearestKey>& keys) const {
  share_.Agree(nullptr);
#ifdef FLASHCOV_HAVE_MPI
  // MPI_FLOAT_INT is struct {float; int}: NearestKey's layout.
  static_assert(sizeof(NearestKey) == sizeof(float) + sizeof(int) &&
                offsetof(NearestKey, triangle) == sizeof(float));
  if (g_active)
    MPI_Allreduce(MPI_IN_PLACE, keys.data(), CountOf(keys.size()), MPI_FLOAT_INT, MPI_MINLOC,
                  MPI_COMM_WORLD);
#else
  (void)keys;
#endif
}

void MpiMapPeers::MinOfAll(std::vector<double>& values) const {
  share_.Agree(nullptr);
#ifdef FLASHCOV_HAVE_MPI
  AllReduceDoubles(values, MPI_MIN);
#else
  (void)values;
#endif
}

void MpiMapPeers::MaxOfAll(std::vector<double>& values) const {
  share_.Agree(nullptr);
#ifdef FLASHCOV_HAVE_MPI
  AllReduceDoubles(values, MPI_MAX);
#else
  (void)values;
#endif
}

void MpiMapPeers::OrToRoot(std::vector<std::uint8_t>& bytes) const {
  share_.Agree(nullptr);
#ifdef FLASHCOV_HAVE_MPI
  if (g_active) {
    const int n = CountOf(bytes.size());
    if (g_rank == 0)
      MPI_Reduce(MPI_IN_PLACE, bytes.data(), n, MPI_UINT8_T, MPI_BOR, 0, MPI_COMM_WORLD);
    else
      MPI_Reduce(bytes.data(), nullptr, n, MPI_UINT8_T, MPI_BOR, 0, MPI_COMM_WORLD);
  }
#else
  (void)bytes;
#endif
}

ChoosePart MpiChoosePart(MpiShare& share, const OriginsOf& origins_of) {
  return
      [&share, origins_of](const Scene& scene, const World& whole, const std::vector<Box>& boxes) {
        share.rank = g_rank;
        const std::size_t N = static_cast<std::size_t>(g_size), n_blocks = boxes.size();
        const std::vector<Evaluator::BlockReach> reach =
            Evaluator::BlockReachesOf(scene, PlaceSensors(scene.sensors, whole), boxes);
        std::vector<double> points(n_blocks), work(n_blocks);
        for (std::size_t b = 0; b < n_blocks; ++b) {
          // Every block is full but the last, which counts as full (a difference of less than a
          // block in the balance).
          points[b] = static_cast<double>(kSumBlockSize);
          work[b] = points[b] * (1.0 + reach[b].active);
        }
        share.starts = MemoryThenWorkStarts(points, work, N);
        const std::size_t b0 = share.starts[g_rank], b1 = share.starts[g_rank + 1];
        share.casts = false;
        for (std::size_t b = b0; b < b1; ++b) share.casts = share.casts || reach[b].active > 0;
        // The halo, as ShareSession marks it: each block's box with the ray origins of the sensors
        // step 0 keeps there, or, for sensors that move, with every box of `origins_of` from which
        // a sensor may reach the block. Segments are float: the boxes are padded far beyond their
        // rounding.
        const std::vector<Box> origins = origins_of ? origins_of(whole) : std::vector<Box>{};
        const double pad = 1e-4 * std::max(1.0, whole.max_abs_coord);
        auto grid = std::make_shared<ColumnGrid>(whole.bounds_min, whole.bounds_max);
        for (std::size_t b = b0; b < b1; ++b) {
          Box r = origins_of ? boxes[b] : reach[b].rays;
          for (const Box& o : origins) {
            if (!Evaluator::MayReach(scene, o, boxes[b])) continue;
            r.min = r.min.cwiseMin(o.min), r.max = r.max.cwiseMax(o.max);
            share.casts = true;
          }
          r.min.array() -= pad, r.max.array() += pad;
          grid->Mark(r);
        }
        PartChoice part;
        part.first_block = b0, part.end_block = b1;
        part.holds = [grid](const Vec3& lo, const Vec3& hi) {
          bool meets = false;
          grid->ForCells(lo.x(), lo.y(), hi.x(), hi.y(), [&](int c) {
            meets = grid->z_hi[c] >= lo.z() && grid->z_lo[c] <= hi.z();
            return meets;
          });
          return meets;
        };
        return part;
      };
}

void MpiPartHeld(const Session& s, MpiShare& share) {
  const WorldPart& part = *s.world.part;
  const std::size_t n = part.total_points;
  share.task_points.clear();
  for (std::size_t r = 0; r + 1 < share.starts.size(); ++r)
    share.task_points.push_back(std::min(n, share.starts[r + 1] * kSumBlockSize) -
                                std::min(n, share.starts[r] * kSumBlockSize));
  share.triangles = GatherCounts(share, s.world.TriangleCount());
  share.halo_triangles = share.triangles;
}

SetupCombine MpiSetupCombine() {
  SetupCombine c;
  c.sum = [](double mine) {
    std::vector<std::uint8_t> bytes(sizeof mine);
    std::memcpy(bytes.data(), &mine, sizeof mine);
    MpiShare share;
    share.Agree(nullptr);
    double sum = 0;
    for (const auto& b : share.AllGather(bytes)) {
      double v = 0;
      FLASHCOV_CHECK_EQ(b.size(), sizeof v);
      std::memcpy(&v, b.data(), sizeof v);
      sum += v;
    }
    return sum;
  };
  c.any = [](bool mine) { return MpiSum(mine ? 1 : 0) > 0; };
  c.nearest = [](const std::vector<SetupProbe>& mine) {
    std::vector<std::uint8_t> bytes(mine.size() * sizeof(SetupProbe));
    std::memcpy(bytes.data(), mine.data(), bytes.size());
    MpiShare share;
    share.Agree(nullptr);
    std::vector<SetupProbe> nearest(mine.size());
    // The nearest hit of each probe; on equal distances the lowest rank's.
    for (const auto& b : share.AllGather(bytes)) {
      FLASHCOV_CHECK_EQ(b.size(), bytes.size());
      for (std::size_t k = 0; k < mine.size(); ++k) {
        SetupProbe p;
        std::memcpy(&p, b.data() + k * sizeof p, sizeof p);
        if (p.t < nearest[k].t) nearest[k] = p;
      }
    }
    return nearest;
  };
  return c;
}

namespace {

// The part's points by their index in the whole world.
std::vector<std::uint32_t> ByGlobalIndex(const World& w) {
  const std::vector<std::uint32_t>& global = w.part->global_index;
  std::vector<std::uint32_t> by_index(w.points.size());
  for (std::size_t i = 0; i < by_index.size(); ++i) by_index[i] = static_cast<std::uint32_t>(i);
  std::sort(by_index.begin(), by_index.end(),
            [&](std::uint32_t a, std::uint32_t b) { return global[a] < global[b]; });
  return by_index;
}

// Every rank's rows of its points (append(out, t, index) appends point t's, whose index in the
// whole world is `index`) to rank 0's `sink` (null elsewhere) in the whole world's point order:
// rounds of kMpiCsvRows indices, each rank formatting its rows of the round on all its threads,
// then the ranks agree, rank 0 gathers them, merges them by index and writes them.
template <class Append>
void StreamPointRows(const World& w, const std::vector<std::uint32_t>& by_index,
                     const Append& append, const OutputSet::Sink* sink,
                     const std::function<void(double)>& progress) {
  const std::vector<std::uint32_t>& global = w.part->global_index;
  const std::size_t n_total = w.part->total_points, n = w.points.size();
  const std::size_t rounds = BlockCount(n_total, kMpiCsvRows);
  std::size_t next = 0;  // the first of by_index not yet sent
  MpiShare share;
  // The rounds' buffers keep their capacity from round to round: fresh pages each round (the
  // kernel zeroing them) cost more than the rows.
  std::vector<std::string> text;
  std::vector<std::uint32_t> lengths;
  std::vector<std::uint8_t> mine, flat;
  std::vector<std::size_t> at;
  std::vector<std::pair<const std::uint8_t*, std::uint32_t>> row;
  std::string out;
  for (std::size_t round = 0; round < rounds; ++round) {
    // This rank's rows of the round: [first, last) of by_index, formatted in pieces on all
    // threads; packed as their count, (index, length) per row, then the text.
    const std::size_t end_index = std::min(n_total, (round + 1) * kMpiCsvRows);
    const std::size_t first = next;
    while (next < n && global[by_index[next]] < end_index) ++next;
    constexpr std::size_t kPiece = 4096;
    text.resize(BlockCount(next - first, kPiece));
    lengths.resize(next - first);
    ParallelForBlocks(text.size(), [&](std::size_t piece) {
      std::string& piece_text = text[piece];
      piece_text.clear();
      for (std::size_t j = first + piece * kPiece; j < std::min(next, first + (piece + 1) * kPiece);
           ++j) {
        const std::size_t before = piece_text.size();
        append(piece_text, by_index[j], global[by_index[j]]);
        lengths[j - first] = static_cast<std::uint32_t>(piece_text.size() - before);
      }
    });
    mine.clear();
    const auto put = [&](const void* p, std::size_t bytes) {
      const auto* b = static_cast<const std::uint8_t*>(p);
      mine.insert(mine.end(), b, b + bytes);
    };
    const std::uint64_t count = next - first;
    put(&count, sizeof count);
    for (std::size_t j = first; j < next; ++j) {
      const std::uint32_t index = global[by_index[j]];
      put(&index, sizeof index);
      put(&lengths[j - first], sizeof(std::uint32_t));
    }
    for (const std::string& piece : text) put(piece.data(), piece.size());
    share.Agree(nullptr);
    share.GatherToRoot(mine, flat, at);
    if (!sink) continue;
    // Rank 0: each index of the round is one rank's row; in index order.
    const std::size_t begin_index = round * kMpiCsvRows;
    row.assign(end_index - begin_index, {nullptr, 0});
    for (std::size_t r = 0; r + 1 < at.size(); ++r) {
      const std::uint8_t* part = flat.data() + at[r];
      std::uint64_t k = 0;
      std::memcpy(&k, part, sizeof k);
      const std::uint8_t* meta = part + sizeof k;
      const std::uint8_t* text_at = meta + k * 2 * sizeof(std::uint32_t);
      for (std::uint64_t j = 0; j < k; ++j) {
        std::uint32_t index = 0, length = 0;
        std::memcpy(&index, meta + j * 8, 4);
        std::memcpy(&length, meta + j * 8 + 4, 4);
        FLASHCOV_CHECK(index >= begin_index && index < end_index);
        row[index - begin_index] = {text_at, length};
        text_at += length;
      }
      FLASHCOV_CHECK_EQ(static_cast<std::size_t>(text_at - flat.data()), at[r + 1]);
    }
    out.clear();
    for (const auto& [p, length] : row) {
      FLASHCOV_CHECK(p != nullptr);
      out.append(reinterpret_cast<const char*>(p), length);
    }
    (*sink)(out);
    if (progress) progress(static_cast<double>(round + 1) / static_cast<double>(rounds));
  }
  if (progress && rounds == 0) progress(1.0);
}

}  // namespace

void MpiPerPointCsv(const Session& s, const std::vector<PlacedSensor>& placed, const Evaluation& ev,
                    const OutputSet::Sink* sink, const std::function<void(double)>& progress) {
  const PointRows rows(s.scene, s.world, placed, ev);
  if (sink) (*sink)(kPerPointCsvHeader);
  StreamPointRows(
      s.world, ByGlobalIndex(s.world),
      [&](std::string& out, std::size_t t, std::uint32_t index) { rows.Append(out, t, index); },
      sink, progress);
}

void MpiCoveragePly(const Session& s, const Evaluation& ev, const OutputSet::Sink* sink,
                    const std::function<void(double)>& progress) {
  // The ramp's ends over every part's covered points: the least and the largest.
  const std::array<double, 2> mine = CoveredRampEnds(ev);
  std::vector<double> lo{mine[0]}, hi{mine[1]};
  const MpiShare share;
  const MpiMapPeers peers(share);
  peers.MinOfAll(lo);
  peers.MaxOfAll(hi);
  const std::array<double, 2> ramp{lo[0], hi[0]};
  const PerFacePlyRecords records(s.world, ev, ramp);
  if (sink) (*sink)(records.Head(s.world.part->total_points));
  const std::vector<std::uint32_t> by_index = ByGlobalIndex(s.world);
  const auto half = [&](double base) {
    return [&progress, base](double f) {
      if (progress) progress(base + f / 2);
    };
  };
  StreamPointRows(
      s.world, by_index,
      [&](std::string& out, std::size_t t, std::uint32_t) { records.AppendVertices(out, t); }, sink,
      half(0.0));
  StreamPointRows(
      s.world, by_index,
      [&](std::string& out, std::size_t t, std::uint32_t index) {
        records.AppendFace(out, t, index);
      },
      sink, half(0.5));
}

std::unique_ptr<MpiShare> ShareSession(Session& s, const std::vector<PlacedSensor>& sensors) {
  auto share = std::make_unique<MpiShare>();
  share->rank = g_rank;
  const World& w = s.world;
  const std::size_t n_points = w.points.size();
  const std::vector<Evaluator::BlockReach> reach =
      Evaluator(s.scene, w, nullptr).BlockReaches(sensors);
  std::vector<double> weight(reach.size());
  for (std::size_t b = 0; b < reach.size(); ++b)
    weight[b] =
        static_cast<double>(std::min(n_points, (b + 1) * kSumBlockSize) - b * kSumBlockSize) *
        (1.0 + reach[b].active);
  const std::size_t N = static_cast<std::size_t>(g_size);
  share->starts = BalancedStarts(weight, N);
  for (std::size_t r = 0; r < N; ++r)
    share->task_points.push_back(std::min(n_points, share->starts[r + 1] * kSumBlockSize) -
                                 std::min(n_points, share->starts[r] * kSumBlockSize));
  s.partition = share.get();

  // The halo. Segments are float: the boxes are padded far beyond their rounding.
  const double pad = 1e-4 * std::max(1.0, w.max_abs_coord);
  const std::size_t b0 = share->starts[g_rank], b1 = share->starts[g_rank + 1];
  ColumnGrid grid(w.bounds_min, w.bounds_max);
  const auto padded = [&](Box b) {
    b.min.array() -= pad, b.max.array() += pad;
    return b;
  };
  for (std::size_t b = b0; b < b1; ++b) grid.Mark(padded(reach[b].rays));
  const std::size_t nt = w.TriangleCount();
  std::atomic<std::uint64_t> halo{0};
  share->in_halo.assign(nt, 0);
  ParallelForBlocks(BlockCount(nt, 1 << 16), [&](std::size_t blk) {
    std::uint64_t mine = 0;
    for (std::size_t t = blk << 16; t < std::min(nt, (blk + 1) << 16); ++t) {
      Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
      for (int c = 0; c < 3; ++c) {
        const Vec3 v = w.LocalVertex(w.triangles[3 * t + c]);
        lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
      }
      bool meets = false;
      grid.ForCells(lo.x(), lo.y(), hi.x(), hi.y(), [&](int c) {
        meets = grid.z_hi[c] >= lo.z() && grid.z_lo[c] <= hi.z();
        return meets;
      });
      mine += meets;
      share->in_halo[t] = meets;
    }
    halo += mine;
  });
  share->halo_triangles = GatherCounts(*share, halo);
  for (std::size_t b = b0; b < b1; ++b) share->casts = share->casts || reach[b].active > 0;
  return share;
}

void MpiBuildRays(Session& s, MpiShare& share, const SessionOptions& options) {
  SessionOptions o = options;
  o.need_rays = options.need_rays && (g_rank == 0 || share.casts);
  if (!o.need_rays || g_rank == 0) {
    BuildRays(s, o);
  } else {
    // The halo's triangles in their order, with the vertices they use in first-use order.
    const auto t0 = std::chrono::steady_clock::now();
    if (o.on_stage) o.on_stage("BVH");
    const World& w = s.world;
    std::vector<std::uint32_t> index(w.vertices.size() / 3,
                                     std::numeric_limits<std::uint32_t>::max());
    share.held_vertices.clear();
    share.held_triangles.clear();
    for (std::size_t t = 0; t < w.TriangleCount(); ++t) {
      if (!share.in_halo[t]) continue;
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t v = w.triangles[3 * t + c];
        if (index[v] == std::numeric_limits<std::uint32_t>::max()) {
          index[v] = static_cast<std::uint32_t>(share.held_vertices.size() / 3);
          share.held_vertices.insert(share.held_vertices.end(), &w.vertices_f[3 * std::size_t{v}],
                                     &w.vertices_f[3 * std::size_t{v}] + 3);
        }
        share.held_triangles.push_back(index[v]);
      }
    }
    const std::size_t n_vertices = share.held_vertices.size() / 3;
    share.held_vertices.push_back(0.0f);  // the padding Embree reads after the last vertex
    RaySceneOptions ro;
    ro.threads = o.threads;
    s.rays = std::make_unique<RayScene>(share.held_vertices.data(), n_vertices,
                                        share.held_triangles.data(),
                                        share.held_triangles.size() / 3, ro);
    s.bvh_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  share.triangles = GatherCounts(share, s.rays ? s.rays->triangle_count() : 0);
}

}  // namespace flashcov::cli
