#pragma once
// Native primal log-barrier Newton back-end on the product of spheres ("newton"); see
// newton_backend.cpp for the method, its options and its stopping rule.
#include <memory>

#include "solver.hpp"

namespace sm {

BackendInfo newton_backend_info();
std::unique_ptr<Backend> make_newton_backend();

}  // namespace sm
