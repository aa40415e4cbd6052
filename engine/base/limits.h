// What a run may ask of the machine, checked before anything is allocated: a memory budget
// (75 % of the physical memory unless --memory-limit says otherwise) and the hard limits that
// an index type or a loop counter sets. A key whose estimate is over a limit is bad input: one
// line naming the file, the key, the value, what it would take and the limit (exit 2).
#pragma once

#include <cstdint>
#include <string>

namespace flashcov {

// Sensors of one scene or one candidate set: the best sensor of a point is stored as a 16-bit
// index + 1 (PointResults::cell), 0 meaning none.
inline constexpr std::size_t kMaxSensors = 65534;
// Steps of the control law (optimize.duration / optimize.dt) and of greedy rounds.
inline constexpr double kMaxSteps = 1e7;
// Scene and candidates files are YAML parsed into a tree of about 100 times their size.
inline constexpr std::uintmax_t kMaxYamlFileBytes = std::uintmax_t{64} << 20;

// The memory budget in bytes: SetMemoryBudget's value, or 75 % of the physical memory.
double MemoryBudget();
// Sets the budget (bytes > 0); the command line's --memory-limit GiB.
void SetMemoryBudget(double bytes);

// "12.3 GiB", "512 MiB", "800 KiB": a byte count for a message.
std::string FormatBytes(double bytes);

// Throws InputError(file, key, "<what> would take <bytes>, over the memory limit of <budget>
// (--memory-limit GiB)") when `bytes` exceeds the budget. `what` names the request in the
// input's terms ("max_edge 0.01 m makes 4.1e9 task points").
void RequireMemory(const std::string& file, const std::string& key, const std::string& what,
                   double bytes);

}  // namespace flashcov
