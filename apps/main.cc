// flashcov: ray-traced coverage of flash LiDAR sensor networks.
#include <unistd.h>

#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/mpi.h"
#include "engine/base/cancel.h"
#include "engine/base/limits.h"
#include "sensors/error.h"

namespace {

constexpr const char* kUsage =
    "usage: flashcov <command> [options]\n"
    "\n"
    "commands:\n"
    "  validate SCENE.yaml                 check a scene and its meshes, print a summary\n"
    "  model SCENE.yaml [--depth Z]        derived intrinsics of each sensor model (JSON)\n"
    "  sensors [ID] [--resolution R]       the sensor presets (datasheet models) and sources\n"
    "  evaluate SCENE.yaml --out DIR       coverage of the scene's sensors\n"
    "  optimize SCENE.yaml --out DIR       move the sensors to raise H (or greedy picks)\n"
    "  bench SCENE.yaml [--json FILE]      time the evaluation against raw Embree baselines\n"
    "  depth SCENE.yaml --sensor I --out DIR   synthetic depth image of one sensor\n"
    "  gencity --triangles N --seed S --out FILE.ply   a procedural benchmark city\n"
    "\n"
    "flashcov --version prints the version (run.json records it too).\n"
    "every command takes --help, --threads N, --quiet and --memory-limit GiB.\n"
    "exit status: 0 done, 1 internal error, 2 bad usage or input (one line on stderr),\n"
    "130 / 143 stopped by SIGINT / SIGTERM (the output folder keeps its old files).\n";

struct Command {
  const char* name;
  int (*run)(int, char**);
};

constexpr Command kCommands[] = {
    {"validate", flashcov::cli::Validate}, {"model", flashcov::cli::Model},
    {"evaluate", flashcov::cli::Evaluate}, {"optimize", flashcov::cli::Optimize},
    {"bench", flashcov::cli::Bench},       {"gencity", flashcov::cli::GenCity},
    {"depth", flashcov::cli::Depth},       {"sensors", flashcov::cli::Sensors},
};

}  // namespace

// glibc's malloc marks its large mappings MADV_HUGEPAGE under this tunable. With transparent
// huge pages in `madvise` mode (Debian's default), first-touch page faults dominate loading a
// 10 M-triangle city: `flashcov validate` on it took 6.5 s without, 3.1 s with (2-core VM).
// The process re-executes itself once with the tunable set; FLASHCOV_NO_REEXEC=1 turns it off.
void EnableHugePagesOnce(char** argv) {
  if (std::getenv("GLIBC_TUNABLES") || std::getenv("FLASHCOV_NO_REEXEC")) return;
  ::setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=1", 1);
  ::execv("/proc/self/exe", argv);
  ::unsetenv("GLIBC_TUNABLES");  // exec failed: carry on as we are
}

// The size of the allocation that failed, for the out-of-memory message. Global operator new
// is replaced to record it (not in sanitizer builds, whose runtime provides its own).
#if defined(__SANITIZE_ADDRESS__)
#define FLASHCOV_RECORD_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FLASHCOV_RECORD_ALLOCATIONS 0
#endif
#endif
#ifndef FLASHCOV_RECORD_ALLOCATIONS
#define FLASHCOV_RECORD_ALLOCATIONS 1
#endif

namespace {
std::size_t g_failed_allocation = 0;
}  // namespace

#if FLASHCOV_RECORD_ALLOCATIONS
void* operator new(std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;
  g_failed_allocation = n;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return ::operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
#endif

namespace {

std::string OutOfMemory() {
  std::string size;
  if (g_failed_allocation > 0)
    size = ": an allocation of " + flashcov::FormatBytes(static_cast<double>(g_failed_allocation)) +
           " failed";
  return std::string("error: out of memory while ") + flashcov::cli::CurrentStep() + size +
         " (memory limit " + flashcov::FormatBytes(flashcov::MemoryBudget()) +
         "; see --memory-limit)";
}

// --memory-limit GiB, taken out of argv by every command (the budget of engine/base/limits.h).
void TakeMemoryLimit(int& argc, char** argv) {
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i], value;
    int used = 1;
    if (a.rfind("--memory-limit=", 0) == 0) {
      value = a.substr(std::strlen("--memory-limit="));
    } else if (a == "--memory-limit") {
      if (i + 1 >= argc)
        throw flashcov::cli::UsageError("flashcov: --memory-limit needs a value (GiB)");
      value = argv[i + 1];
      used = 2;
    } else {
      continue;
    }
    double gib = 0;
    const auto r = std::from_chars(value.data(), value.data() + value.size(), gib);
    if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !(gib >= 0.01) || gib > 1e6)
      throw flashcov::cli::UsageError(
          "flashcov: --memory-limit expects a size in GiB in [0.01, 1e6], got '" +
          flashcov::PrintableValue(value) + "'");
    flashcov::SetMemoryBudget(gib * 1024.0 * 1024.0 * 1024.0);
    for (int j = i; j + used <= argc; ++j) argv[j] = argv[j + used];
    argc -= used;
    --i;
  }
}

// Runs command `c`: its exit status, and in `line` what to print on stderr (empty for nothing).
int RunCommand(const Command& c, int argc, char** argv, std::string& line) {
  try {
    TakeMemoryLimit(argc, argv);
    const int status = c.run(argc - 2, argv + 2);
    if (flashcov::CancelRequested() && flashcov::OutputsCommitted()) {
      // The signal came during the commit, which it let finish: the new set is in place.
      line = "flashcov: a signal came as the outputs were committed; they are complete";
      return status;
    }
    flashcov::ThrowIfCancelled();  // validate, model: no output to keep, the signal decides
    return status;
  } catch (const flashcov::cli::MpiPeersFailed& e) {
    return e.status;  // another rank failed and prints
  } catch (const flashcov::Cancelled& e) {
    const int sig = e.signal() > 0 ? e.signal() : SIGINT;
    line = std::string("flashcov: stopped by ") +
           (sig == SIGTERM  ? "SIGTERM"
            : sig == SIGINT ? "SIGINT"
                            : "a signal") +
           "; nothing was written, the output folder is as it was";
    return 128 + sig;
  } catch (const flashcov::cli::UsageError& e) {
    line = e.what();
    return 2;
  } catch (const flashcov::InputError& e) {
    line = std::string("error: ") + e.what();
    return 2;
  } catch (const std::bad_alloc&) {
    line = OutOfMemory();
    return 1;
  } catch (const std::length_error&) {
    line = OutOfMemory();
    return 1;
  } catch (const flashcov::InjectedFault& e) {
    line = std::string("error: ") + e.what();
    return 1;
  } catch (const std::exception& e) {
    line = std::string("internal error: ") + e.what();
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  EnableHugePagesOnce(argv);
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::printf("flashcov %s\n", FLASHCOV_VERSION);
    return 0;
  }
  flashcov::InstallCancelSignalHandlers();
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    // Under mpirun every rank runs the command; the lowest failing rank prints its line
    // (apps/mpi.h), rank 0 the line of a success.
    flashcov::cli::StartMpiIfLaunched(&argc, &argv);
    std::string line;
    int status = RunCommand(c, argc, argv, line);
    bool print = true;
    status = flashcov::cli::MpiFinish(status, print);
    if (print && !line.empty()) std::fprintf(stderr, "%s\n", line.c_str());
    return status;
  }
  std::fprintf(stderr, "flashcov: unknown command '%s'\n%s", argv[1], kUsage);
  return 2;
}
