#pragma once
// The reference back-end: Ipopt (primal-dual interior point), exact Hessian of the Lagrangian,
// MUMPS (the only working linear solver of Debian's Ipopt).
#include <memory>

#include "solver.hpp"

namespace sm {
BackendInfo ipopt_backend_info();
std::unique_ptr<Backend> make_ipopt_backend();
}  // namespace sm
