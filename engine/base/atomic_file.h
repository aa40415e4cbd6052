// Safe outputs. A run never leaves a truncated file, never mixes an old set of outputs with a
// new one, and never touches a file it did not write.
//
//  * WriteFileAtomic: one file, written to `<target>.flashcov-tmp-<pid>` beside it, then
//    renamed over the target in one step.
//  * OutputSet: the files of one command in one output folder DIR, committed as a whole.
//    The folder is locked (DIR/.flashcov/lock, flock: a second run into it is refused naming
//    the first's pid). Every file is staged in DIR/.flashcov-tmp-<pid>/ (a file outside DIR,
//    such as --per-point's, beside its target). Commit writes the journal of the new set,
//    moves the files into place, removes the files that the command's previous manifest
//    listed and this run did not write (the sensor_5.png of a run with more sensors), and
//    moves the journal to DIR/.flashcov/<command>.json, the manifest. Should a rename fail,
//    the files already moved are put back. A run killed during the commit leaves its journal;
//    the next run into the folder finishes that commit before it starts (roll forward).
//    Staging folders of dead runs without a journal are removed.
//    Nothing else in DIR is read or changed: not a user's files, not another command's.
//
// The guarantee is against the process dying (a signal, an error, SIGKILL), not against the
// machine losing power: nothing is fsync'ed.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace flashcov {

// Writes `bytes` to `path` atomically. An unwritable destination is an InputError naming the
// path (an output folder that cannot be written is bad input). Leftover temporaries of dead
// processes beside `path` are removed first.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// Creates `dir` (and parents) or throws an InputError when it cannot be written.
void EnsureWritableDir(const std::filesystem::path& dir);

// What a command will write and read, checked before any work (CheckOutputPlan).
struct OutputPlan {
  std::string command;             // "evaluate", "optimize", "depth": names the manifest
  std::filesystem::path dir;       // --out
  std::vector<std::string> names;  // the files it writes in dir
  std::vector<std::filesystem::path> external;  // files it writes outside the set's names
  std::vector<std::filesystem::path> inputs;    // scene, meshes, candidates: never written
  std::string external_option = "--per-point";  // how the external files were given
};

// Refuses (InputError, exit 2) before any work: an output folder that exists and is not a
// folder; an output that is one of the run's inputs; an external output that is an existing
// folder, lies in the staging or manifest folders, or is one of the set's own files.
void CheckOutputPlan(const OutputPlan& plan);

class OutputSet {
 public:
  // Creates and locks the folder, finishes or removes what dead runs left in it, and makes
  // the staging folder. Throws InputError when the folder cannot be written or is locked.
  explicit OutputSet(const OutputPlan& plan);
  // Uncommitted: removes the staging folder and staged external files, and a folder this set
  // created; releases the lock.
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Stages `bytes` under `name`: a file name in the folder, or an absolute path outside it.
  void Add(const std::filesystem::path& name, std::string_view bytes);
  // A sink receiving a file's bytes chunk by chunk, and a producer that feeds one: big outputs
  // (coverage.ply, the per-point CSV of a city) are streamed instead of built in memory.
  using Sink = std::function<void(std::string_view)>;
  void AddStreamed(const std::filesystem::path& name,
                   const std::function<void(const Sink&)>& producer);
  // Moves the staged set into place; `scene_sha256` goes into the manifest.
  void Commit(const std::string& scene_sha256 = "");

 private:
  struct Staged {
    std::filesystem::path tmp, target;
    std::string name;  // the manifest's entry: a file name in dir, or the absolute target
  };
  std::filesystem::path StageTarget(const std::filesystem::path& name, Staged& s);
  void RemoveStaged();

  OutputPlan plan_;
  std::filesystem::path dir_, meta_, staging_;
  std::vector<Staged> staged_;
  int lock_fd_ = -1;
  bool created_dir_ = false;
  bool committed_ = false;
};

// Finishes the commit that a dead run's journal describes, or removes its staging folder
// (OutputSet does this for every staging folder but its own; exposed for the tests).
void RecoverStaging(const std::filesystem::path& dir, const std::filesystem::path& staging);

}  // namespace flashcov
