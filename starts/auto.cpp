// The names of the starts and initial_map: the dispatch to laplace, tutte and barycentric, and the
// auto chain (laplace, then tutte when laplace does not unfold). The multilevel fallback of auto
// needs a back-end: compute_start (compute_start.cpp, target sm_multilevel).
#include <chrono>
#include <stdexcept>
#include <string>
#include <utility>

#include "init_maps.hpp"
#include "timing.hpp"

namespace sm {

const char* to_string(InitMethod m) {
  switch (m) {
    case InitMethod::Auto: return "auto";
    case InitMethod::Laplace: return "laplace";
    case InitMethod::Barycentric: return "barycentric";
    case InitMethod::Tutte: return "tutte";
    case InitMethod::Multilevel: return "multilevel";
    case InitMethod::Given: return "given";
  }
  return "unknown";
}

InitMethod parse_init_method(const std::string& s) {
  if (s == "auto") return InitMethod::Auto;
  if (s == "laplace") return InitMethod::Laplace;
  if (s == "barycentric") return InitMethod::Barycentric;
  if (s == "tutte") return InitMethod::Tutte;
  if (s == "multilevel") return InitMethod::Multilevel;
  throw std::invalid_argument("unknown initial map method '" + s +
                              "' (expected auto, laplace, barycentric, tutte or multilevel)");
}

InitResult initial_map(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& options) {
  switch (method) {
    case InitMethod::Laplace: return laplace_init(mesh, target, options);
    case InitMethod::Tutte: return tutte_init(mesh, target, options);
    case InitMethod::Barycentric: return barycentric_init(mesh, target, options);
    case InitMethod::Auto: break;
    case InitMethod::Multilevel:
      throw std::invalid_argument("initial_map: the multilevel start needs a back-end (sm::multilevel_init, "
                                  "starts/multilevel.hpp)");
    case InitMethod::Given:
      throw std::invalid_argument("initial_map: a given start is not computed");
  }
  const auto t0 = std::chrono::steady_clock::now();
  InitResult lap = laplace_init(mesh, target, options);
  InitResult res;
  if (lap.success) {
    res = lap;
    res.message = "auto: " + lap.message;
    res.attempts.push_back(std::move(lap));
  } else {
    InitResult tut = tutte_init(mesh, target, options);
    res = tut;
    res.message = "auto: " + lap.message + "; tutte used instead: " + tut.message;
    if (!res.success) res.message += "; both failed";
    res.attempts.push_back(std::move(lap));
    res.attempts.push_back(std::move(tut));
  }
  res.time_s = seconds_since(t0);
  return res;
}

}  // namespace sm
