// The common problem's derivatives against central finite differences, its layout and counts.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <random>

#include "problem.hpp"

namespace {

using namespace sm;

// A closed mesh with varied valences: octahedron with one face split (still genus 0).
Faces test_faces() {
  Faces F(10, 3);
  F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 6, 3, 5, 6, 5, 0, 6;
  return F;
}

Points random_points(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0, 1);
  Points X(n, 3);
  for (int i = 0; i < n; ++i) {
    X.row(i) << N(rng), N(rng), N(rng);
    X.row(i).normalize();
  }
  return X;
}

class ProblemDerivatives : public ::testing::TestWithParam<ConstraintMode> {};

TEST_P(ProblemDerivatives, MatchFiniteDifferences) {
  const Faces F = test_faces();
  const int n = 7;
  SphereProblem p(F, random_points(n, 1), 1e-3, GetParam());
  Points X = random_points(n, 2) * 1.1;  // off the sphere on purpose
  const int nx = p.num_variables(), m = p.num_constraints();
  const double h = 1e-6;
  std::vector<double> x(X.data(), X.data() + nx);

  // gradient
  std::vector<double> g(nx);
  p.objective_gradient(x.data(), g.data());
  for (int j = 0; j < nx; ++j) {
    auto xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    EXPECT_NEAR(g[j], (p.objective(xp.data()) - p.objective(xm.data())) / (2 * h), 1e-7);
  }

  // Jacobian (dense from triplets; duplicates summed)
  std::vector<int> jr(p.jacobian_nnz()), jc(p.jacobian_nnz());
  std::vector<double> jv(p.jacobian_nnz());
  p.jacobian_structure(jr.data(), jc.data());
  p.jacobian_values(x.data(), jv.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, nx);
  for (int k = 0; k < p.jacobian_nnz(); ++k) J(jr[k], jc[k]) += jv[k];
  std::vector<double> cp(m), cm(m);
  for (int j = 0; j < nx; ++j) {
    auto xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    p.constraints(xp.data(), cp.data());
    p.constraints(xm.data(), cm.data());
    for (int r = 0; r < m; ++r) EXPECT_NEAR(J(r, j), (cp[r] - cm[r]) / (2 * h), 1e-6) << "row " << r << " col " << j;
  }

  // Hessian of the Lagrangian with random multipliers, against differences of J^T lambda.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<double> lambda(m);
  for (auto& l : lambda) l = U(rng);
  std::vector<int> hr(p.hessian_nnz()), hc(p.hessian_nnz());
  std::vector<double> hv(p.hessian_nnz());
  p.hessian_structure(hr.data(), hc.data());
  p.hessian_values(x.data(), 1.0, lambda.data(), hv.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nx, nx);
  for (int k = 0; k < p.hessian_nnz(); ++k) {
    ASSERT_GE(hr[k], hc[k]) << "Hessian entries must be in the lower triangle";
    H(hr[k], hc[k]) += hv[k];
    if (hr[k] != hc[k]) H(hc[k], hr[k]) += hv[k];
  }
  auto grad_lagrangian = [&](const std::vector<double>& xx) {
    std::vector<double> v(p.jacobian_nnz());
    p.jacobian_values(xx.data(), v.data());
    Eigen::VectorXd gl = Eigen::VectorXd::Zero(nx);
    for (int k = 0; k < p.jacobian_nnz(); ++k) gl[jc[k]] += lambda[jr[k]] * v[k];
    return gl;
  };
  for (int j = 0; j < nx; ++j) {
    auto xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    Eigen::VectorXd col = (grad_lagrangian(xp) - grad_lagrangian(xm)) / (2 * h);
    for (int i = 0; i < nx; ++i) EXPECT_NEAR(H(i, j), col[i], 1e-6) << "H(" << i << "," << j << ")";
  }
}

INSTANTIATE_TEST_SUITE_P(BothModes, ProblemDerivatives,
                         ::testing::Values(ConstraintMode::PerFace, ConstraintMode::Paper));

TEST(Problem, CountsAndBounds) {
  const Faces F = test_faces();
  SphereProblem per(F, random_points(7, 1), 0.01, ConstraintMode::PerFace);
  SphereProblem paper(F, random_points(7, 1), 0.01, ConstraintMode::Paper);
  EXPECT_EQ(per.num_constraints(), 7 + 10);
  EXPECT_EQ(paper.num_constraints(), 7 + 30);
  EXPECT_NEAR(per.eps(), 0.01 * 8 * M_PI / 10, 1e-15);
  std::vector<double> lo(per.num_constraints()), up(per.num_constraints());
  per.constraint_bounds(lo.data(), up.data(), 1e19);
  EXPECT_EQ(lo[0], 1.0);
  EXPECT_EQ(up[0], 1.0);
  EXPECT_EQ(lo[7], 0.01);
  EXPECT_EQ(up[7], 1e19);
}

TEST(Problem, ObjectiveZeroAtTargetAndPaperRowsAgree) {
  const Faces F = test_faces();
  const Points T = random_points(7, 5);
  SphereProblem paper(F, T, 1e-3, ConstraintMode::Paper);
  EXPECT_NEAR(paper.objective(T.data()), 0.0, 1e-12);
  std::vector<double> g(paper.num_constraints());
  paper.constraints(T.data(), g.data());
  for (int f = 0; f < 10; ++f) {
    EXPECT_NEAR(g[7 + 3 * f], g[7 + 3 * f + 1], 1e-12);
    EXPECT_NEAR(g[7 + 3 * f], g[7 + 3 * f + 2], 1e-12);
  }
  // objective equals 1/2 sum |v - v0|^2 on the sphere
  const Points X = random_points(7, 6);
  EXPECT_NEAR(paper.objective(X.data()), 0.5 * (X - T).squaredNorm(), 1e-12);
}

// The distortion objective (symmetric Dirichlet of the chord triangles + lambda x eq. 8): its
// gradient against differences of its value, the Lagrangian's Hessian (with the appended vertex
// and edge entries) against differences of grad f + J^T lambda, in both objective forms.
class DistortionDerivatives : public ::testing::TestWithParam<ObjectiveForm> {};

TEST_P(DistortionDerivatives, MatchFiniteDifferences) {
  const Faces F = test_faces();
  const int n = 7;
  SphereProblem p(F, random_points(n, 1), 1e-3, ConstraintMode::PerFace, GetParam());
  std::mt19937 rr(11);
  std::normal_distribution<double> N(0, 1);
  Points rest = random_points(n, 7);
  for (int i = 0; i < n; ++i) rest.row(i) *= 1 + 0.3 * N(rr);  // not a sphere
  p.set_distortion_objective(rest, 0.7);
  EXPECT_EQ(p.objective_kind(), ObjectiveKind::Distortion);
  EXPECT_NEAR(p.paper_weight(), 0.7 * 4 * M_PI / n, 1e-15);
  Points X = random_points(n, 2) * 1.1;
  const int nx = p.num_variables(), m = p.num_constraints();
  std::vector<double> x(X.data(), X.data() + nx);
  const double f0 = p.objective(x.data());
  ASSERT_TRUE(std::isfinite(f0));
  const double h = 1e-6;
  std::vector<double> g(nx);
  p.objective_gradient(x.data(), g.data());
  for (int j = 0; j < nx; ++j) {
    auto xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    const double fd = (p.objective(xp.data()) - p.objective(xm.data())) / (2 * h);
    EXPECT_NEAR(g[j], fd, 1e-6 * (1 + std::abs(fd))) << "gradient " << j;
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  std::vector<double> lambda(m);
  for (auto& l : lambda) l = U(rng);
  const double sigma = 0.6;
  std::vector<int> hr(p.hessian_nnz()), hc(p.hessian_nnz());
  std::vector<double> hv(p.hessian_nnz());
  p.hessian_structure(hr.data(), hc.data());
  p.hessian_values(x.data(), sigma, lambda.data(), hv.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nx, nx);
  for (int k = 0; k < p.hessian_nnz(); ++k) {
    ASSERT_GE(hr[k], hc[k]) << "Hessian entries must be in the lower triangle";
    H(hr[k], hc[k]) += hv[k];
    if (hr[k] != hc[k]) H(hc[k], hr[k]) += hv[k];
  }
  std::vector<int> jr(p.jacobian_nnz()), jc(p.jacobian_nnz());
  p.jacobian_structure(jr.data(), jc.data());
  auto grad_lagrangian = [&](const std::vector<double>& xx) {
    std::vector<double> v(p.jacobian_nnz()), gg(nx);
    p.jacobian_values(xx.data(), v.data());
    p.objective_gradient(xx.data(), gg.data());
    Eigen::VectorXd gl = sigma * Eigen::Map<Eigen::VectorXd>(gg.data(), nx);
    for (int k = 0; k < p.jacobian_nnz(); ++k) gl[jc[k]] += lambda[jr[k]] * v[k];
    return gl;
  };
  for (int j = 0; j < nx; ++j) {
    auto xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    Eigen::VectorXd col = (grad_lagrangian(xp) - grad_lagrangian(xm)) / (2 * h);
    for (int i = 0; i < nx; ++i)
      EXPECT_NEAR(H(i, j), col[i], 1e-5 * (1 + std::abs(col[i]))) << "H(" << i << "," << j << ")";
  }
}

INSTANTIATE_TEST_SUITE_P(BothForms, DistortionDerivatives, ::testing::Values(ObjectiveForm::Linear, ObjectiveForm::Quadratic));

TEST(Problem, DistortionIsMinimalForAnIsometry) {
  // the rest mesh = the chord triangles themselves (scaled to area 4 pi): every face an isometry
  // up to the common scale, E = 16 pi when that scale is 1
  const Faces F = test_faces();
  const Points X = random_points(7, 9);
  SphereProblem p(F, X, 1e-3);
  p.set_distortion_objective(X, 0.0);
  double area = 0;
  for (int f = 0; f < 10; ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  // J = I / sqrt(k), k = 4 pi / area: P = 2 / k, Q = 1 / k^2, E = sum A_f k (2 / k)(1 + k^2)
  const double k = 4 * M_PI / area;
  EXPECT_NEAR(p.objective(X.data()), 4 * M_PI * (2 / k) * (1 + k * k), 1e-9);
  EXPECT_THROW(p.set_distortion_objective(X, -1.0), std::invalid_argument);
  EXPECT_THROW(p.set_distortion_objective(Points(3, 3), 0.0), std::invalid_argument);
}

TEST(Problem, RejectsBadEps) {
  EXPECT_THROW(SphereProblem(test_faces(), random_points(7, 1), -1.0), std::invalid_argument);
  EXPECT_THROW(SphereProblem(test_faces(), random_points(7, 1), std::nan("")), std::invalid_argument);
}

}  // namespace
