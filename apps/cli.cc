#include "apps/cli.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "engine/base/output_names.h"
#include "engine/base/sha256.h"
#include "engine/coverage/setup_check.h"
#include "sensors/error.h"

namespace flashcov::cli {

Args::Args(const std::string& command, int argc, char** argv, std::set<std::string> with_value,
           std::set<std::string> flags)
    : command_(command) {
  with_value.insert("--threads");
  flags.insert("--help");
  flags.insert("-h");
  flags.insert("--quiet");
  command_line_ = "flashcov " + command;
  for (int i = 0; i < argc; ++i) command_line_ += std::string(" ") + argv[i];
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) == 0 || a == "-h") {
      std::string value;
      const auto eq = a.find('=');
      bool inline_value = false;
      if (eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
        inline_value = true;
      }
      if (a == "-h") a = "--help";
      if (with_value.count(a)) {
        if (!inline_value) {
          if (i + 1 >= argc) throw UsageError("flashcov " + command + ": " + a + " needs a value");
          // `--per-point --quiet` must not write a file named --quiet; `--opt=--name` still can.
          if (std::string(argv[i + 1]).rfind("--", 0) == 0)
            throw UsageError("flashcov " + command + ": " + a + " needs a value, got the option '" +
                             PrintableValue(argv[i + 1]) + "' (write " + a +
                             "=VALUE for a value starting with --)");
          value = argv[++i];
        }
        values_[a] = value;
      } else if (flags.count(a)) {
        if (inline_value) throw UsageError("flashcov " + command + ": " + a + " takes no value");
        values_[a] = "";
      } else {
        throw UsageError("flashcov " + command + ": unknown option '" + PrintableValue(a) +
                         "' (see --help)");
      }
    } else {
      positional_.push_back(a);
    }
  }
  if (Has("--threads")) {
    const long long t = Integer("--threads");
    if (t < 1 || t > 1024)
      throw UsageError("flashcov " + command + ": --threads must be in [1, 1024]");
    threads_ = static_cast<int>(t);
  }
}

std::optional<std::string> Args::Maybe(const std::string& opt) const {
  auto it = values_.find(opt);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

double Args::Number(const std::string& opt) const {
  const std::string v = Get(opt);
  double x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || !std::isfinite(x))
    throw UsageError("flashcov " + command_ + ": " + opt + " expects a number, got '" +
                     PrintableValue(v) + "'");
  return x;
}

long long Args::Integer(const std::string& opt) const {
  const std::string v = Get(opt);
  long long x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size())
    throw UsageError("flashcov " + command_ + ": " + opt + " expects an integer, got '" +
                     PrintableValue(v) + "'");
  return x;
}

std::string Args::One(const char* what) const {
  if (positional_.size() != 1)
    throw UsageError("flashcov " + command_ + ": expected one " + what + " (see --help)");
  return positional_[0];
}

Progress::Progress(std::string label, bool quiet)
    : label_(std::move(label)), enabled_(!quiet && ::isatty(2)) {}

Progress::~Progress() {
  Done();
}

void Progress::Update(double fraction, const std::string& extra) {
  if (!enabled_) return;
  const int permille = static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * 1000));
  if (permille == last_permille_ && extra.empty()) return;
  last_permille_ = permille;
  constexpr int kWidth = 30;
  const int fill = permille * kWidth / 1000;
  std::string bar(static_cast<std::size_t>(fill), '#');
  bar.append(static_cast<std::size_t>(kWidth - fill), '.');
  std::fprintf(stderr, "\r%s [%s] %5.1f%% %s", label_.c_str(), bar.c_str(), permille / 10.0,
               extra.c_str());
  std::fflush(stderr);
  open_ = true;
}

void Progress::Done() {
  if (enabled_ && open_) {
    std::fprintf(stderr, "\n");
    open_ = false;
  }
}

OutputPlan PlanOutputs(const std::string& command, const std::filesystem::path& out_dir,
                       const Scene& scene) {
  OutputPlan plan;
  plan.command = command;
  plan.dir = out_dir;
  plan.inputs.push_back(scene.file);
  for (const auto& m : scene.meshes) plan.inputs.push_back(m);
  if (scene.optimize.candidates) plan.inputs.push_back(*scene.optimize.candidates);
  return plan;
}

bool OutputChoice::Wants(const std::string& name) const {
  return std::find(names_.begin(), names_.end(), name) != names_.end();
}

namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The names of `--outputs a,b,c`, spaces around each name ignored; every one must be a name
// of `command_names`.
std::vector<std::string> OutputsOption(const Args& args,
                                       const std::vector<std::string>& command_names) {
  const std::string prefix = "flashcov " + args.command() + ": --outputs: ";
  const std::string known = "; " + args.command() + " writes " + Join(command_names);
  const std::string list = args.Get("--outputs");
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = std::min(list.find(',', begin), list.size());
    std::string n = list.substr(begin, end - begin);
    n.erase(0, n.find_first_not_of(' '));
    n.erase(n.find_last_not_of(' ') + 1);
    if (n.empty()) throw UsageError(prefix + "expected a comma-separated list of names" + known);
    if (!IsOutputName(n))
      throw UsageError(prefix + "unknown output '" + PrintableValue(n) + "'" + known);
    if (std::find(command_names.begin(), command_names.end(), n) == command_names.end())
      throw UsageError(prefix + args.command() + " does not write '" + n + "'" + known);
    names.push_back(n);
    if (end == list.size()) break;
    begin = end + 1;
  }
  return names;
}

}  // namespace

OutputChoice ChooseOutputs(const Args& args, const Scene& scene,
                           const std::vector<std::string>& command_names) {
  std::vector<std::string> asked;
  if (args.Has("--outputs"))
    asked = OutputsOption(args, command_names);
  else if (scene.output_files)
    asked = *scene.output_files;  // names of other commands fall out below
  else
    asked = command_names;
  asked.emplace_back("report");
  OutputChoice choice;
  choice.listed_ = args.Has("--outputs") || scene.output_files.has_value();
  for (const std::string& n : command_names)
    if (std::find(asked.begin(), asked.end(), n) != asked.end()) choice.names_.push_back(n);
  return choice;
}

std::string FileSha256(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return Sha256Hex(ss.str());
}

namespace {
const char* g_step = "starting";
}  // namespace

void SetStep(const char* step) {
  g_step = step;
}
const char* CurrentStep() {
  return g_step;
}

void ReportSetup(const Session& s, bool quiet, const std::function<void(const std::string&)>& say,
                 const SetupCombine* combine) {
  const SetupCheck check = CheckSetup(s.scene, s.world, s.rays.get(), combine);
  if (!quiet) say(check.Summary());
  for (const std::string& w : s.world.warnings) say("warning: " + w);
  for (const std::string& w : check.warnings) say("warning: " + w);
}

}  // namespace flashcov::cli
