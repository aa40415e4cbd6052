#include "engine/base/atomic_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <set>
#include <sstream>

#include "engine/base/cancel.h"
#include "engine/base/json.h"
#include "sensors/error.h"

namespace flashcov {
namespace fs = std::filesystem;

namespace {

constexpr const char* kStagingPrefix =
    ".flashcov-tmp-";                            // DIR/.flashcov-tmp-<pid>/, X.flashcov-tmp-<pid>
constexpr const char* kMetaDir = ".flashcov";    // DIR/.flashcov/{lock, <command>.json}
constexpr const char* kJournal = "commit.json";  // in the staging folder
constexpr const char* kExternals = "externals.txt";  // staged files outside the folder
constexpr const char* kBackups = ".old";             // the replaced files, until committed

std::string Pid() {
  return std::to_string(::getpid());
}

bool ProcessAlive(long pid) {
  return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
}

// The pid in a name ending in ".flashcov-tmp-<pid>" (or starting with it), or -1.
long StagingPid(const std::string& name) {
  const std::size_t at = name.rfind(kStagingPrefix);
  if (at == std::string::npos) return -1;
  const std::string digits = name.substr(at + std::strlen(kStagingPrefix));
  if (digits.empty() || digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), ::isdigit))
    return -1;
  return std::stol(digits);
}

fs::path TempBeside(const fs::path& target) {
  fs::path tmp = target;
  tmp += kStagingPrefix + Pid();
  return tmp;
}

// Removes `<name>.flashcov-tmp-<pid>` files beside `target` whose process is gone.
void RemoveDeadTempsBeside(const fs::path& target) {
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = target.filename().string() + kStagingPrefix;
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const long pid = StagingPid(n);
    if (pid > 0 && !ProcessAlive(pid)) fs::remove(it->path(), ec);
  }
}

[[noreturn]] void FailWrite(const fs::path& target, const std::string& why) {
  throw InputError(target.string(), "", why);
}

// Writes `bytes` through fopen/fwrite; the temporary is removed on failure.
void WriteTemp(const fs::path& tmp, const fs::path& target, std::string_view bytes) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) FailWrite(target, std::string("cannot write: ") + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    FailWrite(target, "write failed (disk full?)");
  }
}

// A JSON string literal (the manifest's entries may be any path a user gave).
std::string Quote(const std::string& s) {
  JsonWriter w(0);
  w.String(s);
  return w.str();
}

// The inverse of Quote (JsonWriter's escapes) for one line holding `"..."` or `"...",`; false
// if it is not one.
bool Unquote(const std::string& line, std::string& out) {
  std::size_t i = line.find_first_not_of(' ');
  if (i == std::string::npos || line[i] != '"') return false;
  out.clear();
  for (++i; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') return true;
    if (c != '\\') {
      out += c;
      continue;
    }
    if (++i >= line.size()) return false;
    switch (line[i]) {
      case 'n':
        out += '\n';
        break;
      case 't':
        out += '\t';
        break;
      case 'r':
        out += '\r';
        break;
      case 'u':
        if (i + 4 >= line.size()) return false;
        out += static_cast<char>(std::stoi(line.substr(i + 1, 4), nullptr, 16));
        i += 4;
        break;
      default:
        out += line[i];  // '"', '\\'
    }
  }
  return false;
}

// A manifest or journal: the command, the scene's hash, the time, the files of the set and
// (journal only) the files to remove. One entry a line, so that it reads back without a
// JSON library.
struct Manifest {
  std::string command, scene_sha256, time;
  std::vector<std::string> files, remove;
};

std::string ManifestText(const Manifest& m, bool journal) {
  JsonWriter w;  // arrays of strings one entry a line: ReadManifest reads them back
  w.BeginObject();
  w.Key("command").String(m.command);
  w.Key("scene_sha256").String(m.scene_sha256);
  w.Key("time").String(m.time);
  w.Key("files").BeginArray();
  for (const std::string& f : m.files) w.String(f);
  w.EndArray();
  if (journal) {
    w.Key("remove").BeginArray();
    for (const std::string& f : m.remove) w.String(f);
    w.EndArray();
  }
  w.EndObject();
  return w.str();
}

// Reads a manifest written by ManifestText; a missing or unreadable one reads as empty.
Manifest ReadManifest(const fs::path& file) {
  Manifest m;
  std::ifstream in(file);
  std::string line;
  std::vector<std::string>* list = nullptr;
  auto field = [&](const char* key, std::string& value) {
    const std::string k = std::string("\"") + key + "\": ";
    const std::size_t at = line.find(k);
    return at != std::string::npos && Unquote(line.substr(at + k.size()), value);
  };
  while (std::getline(in, line)) {
    if (!list && (field("command", m.command) || field("scene_sha256", m.scene_sha256) ||
                  field("time", m.time)))
      continue;
    if (line.find("\"files\": [") != std::string::npos)
      list = line.find(']') == std::string::npos ? &m.files : nullptr;  // "files": [] is empty
    else if (line.find("\"remove\": [") != std::string::npos)
      list = line.find(']') == std::string::npos ? &m.remove : nullptr;
    else if (line.find(']') != std::string::npos && line.find('"') == std::string::npos)
      list = nullptr;
    else if (std::string s; list && Unquote(line, s))
      list->push_back(s);
  }
  return m;
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// A manifest entry names a file in the folder when it is a plain file name.
bool IsPlainName(const std::string& n) {
  return !n.empty() && n != "." && n != ".." && n.find('/') == std::string::npos;
}

fs::path Normal(const fs::path& p) {
  return fs::absolute(p).lexically_normal();
}

// The same file: the same normal path, or (both existing) the same inode.
bool SameFile(const fs::path& a, const fs::path& b) {
  if (Normal(a) == Normal(b)) return true;
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

// The tmp path of a journal entry of the staging folder `staging` (pid `pid`).
fs::path EntryTmp(const fs::path& staging, const std::string& entry, long pid) {
  if (IsPlainName(entry)) return staging / entry;
  fs::path tmp = entry;
  tmp += kStagingPrefix + std::to_string(pid);
  return tmp;
}

fs::path EntryTarget(const fs::path& dir, const std::string& entry) {
  return IsPlainName(entry) ? dir / entry : fs::path(entry);
}

// Removes files of the set that is being replaced: plain names only, regular files only.
void RemoveObsolete(const fs::path& dir, const std::vector<std::string>& names) {
  std::error_code ec;
  for (const std::string& n : names)
    if (IsPlainName(n) && fs::is_regular_file(fs::symlink_status(dir / n, ec)))
      fs::remove(dir / n, ec);
}

}  // namespace

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  ThrowIfCancelled();
  FaultPoint("write");
  std::error_code ec;
  if (fs::is_directory(path, ec)) FailWrite(path, "is a folder, not a file");
  RemoveDeadTempsBeside(path);
  const fs::path tmp = TempBeside(path);
  WriteTemp(tmp, path, bytes);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    FailWrite(path, "cannot replace: " + why);
  }
}

void EnsureWritableDir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir.string(), "--out", "exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec)
    throw InputError(dir.string(), "--out", "cannot create the output folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(dir.string(), "--out", "the output folder is not writable");
}

void CheckOutputPlan(const OutputPlan& plan) {
  std::error_code ec;
  const fs::path dir = plan.dir;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir.string(), "--out", "exists and is not a folder");
  for (const std::string& n : plan.names) {
    const fs::path target = dir / n;
    if (fs::is_directory(fs::symlink_status(target, ec)))
      throw InputError(target.string(), "--out", "the output " + n + " exists as a folder");
    for (const fs::path& in : plan.inputs)
      if (SameFile(target, in))
        throw InputError(in.string(), "--out",
                         "the output " + n + " would overwrite this input of the run");
  }
  const fs::path dir_n = Normal(dir);
  for (const fs::path& e : plan.external) {
    const std::string opt = plan.external_option;
    if (fs::is_directory(e, ec))
      throw InputError(e.string(), opt, "is an existing folder, not a file name");
    for (const fs::path& in : plan.inputs)
      if (SameFile(e, in)) throw InputError(e.string(), opt, "would overwrite an input of the run");
    const fs::path en = Normal(e);
    if (en.parent_path() == dir_n) {
      const std::string n = en.filename().string();
      if (std::find(plan.names.begin(), plan.names.end(), n) != plan.names.end())
        throw InputError(e.string(), opt, "is one of the files the run writes in --out");
    }
    for (const fs::path& part : en)
      if (part == kMetaDir || part.string().rfind(kStagingPrefix, 0) == 0)
        throw InputError(e.string(), opt, "lies in flashcov's own bookkeeping folder");
    const fs::path parent = en.parent_path();
    if (parent == dir_n) continue;  // the output folder, made by the set
    if (!fs::is_directory(parent, ec))
      throw InputError(e.string(), opt, "its folder does not exist");
    if (::access(parent.c_str(), W_OK) != 0)
      throw InputError(e.string(), opt, "its folder is not writable");
  }
}

void RecoverStaging(const fs::path& dir, const fs::path& staging) {
  const long pid = StagingPid(staging.filename().string());
  std::error_code ec;
  const fs::path journal = staging / kJournal;
  if (fs::exists(journal, ec)) {
    // The run had decided to commit: finish it.
    Manifest m = ReadManifest(journal);
    for (const std::string& f : m.files) {
      const fs::path tmp = EntryTmp(staging, f, pid);
      if (fs::exists(fs::symlink_status(tmp, ec)))
        std::rename(tmp.c_str(), EntryTarget(dir, f).c_str());
    }
    for (const std::string& f : m.files) {
      if (IsPlainName(f)) continue;
      fs::path b = f;
      b += ".flashcov-old-" + std::to_string(pid);
      fs::remove(b, ec);
    }
    RemoveObsolete(dir, m.remove);
    fs::create_directories(dir / kMetaDir, ec);
    m.remove.clear();
    std::ofstream(dir / kMetaDir / (m.command + ".json"), std::ios::binary)
        << ManifestText(m, false);
  } else {
    // Not committed: its staged files outside the folder go with it.
    std::ifstream in(staging / kExternals);
    for (std::string line; std::getline(in, line);) {
      std::string path;
      if (Unquote(line, path) && StagingPid(path) == pid) fs::remove(path, ec);
    }
  }
  fs::remove_all(staging, ec);
}

OutputSet::OutputSet(const OutputPlan& plan) : plan_(plan), dir_(plan.dir) {
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec))
    throw InputError(dir_.string(), "--out", "exists and is not a folder");
  if (!fs::exists(dir_, ec)) {
    fs::create_directories(dir_, ec);
    if (ec)
      throw InputError(dir_.string(), "--out", "cannot create the output folder: " + ec.message());
    created_dir_ = true;
  }
  if (::access(dir_.c_str(), W_OK) != 0) {
    if (created_dir_) fs::remove_all(dir_, ec);
    throw InputError(dir_.string(), "--out", "the output folder is not writable");
  }
  meta_ = dir_ / kMetaDir;
  fs::create_directories(meta_, ec);
  const fs::path lock = meta_ / "lock";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    const std::string why = std::strerror(errno);
    if (created_dir_) fs::remove_all(dir_, ec);
    throw InputError(dir_.string(), "--out", "cannot create the lock file: " + why);
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char buf[32] = {};
    const ssize_t n = ::pread(lock_fd_, buf, sizeof buf - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    const std::string holder =
        n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("?");
    throw InputError(dir_.string(), "--out",
                     "another flashcov run (pid " + holder.substr(0, holder.find('\n')) +
                         ") is writing this folder");
  }
  const std::string pid = Pid() + "\n";
  // The pid is only for the message of a second run: a failure to write it is no error.
  const bool wrote =
      ::ftruncate(lock_fd_, 0) == 0 && ::pwrite(lock_fd_, pid.data(), pid.size(), 0) > 0;
  (void)wrote;
  // What dead runs left: with the lock held, every other staging folder is an orphan.
  for (fs::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.rfind(kStagingPrefix, 0) == 0 && StagingPid(n) > 0 && it->is_directory(ec)) {
      if (StagingPid(n) != ::getpid()) RecoverStaging(dir_, it->path());
    }
  }
  staging_ = dir_ / (kStagingPrefix + Pid());
  fs::remove_all(staging_, ec);  // a reused pid's leftovers
  fs::create_directories(staging_ / kBackups, ec);
  if (ec)
    throw InputError(dir_.string(), "--out", "cannot create the staging folder: " + ec.message());
}

OutputSet::~OutputSet() {
  if (!committed_) RemoveStaged();
  if (lock_fd_ >= 0) ::close(lock_fd_);
  if (!committed_ && created_dir_) {
    std::error_code ec;
    fs::remove_all(dir_, ec);  // a folder this run made holds nothing of anyone else's
  }
}

void OutputSet::RemoveStaged() {
  std::error_code ec;
  for (const Staged& s : staged_)
    if (s.tmp.parent_path() != staging_) fs::remove(s.tmp, ec);
  if (!staging_.empty()) fs::remove_all(staging_, ec);
  // An empty bookkeeping folder this run made (the first run into a folder) goes too.
  if (!committed_ && !meta_.empty()) {
    bool only_lock = true;
    for (fs::directory_iterator it(meta_, ec), end; !ec && it != end; it.increment(ec))
      only_lock = only_lock && it->path().filename() == "lock";
    if (only_lock) fs::remove_all(meta_, ec);
  }
}

fs::path OutputSet::StageTarget(const fs::path& name, Staged& s) {
  ThrowIfCancelled();
  FaultPoint("write");
  if (name.is_absolute()) {
    s.target = name;
    s.name = name.string();
    s.tmp = TempBeside(name);
    RemoveDeadTempsBeside(name);
    // Recorded before the file exists, so that a later run can remove it should this die.
    std::ofstream(staging_ / kExternals, std::ios::app) << Quote(s.tmp.string()) << "\n";
  } else {
    FLASHCOV_CHECK(IsPlainName(name.string()));
    s.target = dir_ / name;
    s.name = name.string();
    s.tmp = staging_ / name;
  }
  return s.tmp;
}

void OutputSet::Add(const fs::path& name, std::string_view bytes) {
  Staged s;
  StageTarget(name, s);
  staged_.push_back(s);  // removed with the staging folder unless committed
  WriteTemp(s.tmp, s.target, bytes);
}

void OutputSet::AddStreamed(const fs::path& name,
                            const std::function<void(const Sink&)>& producer) {
  Staged s;
  StageTarget(name, s);
  staged_.push_back(s);
  std::FILE* f = std::fopen(s.tmp.c_str(), "wb");
  if (!f) FailWrite(s.target, std::string("cannot write: ") + std::strerror(errno));
  bool ok = true;
  try {
    producer([&](std::string_view chunk) {
      ThrowIfCancelled();
      ok = ok && std::fwrite(chunk.data(), 1, chunk.size(), f) == chunk.size();
    });
  } catch (...) {
    std::fclose(f);
    throw;
  }
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) FailWrite(s.target, "write failed (disk full?)");
}

void OutputSet::Commit(const std::string& scene_sha256) {
  ThrowIfCancelled();  // past this point a signal lets the commit finish
  // The set's own files first, then those outside the folder (--per-point's).
  std::stable_partition(staged_.begin(), staged_.end(),
                        [&](const Staged& st) { return st.tmp.parent_path() == staging_; });
  Manifest m;
  m.command = plan_.command;
  m.scene_sha256 = scene_sha256;
  m.time = UtcNow();
  std::set<std::string> written;
  for (const Staged& s : staged_) m.files.push_back(s.name), written.insert(s.name);
  // The previous set's files that this one does not replace, unless another command's
  // manifest or this run's inputs claim them.
  const Manifest old = ReadManifest(meta_ / (plan_.command + ".json"));
  std::set<std::string> claimed;
  std::error_code ec;
  for (fs::directory_iterator it(meta_, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path p = it->path();
    if (p.extension() != ".json" || p.stem() == plan_.command) continue;
    for (const std::string& f : ReadManifest(p).files) claimed.insert(f);
  }
  for (const std::string& f : old.files) {
    if (!IsPlainName(f) || written.count(f) || claimed.count(f)) continue;
    bool input = false;
    for (const fs::path& in : plan_.inputs) input = input || SameFile(dir_ / f, in);
    if (!input) m.remove.push_back(f);
  }
  // The journal: once it exists the commit is decided, and a later run finishes it.
  WriteTemp(staging_ / "journal.tmp", staging_ / kJournal, ManifestText(m, true));
  if (std::rename((staging_ / "journal.tmp").c_str(), (staging_ / kJournal).c_str()) != 0)
    FailWrite(staging_ / kJournal, std::string("cannot write: ") + std::strerror(errno));

  // Each replaced file is kept (a hard link) until the whole set is in place.
  std::vector<fs::path> backups(staged_.size());
  std::size_t moved = 0;
  try {
    for (; moved < staged_.size(); ++moved) {
      const Staged& s = staged_[moved];
      FaultPoint("commit");
      if (fs::exists(fs::symlink_status(s.target, ec))) {
        fs::path b = s.tmp.parent_path() == staging_ ? staging_ / kBackups / s.name : s.target;
        if (s.tmp.parent_path() != staging_) b += std::string(".flashcov-old-") + Pid();
        if (::link(s.target.c_str(), b.c_str()) == 0) backups[moved] = b;
      }
      if (std::rename(s.tmp.c_str(), s.target.c_str()) != 0)
        FailWrite(s.target, std::string("cannot replace: ") + std::strerror(errno));
    }
  } catch (...) {
    // Undo: the journal first (a kill from here on is an uncommitted run), then every move.
    fs::remove(staging_ / kJournal, ec);
    for (std::size_t i = moved; i-- > 0;) {
      if (!backups[i].empty())
        std::rename(backups[i].c_str(), staged_[i].target.c_str());
      else
        fs::remove(staged_[i].target, ec);
    }
    for (const fs::path& b : backups)
      if (!b.empty()) fs::remove(b, ec);
    throw;
  }
  for (const fs::path& b : backups)
    if (!b.empty() && b.parent_path() != staging_ / kBackups) fs::remove(b, ec);
  RemoveObsolete(dir_, m.remove);
  m.remove.clear();
  const fs::path manifest = meta_ / (plan_.command + ".json");
  WriteTemp(staging_ / "manifest.tmp", manifest, ManifestText(m, false));
  std::rename((staging_ / "manifest.tmp").c_str(), manifest.c_str());
  committed_ = true;
  NoteOutputsCommitted();
  fs::remove_all(staging_, ec);
}

}  // namespace flashcov
