#pragma once
// Central finite differences of a scalar function of a step p in R^N (the tests of the barrier
// model's tangent derivatives: test_newton.cpp, test_objective.cpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace sm::testing {

/// Largest |central difference - g[k]| over k (step h), and the largest |g[k]| (for a relative bound).
struct FdError {
  double error = 0, scale = 0;
};
template <class Phi, class Grad>
FdError gradient_fd_error(const Phi& phi, int N, const Grad& g, double h = 1e-6) {
  FdError r;
  for (int k = 0; k < N; ++k) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(N);
    e[k] = h;
    const double fd = (phi(e) - phi(-e)) / (2 * h);
    r.scale = std::max(r.scale, std::abs(g(k)));
    r.error = std::max(r.error, std::abs(fd - g(k)));
  }
  return r;
}

/// Largest |second central difference - H(i, j)| over i <= j (step h).
template <class Phi>
double hessian_fd_error(const Phi& phi, const Eigen::MatrixXd& H, double h = 1e-4) {
  const int N = static_cast<int>(H.rows());
  double err = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) {
      Eigen::VectorXd ei = Eigen::VectorXd::Zero(N), ej = Eigen::VectorXd::Zero(N);
      ei[i] = h, ej[j] = h;
      const double fd = (phi(ei + ej) - phi(ei - ej) - phi(ej - ei) + phi(-ei - ej)) / (4 * h * h);
      err = std::max(err, std::abs(fd - H(i, j)));
    }
  return err;
}

}  // namespace sm::testing
