#pragma once
// The back-ends compiled into this build, as sm_add_backend (solvers/CMakeLists.txt) registered
// them: the generated registered_backends.cpp defines registered_backends(). Used by the registry
// (registry.cpp) only.
#include <memory>
#include <string>
#include <vector>

#include "solver.hpp"

namespace sm {

struct RegisteredBackend {
  std::string name;
  BackendInfo (*info)();
  std::unique_ptr<Backend> (*make)();
};

/// In the order of the sm_add_backend lines; "none" is not among them (the registry adds it).
const std::vector<RegisteredBackend>& registered_backends();

}  // namespace sm
