#pragma once
// Elapsed time in milliseconds on the steady clock: the timings every reply, log and solver result
// carries, written once.
#include <chrono>

namespace reloc {

inline double ms_between(std::chrono::steady_clock::time_point from, std::chrono::steady_clock::time_point to) {
  return std::chrono::duration<double, std::milli>(to - from).count();
}

inline double ms_since(std::chrono::steady_clock::time_point t) {
  return ms_between(t, std::chrono::steady_clock::now());
}

}  // namespace reloc
