// Cancellation: SIGINT and SIGTERM (and a library front end's own Ctrl-C, through RequestCancel)
// ask a run to stop. Long work calls ThrowIfCancelled() at its checkpoints (each evaluation block,
// each ray round, each output file); the exception unwinds to the front end, whose output set
// removes its staging folder, and the process exits 128 + the signal (130 for SIGINT, 143 for
// SIGTERM).
//
// This is the one piece of process-wide state in the engine: a signal handler can only set a
// flag, and every thread must see it.
#pragma once

#include <atomic>
#include <exception>

namespace flashcov {

class Cancelled : public std::exception {
 public:
  explicit Cancelled(int signal) : signal_(signal) {}
  const char* what() const noexcept override { return "cancelled"; }
  int signal() const { return signal_; }  // the signal that asked for it (0: a caller's request)

 private:
  int signal_;
};

// Asks every checkpoint to throw Cancelled(signal). Async-signal-safe.
void RequestCancel(int signal) noexcept;
// Clears a request (a caller that caught Cancelled and goes on).
void ClearCancel() noexcept;
bool CancelRequested() noexcept;
// Throws Cancelled when a request is pending: the process's, or this thread's flag (below).
void ThrowIfCancelled();

// One call's own request (a library front end's call): while a thread's flag is set to it, that
// thread's checkpoints also throw Cancelled(0) once the flag is true, and no other thread's do.
// The calling thread opens a CancelScope (RunInArena, engine/base/parallel.h); the tasks of
// ParallelForBlocks carry it to the threads that run them. Null: none.
void SetThreadCancelFlag(const std::atomic<bool>* flag) noexcept;
const std::atomic<bool>* ThreadCancelFlag() noexcept;

// This thread's flag while alive (the one before it restored after).
class CancelScope {
 public:
  explicit CancelScope(const std::atomic<bool>* flag) noexcept : previous_(ThreadCancelFlag()) {
    SetThreadCancelFlag(flag);
  }
  ~CancelScope() { SetThreadCancelFlag(previous_); }
  CancelScope(const CancelScope&) = delete;
  CancelScope& operator=(const CancelScope&) = delete;

 private:
  const std::atomic<bool>* previous_;
};

// Notes that a run's outputs are committed (OutputSet::Commit, past its last checkpoint): a
// signal that came during the commit let it finish, so the run did write its outputs and the
// front end reports that rather than "stopped".
void NoteOutputsCommitted() noexcept;
bool OutputsCommitted() noexcept;

// Installs handlers for SIGINT and SIGTERM that call RequestCancel.
void InstallCancelSignalHandlers();

// Fault injection for the tests of the output guarantees: FLASHCOV_FAIL_AT=write:K makes the
// K-th output file (1-based) fail before it is written, FLASHCOV_FAIL_AT=block:K the K-th
// evaluation block, FLASHCOV_FAIL_AT=map:K the K-th map's colours, FLASHCOV_FAIL_AT=commit:K
// the K-th move of a commit; these raise an
// InjectedFault, which the app reports as exit 1. FLASHCOV_FAIL_AT=signal:K raises SIGINT at
// the K-th move instead (the commit finishes, the run reports its outputs complete).
class InjectedFault : public std::exception {
 public:
  const char* what() const noexcept override { return "injected fault (FLASHCOV_FAIL_AT)"; }
};
// Counts one event of `kind` ("write", "block", "map") and throws InjectedFault at the chosen one.
void FaultPoint(const char* kind);

}  // namespace flashcov
