// The native barrier-Newton back-end: its derivatives against finite differences, its feasible
// step bound, and solves with known answers (and against Ipopt) through the registry.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "init_maps.hpp"
#include "finite_differences.hpp"
#include "newton_barrier.hpp"
#include "shapes.hpp"
#include "solver.hpp"

namespace {

using namespace sm;

Points rotated(const Points& X, double angle) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return X * R.transpose();
}

// X with every point moved by a random tangent offset of size ~amp, normalised.
Points jittered(const Points& X, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Points Y = X;
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    Eigen::Vector3d d(nd(rng), nd(rng), nd(rng));
    Y.row(i) += amp * d.transpose();
    Y.row(i).normalize();
  }
  return Y;
}

double min_scaled_det(const SphereProblem& p, const Points& X) {
  std::vector<double> d(p.num_faces());
  p.face_dets(X.data(), d.data());
  return p.orientation_scale() * *std::min_element(d.begin(), d.end());
}

// Dense symmetric matrix from the model's lower-triangle values: diag(hf_i I_2) + mu * hb.
Eigen::MatrixXd dense_hessian(const newton::BarrierModel& model, const std::vector<double>& hf,
                              const std::vector<double>& hb, double mu) {
  Eigen::SparseMatrix<double> L = model.pattern();
  std::copy(hb.begin(), hb.end(), L.valuePtr());
  const int N = static_cast<int>(L.rows());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
  for (int c = 0; c < N; ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it) {
      H(it.row(), c) += mu * it.value();
      if (it.row() != c) H(c, it.row()) += mu * it.value();
    }
  for (int i = 0; i < N / 2; ++i) H(2 * i, 2 * i) += hf[i], H(2 * i + 1, 2 * i + 1) += hf[i];
  return H;
}

struct SmallCase {
  TriMesh mesh;
  Points target, x;
};

SmallCase small_case() {
  SmallCase c;
  c.mesh = shapes::bumpy_sphere(1, 0.3, 7u);
  c.target = central_projection(c.mesh, surface_centroid(c.mesh));
  c.x = jittered(rotated(c.target, 0.25), 0.01, 3u);
  return c;
}

TEST(NewtonBarrier, TangentBasesAreOrthonormalAndRightHanded) {
  const TriMesh m = shapes::icosphere(2);
  std::vector<double> E(6 * m.num_vertices());
  newton::tangent_bases(m.V.data(), m.num_vertices(), E.data());
  for (int i = 0; i < m.num_vertices(); ++i) {
    const Eigen::Vector3d v = m.V.row(i).transpose();
    const Eigen::Vector3d e1(E[6 * i], E[6 * i + 1], E[6 * i + 2]), e2(E[6 * i + 3], E[6 * i + 4], E[6 * i + 5]);
    EXPECT_NEAR(e1.norm(), 1, 1e-14);
    EXPECT_NEAR(e2.norm(), 1, 1e-14);
    EXPECT_NEAR(e1.dot(e2), 0, 1e-14);
    EXPECT_NEAR(e1.dot(v), 0, 1e-14);
    EXPECT_LT((e1.cross(e2) - v).norm(), 1e-14);
  }
}

// Gradient and exact Hessian of p -> Phi(R_x(p)) at p = 0 against finite differences, for both
// objective forms.
TEST(NewtonBarrier, DerivativesMatchFiniteDifferences) {
  const SmallCase c = small_case();
  const int n = c.mesh.num_vertices(), N = 2 * n;
  for (ObjectiveForm form : {ObjectiveForm::Quadratic, ObjectiveForm::Linear}) {
    SphereProblem prob(c.mesh.F, c.target, 1e-3, ConstraintMode::PerFace, form);
    newton::BarrierModel model(prob);
    ASSERT_GT(min_scaled_det(prob, c.x), 0.05);
    const double mu = 0.05, eps_w = 1e-3;
    std::vector<double> E(6 * n), gf(N), gb(N), hf(n), hb(model.nnz()), y(3 * n);
    newton::tangent_bases(c.x.data(), n, E.data());
    model.derivatives(c.x.data(), E.data(), eps_w, false, gf.data(), gb.data(), hf.data(), hb.data());
    auto phi = [&](const Eigen::VectorXd& p) {
      newton::retract(c.x.data(), E.data(), p.data(), 1.0, n, y.data());
      return model.value(y.data(), mu, eps_w);
    };
    const double phi0 = phi(Eigen::VectorXd::Zero(N));
    ASSERT_TRUE(std::isfinite(phi0));

    // gradient: central differences
    const sm::testing::FdError g = sm::testing::gradient_fd_error(phi, N, [&](int k) { return gf[k] + mu * gb[k]; });
    EXPECT_LT(g.error, 1e-6 * std::max(1.0, g.scale)) << to_string(form);

    // Hessian: second differences of Phi
    const Eigen::MatrixXd H = dense_hessian(model, hf, hb, mu);
    const double herr = sm::testing::hessian_fd_error(phi, H);
    EXPECT_LT(herr, 1e-4 * std::max(1.0, H.cwiseAbs().maxCoeff())) << to_string(form);

    // The projected Hessian is PSD and no lower than the exact one along the faces' blocks.
    std::vector<double> hfp(n), hbp(model.nnz());
    model.projected(hf.data(), hfp.data(), hbp.data());
    const Eigen::MatrixXd Hp = dense_hessian(model, hfp, hbp, mu);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hp);
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * Hp.cwiseAbs().maxCoeff());
  }
}

TEST(NewtonBarrier, FirstPositiveRoot) {
  // q(t) = (1 - t)(2 - t)(3 - t) = 6 - 11 t + 6 t^2 - t^3: first root 1
  EXPECT_NEAR(newton::first_positive_root(6, -11, 6, -1, 5), 1.0, 1e-12);
  EXPECT_LT(newton::first_positive_root(6, -11, 6, -1, 5), 1.0);
  // no root below the cap
  EXPECT_EQ(newton::first_positive_root(6, -11, 6, -1, 0.5), 0.5);
  // q = 1 + t^3 > 0 on t > 0
  EXPECT_EQ(newton::first_positive_root(1, 0, 0, 1, 10), 10);
  // touching from above then crossing: q = (t - 1)^2 (2 - t) + 1e-3 has a dip near 1, no root before
  // t ~ 2.0005
  const double r = newton::first_positive_root(2 + 1e-3, -5, 4, -1, 3);
  EXPECT_NEAR(r, 2.0 + 1e-3, 2e-5);
  // linear and quadratic degenerate cases
  EXPECT_NEAR(newton::first_positive_root(1, -2, 0, 0, 5), 0.5, 1e-12);
  EXPECT_NEAR(newton::first_positive_root(1, 0, -4, 0, 5), 0.5, 1e-12);
}

// max_step keeps every det above eps along the whole straight step: check on a fine grid.
TEST(NewtonBarrier, MaxStepKeepsEveryDetAboveEps) {
  const SmallCase c = small_case();
  const int n = c.mesh.num_vertices();
  SphereProblem prob(c.mesh.F, c.target, 1e-3);
  newton::BarrierModel model(prob);
  std::vector<double> E(6 * n), p(2 * n);
  newton::tangent_bases(c.x.data(), n, E.data());
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (double& v : p) v = 0.5 * nd(rng);
  const double eps_w = 0.2;
  const double t = model.max_step(c.x.data(), E.data(), p.data(), eps_w, 10.0);
  ASSERT_LT(t, 10.0);
  ASSERT_GT(t, 0.0);
  const double s = prob.orientation_scale();
  auto min_unnormalised = [&](double tt) {
    double mn = 1e300;
    for (int f = 0; f < prob.num_faces(); ++f) {
      Eigen::Vector3d P[3];
      for (int k = 0; k < 3; ++k) {
        const int i = c.mesh.F(f, k);
        for (int d = 0; d < 3; ++d)
          P[k][d] = c.x(i, d) + tt * (p[2 * i] * E[6 * i + d] + p[2 * i + 1] * E[6 * i + 3 + d]);
      }
      mn = std::min(mn, s * P[0].dot(P[1].cross(P[2])));
    }
    return mn;
  };
  for (int k = 0; k <= 1000; ++k) EXPECT_GT(min_unnormalised(t * k / 1000.0), eps_w);
  EXPECT_LT(min_unnormalised(t * 1.001), eps_w + 1e-9);
}

TEST(Newton, RegisteredWithCapabilities) {
  bool found = false;
  for (const auto& b : available_backends())
    if (b.name == "newton") found = b.exact_hessian && b.sparse && b.feasible_iterates && !b.handles_equalities;
  EXPECT_TRUE(found);
  EXPECT_NE(create_backend("newton"), nullptr);
}

// Target = the icosphere itself: the start is the optimum.
TEST(Newton, StartAtTheOptimumConvergesImmediately) {
  const TriMesh ico = shapes::icosphere(3);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverSummary s = create_backend("newton")->solve(p, ico.V, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::Converged) << s.message;
  EXPECT_EQ(s.native_status, "newton_converged");
  EXPECT_EQ(s.end_state, EndState::FinalIterate);
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_LT(s.final_objective, 1e-8);
  EXPECT_LE(s.iterations, 3);
}

TEST(Newton, RecoversKnownOptimumFromRotatedStart) {
  const TriMesh ico = shapes::icosphere(2);
  SphereProblem p(ico.F, ico.V, 1e-3);
  const Points start = rotated(ico.V, 0.3);
  SolverSummary s = create_backend("newton")->solve(p, start, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::Converged) << s.message;
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_NEAR(s.final_objective, 0.0, 1e-6);
  EXPECT_LT((s.X - ico.V).cwiseAbs().maxCoeff(), 1e-3);
}

// A problem with active orientation constraints at the optimum: target = the central projection
// of a bumpy sphere (uneven faces), eps_fraction = 0.75 (faces below 3/4 of the mean size are
// bound), start = the uniform icosphere of the same connectivity.
struct ActiveCase {
  TriMesh mesh;
  Points target, start;
};
ActiveCase active_case() {
  ActiveCase c;
  c.mesh = shapes::bumpy_sphere(3, 0.4, 7u);
  c.target = central_projection(c.mesh, surface_centroid(c.mesh));
  c.start = rotated(shapes::icosphere(3).V, 0.3);
  return c;
}

TEST(Newton, ActiveConstraintsConvergeValidAndMatchIpopt) {
  const ActiveCase c = active_case();
  ASSERT_EQ(c.start.rows(), c.target.rows());
  ASSERT_TRUE(certify_sphere_map(c.mesh.F, c.start).valid);
  SphereProblem p(c.mesh.F, c.target, 0.75);
  ASSERT_GT(min_scaled_det(p, c.start), p.eps_fraction());
  ASSERT_LT(min_scaled_det(p, c.target), p.eps_fraction());  // the target itself is infeasible
  int calls = 0;
  SolverOptions o;
  o.progress = [&](const IterationRecord&) { ++calls; };
  SolverSummary s = create_backend("newton")->solve(p, c.start, o);
  EXPECT_EQ(s.status, SolveStatus::Converged) << s.message;
  EXPECT_EQ(s.end_state, EndState::FinalIterate);
  EXPECT_TRUE(s.certificate.valid) << s.certificate.report();
  EXPECT_LT(s.final_objective, s.initial_objective);
  // every iterate feasible (the trace records the violation of det >= eps at each), mu monotone
  ASSERT_FALSE(s.trace.empty());
  EXPECT_EQ(calls, static_cast<int>(s.trace.size()));
  EXPECT_EQ(static_cast<int>(s.trace.size()), s.iterations + 1);
  for (const auto& r : s.trace) EXPECT_EQ(r.constraint_violation, 0.0);
  for (size_t k = 1; k < s.trace.size(); ++k) EXPECT_LE(s.trace[k].mu, s.trace[k - 1].mu);
  EXPECT_GE(min_scaled_det(p, s.X), p.eps_fraction() * (1 - 1e-9));
  EXPECT_LT(min_scaled_det(p, s.X), p.eps_fraction() * 1.01);  // some constraints are active

  auto ipopt = create_backend("ipopt");
  if (!ipopt) GTEST_SKIP() << "ipopt not compiled in";
  // Both objectives carry a barrier bias of about (active constraints) x (final mu); with f ~ 5e-3
  // that is ~1e-3 relative at tol = 1e-6 (newton's gap bound m mu <= tol (1 + |f|) is then
  // nearly absolute), so compare both at tight tolerances: the 1e-5 relative.
  SolverOptions tight;
  tight.tolerance = 1e-10;
  SolverSummary si = ipopt->solve(p, c.start, tight);
  ASSERT_EQ(si.status, SolveStatus::Converged) << si.message;
  SolverSummary st = create_backend("newton")->solve(p, c.start, tight);
  EXPECT_TRUE(st.status == SolveStatus::Converged || st.status == SolveStatus::Acceptable) << st.message;
  EXPECT_TRUE(st.certificate.valid);
  EXPECT_NEAR(st.final_objective, si.final_objective, 1e-5 * std::abs(si.final_objective));
  // at the default tolerance the bias is within the gap bound
  EXPECT_NEAR(s.final_objective, si.final_objective, 2e-6);
}

// The Paper mode (three identical rows per face) and the linear objective form state the same
// problem: the same optimum.
TEST(Newton, PaperModeAndLinearFormGiveTheSameOptimum) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  SphereProblem pp(c.mesh.F, c.target, 0.75, ConstraintMode::Paper);
  SphereProblem pl(c.mesh.F, c.target, 0.75, ConstraintMode::PerFace, ObjectiveForm::Linear);
  auto b = create_backend("newton");
  const SolverSummary s = b->solve(p, c.start, SolverOptions{});
  const SolverSummary sp = b->solve(pp, c.start, SolverOptions{});
  const SolverSummary sl = b->solve(pl, c.start, SolverOptions{});
  ASSERT_EQ(s.status, SolveStatus::Converged) << s.message;
  ASSERT_EQ(sp.status, SolveStatus::Converged) << sp.message;
  ASSERT_EQ(sl.status, SolveStatus::Converged) << sl.message;
  EXPECT_NEAR(sp.final_objective, s.final_objective, 1e-9);
  EXPECT_NEAR(sl.final_objective, s.final_objective, 1e-6 * s.final_objective);
  EXPECT_TRUE(sp.certificate.valid);
  EXPECT_TRUE(sl.certificate.valid);
}

// A typed figure of the summary (SolverSummary::phases), NaN when absent; a phase's count, -1.
double phase_figure(const SolverSummary& s, const std::string& phase, const std::string& key) {
  for (const SolvePhase& ph : s.phases)
    if (ph.name == phase)
      for (const auto& [k, v] : ph.figures)
        if (k == key) return v;
  return std::nan("");
}
long phase_count(const SolverSummary& s, const std::string& phase) {
  for (const SolvePhase& ph : s.phases)
    if (ph.name == phase) return ph.count;
  return -1;
}

// The reduced solve (Cholesky of the strongly coupled vertices only, conjugate gradients on the
// full matrix) computes the same Newton steps as the full factorization: the same iterates up to
// the CG tolerance, so the same iterations and the same optimum.
TEST(Newton, ReducedSolveGivesTheSameIteratesAsTheFullFactorization) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  auto b = create_backend("newton");
  SolverOptions on, off;
  off.backend_options = {{"reduced_tol", "0"}};
  const SolverSummary sr = b->solve(p, c.start, on);
  const SolverSummary sf = b->solve(p, c.start, off);
  ASSERT_EQ(sr.status, SolveStatus::Converged) << sr.message;
  ASSERT_EQ(sf.status, SolveStatus::Converged) << sf.message;
  EXPECT_GT(phase_count(sr, "reduced_solve"), 0) << sr.message;
  EXPECT_EQ(phase_count(sf, "reduced_solve"), 0) << sf.message;
  EXPECT_TRUE(sr.certificate.valid);
  EXPECT_NEAR(sr.final_objective, sf.final_objective, 1e-8 * std::abs(sf.final_objective));
  EXPECT_NEAR(sr.iterations, sf.iterations, 2);
  ASSERT_EQ(sr.X.rows(), sf.X.rows());
  EXPECT_LT((sr.X - sf.X).cwiseAbs().maxCoeff(), 1e-5);
}

// When the strong set at reduced_tol holds more than reduced_max_fraction of the vertices, the
// threshold rises (up to reduced_tol_max) instead of falling back to the full factorization; the
// steps are still the Newton steps to the CG tolerance, so the same optimum.
TEST(Newton, ReducedSolveRaisesItsThresholdInsteadOfFactorizingEverything) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  auto b = create_backend("newton");
  SolverOptions fixed, adaptive, full;
  fixed.backend_options = {{"reduced_max_fraction", "0.05"}, {"reduced_tol_max", "1"}};
  adaptive.backend_options = {{"reduced_max_fraction", "0.05"}, {"reduced_tol_max", "1e6"}};
  full.backend_options = {{"reduced_tol", "0"}};
  const SolverSummary sx = b->solve(p, c.start, fixed);
  const SolverSummary sa = b->solve(p, c.start, adaptive);
  const SolverSummary sf = b->solve(p, c.start, full);
  ASSERT_EQ(sx.status, SolveStatus::Converged) << sx.message;
  ASSERT_EQ(sa.status, SolveStatus::Converged) << sa.message;
  ASSERT_EQ(sf.status, SolveStatus::Converged) << sf.message;
  // with the fixed threshold the 5% cap sends (nearly) every step to the full factorization
  const long fixed_reduced = phase_count(sx, "reduced_solve");
  const long adaptive_reduced = phase_count(sa, "reduced_solve");
  EXPECT_GT(adaptive_reduced, fixed_reduced) << sa.message << "\n" << sx.message;
  EXPECT_GT(phase_figure(sa, "reduced_solve", "largest_threshold"), 1.0) << sa.message;
  EXPECT_TRUE(sa.certificate.valid);
  EXPECT_NEAR(sa.final_objective, sf.final_objective, 1e-6 * std::abs(sf.final_objective));
}

TEST(Newton, IterationLimitIsReportedAndMapStaysValid) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7u);
  const Points target = central_projection(m, surface_centroid(m));
  const Points start = rotated(target, 0.8);
  SphereProblem p(m.F, target, 1e-3);
  SolverOptions o;
  o.max_iterations = 2;
  SolverSummary s = create_backend("newton")->solve(p, start, o);
  EXPECT_EQ(s.status, SolveStatus::IterationLimit) << s.message;
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(s.end_state, EndState::FinalIterate);
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_LT(s.final_objective, s.initial_objective);
}

TEST(Newton, InvalidStartIsRefused) {
  const TriMesh ico = shapes::icosphere(2);
  SphereProblem p(ico.F, ico.V, 1e-3);
  Points start = ico.V;
  start.col(0) = -start.col(0);  // a reflection: every face flipped
  SolverSummary s = create_backend("newton")->solve(p, start, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::InvalidStart);
  EXPECT_EQ(s.iterations, 0);
  EXPECT_EQ(s.end_state, EndState::Invalid);
  EXPECT_FALSE(s.certificate.valid);
}

TEST(Newton, StartBelowEpsIsHandledAndReported) {
  // A Tutte start clusters: some faces are far below eps_fraction.
  const TriMesh tube = shapes::bent_tube(24, 10, 6.0, 0.4, 3.5);
  const Points target = central_projection(tube, surface_centroid(tube));
  InitResult init = initial_map(tube, target, InitMethod::Tutte);
  ASSERT_TRUE(init.success) << init.message;
  SphereProblem p(tube.F, target, 1e-3);
  const double md = min_scaled_det(p, init.X);
  SolverSummary s = create_backend("newton")->solve(p, init.X, SolverOptions{});
  EXPECT_TRUE(s.certificate.valid) << s.certificate.report();
  EXPECT_LT(s.final_objective, s.initial_objective);
  if (md <= p.eps_fraction()) {
    EXPECT_NE(s.message.find("working bound"), std::string::npos) << s.message;
  }
  EXPECT_TRUE(s.status == SolveStatus::Converged || s.status == SolveStatus::Acceptable) << s.message;
}

// mu_0 ("auto") balances the objective's and the barrier's gradients with every slack counted as
// at least eps_fraction: the few near-degenerate faces of a thin start no longer make mu_0 tiny.
// A start whose every face is above eps_fraction gets the same mu_0 either way.
TEST(Newton, InitialMuIsNotSetByTheThinnestFaces) {
  auto mu0 = [](const SphereProblem& p, const Points& start, const char* clip) {
    SolverOptions o;
    o.keep_trace = true;
    o.max_iterations = 1;
    o.backend_options = {{"mu_auto_clip", clip}};
    const SolverSummary s = create_backend("newton")->solve(p, start, o);
    EXPECT_TRUE(s.certificate.valid);
    return s.trace.empty() ? std::nan("") : s.trace.front().mu;
  };
  const TriMesh ico = shapes::icosphere(3);
  const Points start = rotated(ico.V, 0.3);
  // Thin: vertex a moved to within 1e-7 of its neighbour b along the arc between them (the
  // icosphere's rings are convex, so every face stays positive; the two faces on edge ab become
  // ~1e-7 of their size).
  const int a = ico.F(0, 0), b = ico.F(0, 1);
  Points thin_start = start;
  thin_start.row(a) = (1e-7 * start.row(a) + (1 - 1e-7) * start.row(b)).normalized();
  SphereProblem p(ico.F, ico.V, 1e-3);
  ASSERT_TRUE(certify_sphere_map(ico.F, thin_start).valid);
  ASSERT_LT(min_scaled_det(p, thin_start), 1e-3 * p.eps_fraction());
  EXPECT_GT(mu0(p, thin_start, "on"), 10 * mu0(p, thin_start, "off"));

  ASSERT_GT(min_scaled_det(p, start), p.eps_fraction());
  EXPECT_EQ(mu0(p, start, "on"), mu0(p, start, "off"));
}

TEST(Newton, OptionsAreReportedAndBadOptionsThrow) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverOptions o;
  o.backend_options = {{"mu_factor", "0.1"}, {"linear_solver", "ldlt"}};
  SolverSummary s = create_backend("newton")->solve(p, rotated(ico.V, 0.2), o);
  EXPECT_EQ(s.status, SolveStatus::Converged) << s.message;
  bool seen_mu = false, seen_reg = false;
  for (const auto& kv : s.options_used) {
    if (kv.first == "mu_factor") seen_mu = kv.second == "0.1";
    if (kv.first == "regularization") seen_reg = true;
  }
  EXPECT_TRUE(seen_mu);
  EXPECT_TRUE(seen_reg);
  o.backend_options = {{"no_such_option", "1"}};
  EXPECT_THROW(create_backend("newton")->solve(p, ico.V, o), std::invalid_argument);
  o.backend_options = {{"mu_factor", "abc"}};
  EXPECT_THROW(create_backend("newton")->solve(p, ico.V, o), std::invalid_argument);
}

TEST(Newton, TimeLimitIsReported) {
  const TriMesh m = shapes::bumpy_sphere(4, 0.3, 7u);
  const Points target = central_projection(m, surface_centroid(m));
  SphereProblem p(m.F, target, 1e-3);
  SolverOptions o;
  o.time_limit_s = 1e-9;
  SolverSummary s = create_backend("newton")->solve(p, rotated(target, 0.5), o);
  EXPECT_EQ(s.status, SolveStatus::TimeLimit) << s.message;
  EXPECT_TRUE(s.certificate.valid);
}

// Number after "key " in the message, as a double (NaN when absent).

// KKT residual of the end point (the back-end stops only when it is <= kkt_tol x tolerance x
// max(1, largest objective or barrier force)): the tangential gradient of the Lagrangian
//   grad f - sum_f lambda_f grad(s det_f),  lambda_f = mu / (s det_f - eps)  (the barrier's multipliers)
// i.e. the Riemannian gradient of f + mu B at the final mu; with the complementarity lambda_f c_f = mu
// and m mu <= tol (1 + |f|) this makes the end point an approximate KKT point of eq. 8-10.
double kkt_residual(const SphereProblem& p, const Points& X, double mu, double* scale_out = nullptr) {
  newton::BarrierModel model(p);
  const int n = p.num_vertices();
  std::vector<double> E(6 * n), gf(2 * n), gb(2 * n), hf(n), hb(model.nnz());
  newton::tangent_bases(X.data(), n, E.data());
  model.derivatives(X.data(), E.data(), p.eps_fraction(), false, gf.data(), gb.data(), hf.data(), hb.data());
  double r = 0, scale = 1;
  for (int k = 0; k < 2 * n; ++k) {
    r = std::max(r, std::abs(gf[k] + mu * gb[k]));
    scale = std::max({scale, std::abs(gf[k]), std::abs(mu * gb[k])});
  }
  if (scale_out) *scale_out = scale;
  return r;
}

TEST(Newton, FinalKktResidualIsSmall) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  for (const char* dual : {"on", "off"}) {
    SCOPED_TRACE(dual);
    SolverOptions o;
    o.backend_options = {{"dual", dual}};
    if (std::string(dual) == "off") o.backend_options.emplace_back("centering_tol", "0.1");  // the previous default
    const SolverSummary s = create_backend("newton")->solve(p, c.start, o);
    ASSERT_EQ(s.status, SolveStatus::Converged) << s.message;
    ASSERT_EQ(s.end_state, EndState::FinalIterate);
    const double mu = phase_figure(s, "barrier", "final_mu");
    ASSERT_TRUE(mu > 0) << s.message;
    EXPECT_LE(p.num_faces() * mu, o.tolerance * (1 + std::abs(s.final_objective)));
    // scale: the objective's gradient at the start (O(1) per vertex far from the optimum)
    double scale = 0;
    const double r = kkt_residual(p, s.X, mu, &scale), r0 = kkt_residual(p, c.start, 0);
    EXPECT_LT(scale, 10);  // forces O(1) here, so the bound below is close to absolute
    std::printf("  dual %s: KKT residual %.3e (objective gradient at the start %.3e), %d steps\n", dual, r, r0,
                s.iterations);
    EXPECT_GE(phase_figure(s, "barrier", "kkt_residual"), 0) << "the KKT residual was measured";
    EXPECT_LE(r, o.tolerance * scale) << "residual " << r << ", objective gradient at the start " << r0 << "; " << s.message;
  }
}

// The primal-dual Hessian (multiplier estimates z_f in place of mu / c_f, dual = on, the default)
// changes the steps, not the problem: the same optimum as the primal barrier Hessian.
TEST(Newton, PrimalDualAndPrimalBarrierReachTheSameOptimum) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  auto b = create_backend("newton");
  SolverOptions on, off;
  off.backend_options = {{"dual", "off"}, {"centering_tol", "0.1"}};  // the previous default
  const SolverSummary sd = b->solve(p, c.start, on);
  const SolverSummary sp = b->solve(p, c.start, off);
  ASSERT_EQ(sd.status, SolveStatus::Converged) << sd.message;
  ASSERT_EQ(sp.status, SolveStatus::Converged) << sp.message;
  EXPECT_NE(sd.message.find("primal-dual Hessian"), std::string::npos) << sd.message;
  EXPECT_EQ(sp.message.find("primal-dual Hessian"), std::string::npos) << sp.message;
  EXPECT_TRUE(sd.certificate.valid);
  EXPECT_NEAR(sd.final_objective, sp.final_objective, 1e-6 * std::abs(sp.final_objective));
  EXPECT_GE(min_scaled_det(p, sd.X), p.eps_fraction() * (1 - 1e-9));
}

// projected_max_steps bounds the PSD-projected phase; extrapolate and correction_increase change
// the steps only: every variant reaches the same optimum with a valid map.
TEST(Newton, StepOptionsKeepTheOptimum) {
  const ActiveCase c = active_case();
  SphereProblem p(c.mesh.F, c.target, 0.75);
  auto b = create_backend("newton");
  const SolverSummary s0 = b->solve(p, c.start, SolverOptions{});
  ASSERT_EQ(s0.status, SolveStatus::Converged) << s0.message;
  const std::vector<std::pair<std::string, std::string>> variants = {
      {"projected_max_steps", "1"}, {"extrapolate", "8"}, {"correction_increase", "2"}, {"dual_kappa", "1e10"}};
  for (const auto& kv : variants) {
    SCOPED_TRACE(kv.first);
    SolverOptions o;
    o.backend_options = {kv};
    const SolverSummary s = b->solve(p, c.start, o);
    ASSERT_EQ(s.status, SolveStatus::Converged) << s.message;
    EXPECT_TRUE(s.certificate.valid);
    EXPECT_NEAR(s.final_objective, s0.final_objective, 1e-6 * std::abs(s0.final_objective));
    if (kv.first == "projected_max_steps") {
      EXPECT_LE(phase_figure(s, "assembly", "projected_hessian_steps"), 1) << s.message;
    }
  }
  SolverOptions bad;
  for (const auto& kv : std::vector<std::pair<std::string, std::string>>{
           {"dual", "maybe"}, {"dual_kappa", "0.5"}, {"extrapolate", "0.5"}, {"projection", "x"}}) {
    bad.backend_options = {kv};
    EXPECT_THROW(b->solve(p, c.start, bad), std::invalid_argument) << kv.first;
  }
}

}  // namespace
