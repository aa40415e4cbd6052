#include "engine/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "sensors/error.h"

namespace flashcov {
namespace fs = std::filesystem;

namespace {

fs::path TempNameFor(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  fs::path tmp = target;
  tmp += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return tmp;
}

void WriteTemp(const fs::path& tmp, const fs::path& target, std::string_view bytes) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw InputError(target.string(), "", std::string("cannot write: ") + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw InputError(target.string(), "", "write failed (disk full?)");
  }
}

void RenameInto(const fs::path& tmp, const fs::path& target) {
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw InputError(target.string(), "", "cannot replace: " + why);
  }
}

}  // namespace

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  const fs::path tmp = TempNameFor(path);
  WriteTemp(tmp, path, bytes);
  RenameInto(tmp, path);
}

void EnsureWritableDir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir.string(), "--out", "exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "--out", "cannot create the output folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(dir.string(), "--out", "the output folder is not writable");
}

OutputSet::OutputSet(fs::path dir) : dir_(std::move(dir)) {}

OutputSet::~OutputSet() {
  if (committed_) return;
  for (const auto& [tmp, target] : staged_) std::remove(tmp.c_str());
}

void OutputSet::Add(const fs::path& name, std::string_view bytes) {
  const fs::path target = name.is_absolute() ? name : dir_ / name;
  const fs::path tmp = TempNameFor(target);
  WriteTemp(tmp, target, bytes);
  staged_.emplace_back(tmp, target);
}

void OutputSet::AddStreamed(const fs::path& name, const std::function<void(const Sink&)>& producer) {
  const fs::path target = name.is_absolute() ? name : dir_ / name;
  const fs::path tmp = TempNameFor(target);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw InputError(target.string(), "", std::string("cannot write: ") + std::strerror(errno));
  staged_.emplace_back(tmp, target);  // removed by the destructor unless committed
  bool ok = true;
  producer([&](std::string_view chunk) {
    ok = ok && std::fwrite(chunk.data(), 1, chunk.size(), f) == chunk.size();
  });
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) throw InputError(target.string(), "", "write failed (disk full?)");
}

void OutputSet::Commit() {
  for (const auto& [tmp, target] : staged_) RenameInto(tmp, target);
  committed_ = true;
}

}  // namespace flashcov
