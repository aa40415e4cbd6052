#include "engine/base/limits.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

#include "sensors/error.h"

namespace flashcov {

namespace {

std::atomic<double> g_budget{0};  // 0: not set, use the default

double PhysicalMemory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return 8.0 * (1ull << 30);  // unknown: assume 8 GiB
  return static_cast<double>(pages) * static_cast<double>(page);
}

}  // namespace

double MemoryBudget() {
  const double b = g_budget.load();
  return b > 0 ? b : 0.75 * PhysicalMemory();
}

void SetMemoryBudget(double bytes) {
  g_budget.store(bytes);
}

std::string FormatBytes(double bytes) {
  static const char* kUnits[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (bytes >= 1024 && u < 6) bytes /= 1024, ++u;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g %s", bytes, kUnits[u]);
  return buf;
}

void RequireMemory(const std::string& file, const std::string& key, const std::string& what,
                   double bytes) {
  const double budget = MemoryBudget();
  if (!(bytes <= budget))
    throw InputError(file, key,
                     what + " would take " + FormatBytes(bytes) + ", over the memory limit of " +
                         FormatBytes(budget) + " (--memory-limit GiB)");
}

}  // namespace flashcov
