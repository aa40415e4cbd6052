// flashcov: ray-traced coverage of flash LiDAR sensor networks.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "sensors/error.h"

namespace {

constexpr const char* kUsage =
    "usage: flashcov <command> [options]\n"
    "\n"
    "commands:\n"
    "  validate SCENE.yaml                 check a scene and its meshes, print a summary\n"
    "  model SCENE.yaml [--depth Z]        derived intrinsics of each sensor model (JSON)\n"
    "  evaluate SCENE.yaml --out DIR       coverage of the scene's sensors\n"
    "  optimize SCENE.yaml --out DIR       move the sensors to raise H (or greedy picks)\n"
    "  bench SCENE.yaml [--json FILE]      time the evaluation against raw Embree baselines\n"
    "  depth SCENE.yaml --sensor I --out DIR   synthetic depth image of one sensor\n"
    "  gencity --triangles N --seed S --out FILE.ply   a procedural benchmark city\n"
    "\n"
    "every command takes --help, --threads N and --quiet.\n";

struct Command {
  const char* name;
  int (*run)(int, char**);
};

constexpr Command kCommands[] = {
    {"validate", flashcov::cli::Validate},
    {"model", flashcov::cli::Model},
    {"evaluate", flashcov::cli::Evaluate},
    {"optimize", flashcov::cli::Optimize},
    {"bench", flashcov::cli::Bench},
    {"gencity", flashcov::cli::GenCity},
    {"depth", flashcov::cli::Depth},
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

int main(int argc, char** argv) {
  EnableHugePagesOnce(argv);
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      return c.run(argc - 2, argv + 2);
    } catch (const flashcov::cli::UsageError& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 2;
    } catch (const flashcov::InputError& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 2;
    } catch (const std::bad_alloc&) {
      std::fprintf(stderr, "error: out of memory\n");
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "internal error: %s\n", e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "flashcov: unknown command '%s'\n%s", argv[1], kUsage);
  return 2;
}
