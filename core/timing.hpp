#pragma once
// Wall-clock phase timing, as every stats record and experiment reports it.
#include <chrono>

namespace sm {

/// Seconds elapsed since t (steady clock).
inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace sm
