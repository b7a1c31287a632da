#pragma once
// Ceres back-end ("ceres"): every vertex a parameter block on ceres::SphereManifold<3> (eq. 9 holds
// exactly), the objective as residuals v_i - v0_i, orientation by a per-face barrier residual that
// rejects flipping steps, trust region (Levenberg-Marquardt) with sparse normal Cholesky, and a
// continuation on the barrier weight. See ceres_backend.cpp.
#include <memory>

#include "solver.hpp"

namespace sm {

BackendInfo ceres_backend_info();
std::unique_ptr<Backend> make_ceres_backend();

}  // namespace sm
