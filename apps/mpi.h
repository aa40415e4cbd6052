// Runs under mpirun (apps/README.md, "mpirun"; engine/README.md, "Across processes"): MPI is
// started only when the process was launched by mpirun (OMPI_COMM_WORLD_SIZE set) and the build
// found MPI, so a plain run, the tests and the sanitizer build never touch it. Only the main
// thread calls MPI.
//
// Errors: every collective step is an agreement first (MpiAgree), an all-reduce of each rank's
// exit status, so that a rank that fails makes every rank leave at the same step: the lowest
// failing rank prints its one line, every rank exits with the largest status (2 for input, 1
// otherwise). A rank that failed takes part in no further collective but the last agreement
// (MpiFinish), which matches whatever step the others are at.
#pragma once

#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "engine/coverage/evaluator.h"
#include "engine/coverage/session.h"
#include "engine/coverage/setup_check.h"
#include "engine/images/heatmap.h"

namespace flashcov::cli {

// Thrown on a rank whose peers failed: it prints nothing and exits with `status`.
struct MpiPeersFailed {
  int status;
};

// Starts MPI when launched by mpirun (and built with it); a no-op otherwise.
void StartMpiIfLaunched(int* argc, char*** argv);
// The last agreement and MPI_Finalize: `status` is this rank's exit status (0 done). Returns the
// job's status (the largest); `print` is set where this rank's line is the one to print (the
// lowest failing rank). Without MPI: returns `status`, print true.
int MpiFinish(int status, bool& print);
bool MpiActive();
int MpiRank();  // 0 without MPI
int MpiSize();  // 1 without MPI

// One agreement step (see above): returns when no rank failed; rethrows `failure` on this rank,
// throws MpiPeersFailed on the others. `status` is the exit status `failure` stands for.
void MpiAgree(std::exception_ptr failure, int status);
// The exit status main reports for an exception (2 input and usage, 1 otherwise, 128 + signal).
int StatusOf(std::exception_ptr failure);
// Runs `f` as one agreement step under mpirun (a failure on any rank stops every rank after
// it); just runs it otherwise.
template <class F>
void MpiStep(const F& f) {
  if (!MpiActive()) return f();
  std::exception_ptr failure;
  try {
    f();
  } catch (const MpiPeersFailed&) {
    throw;  // a collective inside `f` found a failure: agreed already
  } catch (...) {
    failure = std::current_exception();
  }
  MpiAgree(failure, failure ? StatusOf(failure) : 0);
}

// The sum of every rank's `mine` (one agreement step); `mine` without MPI.
std::uint64_t MpiSum(std::uint64_t mine);

// This rank's share of a session (engine/README.md, "Across processes"): the blocks of the
// spatial order split into contiguous ranges, one per rank, balanced by their work estimate.
// The halo is the set of triangles a rank's rays can meet; an evaluation's rank but rank 0
// builds its BVH over it alone (RayScene's occlusion answers do not depend on what else a BVH
// holds: occlusion/README.md, "Hits the BVH cannot cull").
class MpiShare : public BlockPartition {
 public:
  void Agree(std::exception_ptr failure) const override;
  std::vector<std::vector<std::uint8_t>> AllGather(
      const std::vector<std::uint8_t>& mine) const override;
  // Every rank's bytes on rank 0, one rank's after another in rank order, into `flat`, `at`
  // their offsets and the end last (both empty elsewhere): `flat` keeps its capacity from call
  // to call (no fresh pages).
  void GatherToRoot(const std::vector<std::uint8_t>& mine, std::vector<std::uint8_t>& flat,
                    std::vector<std::size_t>& at) const;

  std::vector<std::uint64_t> triangles;       // triangles in each rank's BVH
  std::vector<std::uint64_t> halo_triangles;  // those each rank's rays can meet
  std::vector<std::uint64_t> task_points;     // task points each rank evaluates
  std::vector<std::uint64_t> peak_rss;        // each rank's peak RSS (bytes), by Json()
  // Whether a block of this rank keeps a sensor (Evaluator::BlockReaches): without one it casts
  // no ray, and needs no BVH for its evaluations.
  bool casts = false;
  // Per triangle of the world, whether it is in this rank's halo; and, on a rank that builds
  // its BVH over the halo alone (MpiBuildRays), that BVH's buffers.
  std::vector<std::uint8_t> in_halo;
  std::vector<float> held_vertices;
  std::vector<std::uint32_t> held_triangles;

  // run.json's `mpi` object (apps/README.md, "run.json"), peak_rss gathered first.
  std::string Json();
};

// The maps' exchanges among the ranks of a world held in parts (MapPeers, engine/images/
// heatmap.h), through MPI's reductions: MINLOC over (t, triangle), MIN and MAX over doubles, and
// a bitwise-or reduction of bytes onto rank 0, each an agreement first (through `share`).
class MpiMapPeers : public MapPeers {
 public:
  explicit MpiMapPeers(const MpiShare& share) : share_(share) {}
  void Agree(std::exception_ptr failure) const override { share_.Agree(failure); }
  std::vector<std::vector<std::uint8_t>> AllGather(
      const std::vector<std::uint8_t>& mine) const override {
    return share_.AllGather(mine);
  }
  bool Root() const override;
  void NearestOfAll(std::vector<NearestKey>& keys) const override;
  void MinOfAll(std::vector<double>& values) const override;
  void MaxOfAll(std::vector<double>& values) const override;
  void OrToRoot(std::vector<std::uint8_t>& bytes) const override;

 private:
  const MpiShare& share_;
};

// Under `evaluate`, when its outputs are report.json, sensors.csv, sensors.ply, coverage.ply
// per face, heatmap.png, the sensor maps, the geo files and the per-point CSV (not the viewer or
// coverage.ply with shared vertices), with or without --gradient, each rank holds only its part
// of the world (engine/README.md, "Across processes").
bool MpiHoldsParts(const OutputChoice& outputs, const Scene& scene);
// The choice of this rank's part (SessionOptions::part): the blocks of the spatial order split
// into contiguous ranges, balanced first by their task points (memory) and within that by the
// work estimate, and the held triangles (the halo, as ShareSession finds it). Fills `share`'s
// starts and task point counts; MpiPartHeld fills its triangle counts once the world is built.
// With `origins_of` (the optimizer's sensors, which move and turn), the halo of a block holds
// the segments to it from each of the boxes origins_of gives (local frame, from the whole
// world's facts) whence a sensor may reach it: every ray origin a moving sensor can take lies in
// one of them.
using OriginsOf = std::function<std::vector<Box>(const World& whole)>;
ChoosePart MpiChoosePart(MpiShare& share, const OriginsOf& origins_of = {});
void MpiPartHeld(const Session& s, MpiShare& share);
// The setup check's combination over the ranks' parts (CheckSetup).
SetupCombine MpiSetupCombine();
// The per-point CSV of a world held in parts, in the whole world's point order: every rank
// takes part, rank 0 writes to `sink` (null elsewhere). Rounds of kMpiCsvRows indices: each
// rank formats its rows of the round on all its threads, the ranks agree, rank 0 gathers them,
// merges them by index and writes them. The same bytes as PerPointCsv of the whole world.
inline constexpr std::size_t kMpiCsvRows = std::size_t{1} << 18;
void MpiPerPointCsv(const Session& s, const std::vector<PlacedSensor>& placed, const Evaluation& ev,
                    const OutputSet::Sink* sink, const std::function<void(double)>& progress);
// coverage.ply per face of a world held in parts, the same way (PerFacePlyRecords): the ramp's
// ends gathered first, then the vertices' rounds and the faces' rounds. CoveragePly's bytes.
void MpiCoveragePly(const Session& s, const Evaluation& ev, const OutputSet::Sink* sink,
                    const std::function<void(double)>& progress);

// Splits the session's blocks among the ranks and sets s.partition. The work estimate of a
// block is its task points times one more than the sensors step 0 keeps there for `sensors`
// (Evaluator::BlockReaches). The halo: a triangle counts when its box meets, in a grid of
// columns over the scene, the box of one of the rank's blocks with the ray origins of the
// sensors it keeps.
std::unique_ptr<MpiShare> ShareSession(Session& s, const std::vector<PlacedSensor>& sensors);
// Builds the BVH of a session opened without one, as `options` asks: on rank 0 over the whole
// mesh (the viewer and the setup checks read it), and on another rank only when it casts rays
// (`casts`), over its halo alone. Fills share.triangles.
void MpiBuildRays(Session& s, MpiShare& share, const SessionOptions& options);

}  // namespace flashcov::cli
