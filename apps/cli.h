// Command-line plumbing shared by the subcommands: option parsing, the progress bar, and the
// mapping of errors to exit statuses (apps/README.md: 0 success, 2 bad usage or input, 1
// otherwise).
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/base/atomic_file.h"
#include "engine/coverage/session.h"
#include "engine/coverage/setup_check.h"
#include "engine/world/scene.h"

namespace flashcov::cli {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parsed arguments of one subcommand. Every subcommand takes --help, --threads N, --quiet.
class Args {
 public:
  // `with_value`: options taking a value; `flags`: options without. Throws UsageError.
  Args(const std::string& command, int argc, char** argv, std::set<std::string> with_value,
       std::set<std::string> flags);

  bool Has(const std::string& opt) const { return values_.count(opt) > 0; }
  std::string Get(const std::string& opt) const { return values_.at(opt); }
  std::optional<std::string> Maybe(const std::string& opt) const;
  double Number(const std::string& opt) const;
  long long Integer(const std::string& opt) const;
  const std::vector<std::string>& positional() const { return positional_; }
  // The single positional argument (the scene file); UsageError otherwise.
  std::string One(const char* what) const;

  const std::string& command() const { return command_; }
  int threads() const { return threads_; }
  bool quiet() const { return Has("--quiet"); }
  bool help() const { return Has("--help"); }
  const std::string& command_line() const { return command_line_; }

 private:
  std::string command_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  int threads_ = 0;
  std::string command_line_;
};

// A progress bar on stderr, shown only on a terminal and without --quiet.
class Progress {
 public:
  Progress(std::string label, bool quiet);
  ~Progress();
  void Update(double fraction, const std::string& extra = "");
  void Done();

 private:
  std::string label_;
  bool enabled_;
  int last_permille_ = -1;
  bool open_ = false;
};

// The output plan of `command` into `out_dir`: the run's inputs (the scene file, its meshes
// and candidates file) filled in; the caller adds the file names and external outputs.
OutputPlan PlanOutputs(const std::string& command, const std::filesystem::path& out_dir,
                       const Scene& scene);

// The outputs a run writes (apps/README.md, "Choosing outputs"), a subset of its command's
// names in the vocabulary of engine/base/output_names.h. `report` is always in it.
class OutputChoice {
 public:
  bool Wants(const std::string& name) const;
  // The chosen names, in the order of the command's list.
  const std::vector<std::string>& names() const { return names_; }
  // Whether a list chose them (--outputs or the scene's output.files), not the default of
  // every output: an output the scene cannot make (geo without scene.crs) says so only then.
  bool Listed() const { return listed_; }

 private:
  friend OutputChoice ChooseOutputs(const Args& args, const Scene& scene,
                                    const std::vector<std::string>& command_names);
  std::vector<std::string> names_;
  bool listed_ = false;
};

// The outputs of a command that writes `command_names`: `--outputs LIST` (comma-separated)
// when given, where an unknown name or one the command does not write is a UsageError listing
// the command's names; else the scene's output.files, less the names the command does not
// write (one scene serves several commands); else every name. `report` is added when the
// command knows it.
OutputChoice ChooseOutputs(const Args& args, const Scene& scene,
                           const std::vector<std::string>& command_names);

// The SHA-256 of a file's bytes (the manifest's and run.json's scene_sha256).
std::string FileSha256(const std::filesystem::path& file);

// The world's setup (engine/coverage/setup_check.h) at the start of a command: the
// world's own warnings and CheckSetup's, each "warning: ..." through `say`, always; before
// them the summary line ("mesh: ...") unless `quiet`.
// `combine`: under mpirun with parts of the world (CheckSetup), called on every rank.
void ReportSetup(const Session& s, bool quiet, const std::function<void(const std::string&)>& say,
                 const SetupCombine* combine = nullptr);

// What the run is doing, for the message of an out-of-memory failure ("while evaluating").
void SetStep(const char* step);
const char* CurrentStep();

}  // namespace flashcov::cli
