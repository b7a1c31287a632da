#pragma once
// Native primal-dual log-barrier Newton back-end on the product of spheres ("newton"; the barrier
// multipliers are variables as in Ipopt with dual = on, the default); newton_backend.cpp names the
// parts of the method (options: newton_options.hpp; stopping rule: newton_schedule.hpp).
#include <memory>

#include "solver.hpp"

namespace sm {

BackendInfo newton_backend_info();
std::unique_ptr<Backend> make_newton_backend();

}  // namespace sm
