#pragma once
// Native primal-dual log-barrier Newton back-end on the product of spheres ("newton"; the barrier
// multipliers are variables as in Ipopt with dual = on, the default); see newton_backend.cpp for
// the method, its options and its stopping rule.
#include <memory>

#include "solver.hpp"

namespace sm {

BackendInfo newton_backend_info();
std::unique_ptr<Backend> make_newton_backend();

}  // namespace sm
