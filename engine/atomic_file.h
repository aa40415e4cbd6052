// Atomic output files (CONTRACT "All files are written atomically"): the bytes go to a
// temporary name in the destination folder, then rename(2) replaces the target in one step.
// A failed or interrupted run never leaves a truncated file and never changes an existing one.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace flashcov {

// Writes `bytes` to `path` atomically. An unwritable destination is an InputError naming the
// path (CONTRACT: an output folder that cannot be written is bad input).
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// Collects several outputs and commits them together at the end of a run, so a run that fails
// half-way writes none of them. Each file is first written to a temporary name; Commit renames
// them all; the destructor removes temporaries of an uncommitted set.
class OutputSet {
 public:
  explicit OutputSet(std::filesystem::path dir);
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Stages `bytes` under `name` (relative to the folder, or an absolute path).
  void Add(const std::filesystem::path& name, std::string_view bytes);
  // A sink receiving a file's bytes chunk by chunk, and a producer that feeds one: big outputs
  // (coverage.ply, the per-point CSV of a city) are streamed instead of built in memory.
  using Sink = std::function<void(std::string_view)>;
  void AddStreamed(const std::filesystem::path& name, const std::function<void(const Sink&)>& producer);
  void Commit();
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> staged_;  // tmp, final
  bool committed_ = false;
};

// Creates `dir` (and parents) or throws an InputError when it cannot be written.
void EnsureWritableDir(const std::filesystem::path& dir);

}  // namespace flashcov
