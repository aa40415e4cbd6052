// How long work reports its progress: a callback taking the fraction done (0 … 1). It may be
// called from any thread, and calls from parallel workers may arrive out of order, so a
// receiver keeps the largest fraction it has seen. An empty function reports nothing.
#pragma once

#include <functional>

namespace flashcov {

using ProgressFn = std::function<void(double fraction)>;

inline void Report(const ProgressFn& progress, double fraction) {
  if (progress) progress(fraction);
}

}  // namespace flashcov
