// The distortion objective (issue 17): its tangent derivatives in the newton back-end's barrier
// model, a solve on a generated mesh (certified, lower conformal distortion than the paper
// objective's map), the coarse-to-fine start with distortion level solves, and the refusal by a
// back-end that cannot solve it. (The problem's own derivatives: test_problem.cpp.)
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "distortion.hpp"
#include "multilevel.hpp"
#include "finite_differences.hpp"
#include "newton_barrier.hpp"
#include "pipeline.hpp"
#include "shapes.hpp"
#include "solver.hpp"

namespace {

using namespace sm;

Points jittered(const Points& X, double amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  Points Y = X;
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    Y.row(i) += amp * Eigen::RowVector3d(nd(rng), nd(rng), nd(rng));
    Y.row(i).normalize();
  }
  return Y;
}

// Dense symmetric matrix diag(hf_i I_2) + hb (mu = 1: the energy's blocks do not scale with mu).
Eigen::MatrixXd dense(const newton::BarrierModel& model, const std::vector<double>& hf, const std::vector<double>& hb) {
  Eigen::SparseMatrix<double> L = model.pattern();
  std::copy(hb.begin(), hb.end(), L.valuePtr());
  const int N = static_cast<int>(L.rows());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
  for (int c = 0; c < N; ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it) {
      H(it.row(), c) += it.value();
      if (it.row() != c) H(c, it.row()) += it.value();
    }
  for (int i = 0; i < N / 2; ++i) H(2 * i, 2 * i) += hf[i], H(2 * i + 1, 2 * i + 1) += hf[i];
  return H;
}

TEST(DistortionObjective, BarrierModelDerivativesMatchFiniteDifferences) {
  const TriMesh mesh = shapes::bumpy_sphere(1, 0.3, 7u);
  const Points target = central_projection(mesh, surface_centroid(mesh));
  const Points x = jittered(target, 0.01, 3u);
  const int n = mesh.num_vertices(), N = 2 * n;
  for (ObjectiveForm form : {ObjectiveForm::Linear, ObjectiveForm::Quadratic}) {
    SphereProblem prob(mesh.F, target, 1e-3, ConstraintMode::PerFace, form);
    prob.set_distortion_objective(mesh.V, 0.5);
    newton::BarrierModel model(prob);
    const double mu = 1.0, eps_w = 1e-3;
    std::vector<double> E(6 * n), gf(N), gb(N), hf(n), hb(model.nnz()), y(3 * n);
    newton::tangent_bases(x.data(), n, E.data());
    model.derivatives(x.data(), E.data(), eps_w, false, gf.data(), gb.data(), hf.data(), hb.data());
    EXPECT_GT(model.objective_curvature(), 0);
    auto phi = [&](const Eigen::VectorXd& p) {
      newton::retract(x.data(), E.data(), p.data(), 1.0, n, y.data());
      return model.value(y.data(), mu, eps_w);
    };
    ASSERT_TRUE(std::isfinite(phi(Eigen::VectorXd::Zero(N))));
    const sm::testing::FdError g = sm::testing::gradient_fd_error(phi, N, [&](int k) { return gf[k] + mu * gb[k]; });
    EXPECT_LT(g.error, 1e-6 * std::max(1.0, g.scale)) << to_string(form);
    const Eigen::MatrixXd H = dense(model, hf, hb);
    const double herr = sm::testing::hessian_fd_error(phi, H);
    EXPECT_LT(herr, 1e-4 * std::max(1.0, H.cwiseAbs().maxCoeff())) << to_string(form);
    // the projected matrix (energy and barrier blocks projected per face) is PSD
    std::vector<double> hfp(n), hbp(model.nnz());
    model.projected(hf.data(), hfp.data(), hbp.data());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(dense(model, hfp, hbp));
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * H.cwiseAbs().maxCoeff());
  }
}

// The paper objective's map of a bent tube (eq. 8 crowds its far end), then the distortion
// objective's: both certified, the latter with a lower mean conformal distortion and E.
TEST(DistortionObjective, NewtonSolveIsCertifiedAndLessDistorted) {
  const TriMesh mesh = shapes::bent_tube(30, 10, 4.0, 0.4, 2.0);
  ParamRequest req;
  const ParamRun paper = run_param(mesh, req);
  ASSERT_TRUE(paper.succeeded()) << paper.solve.message;
  req.objective = ObjectiveKind::Distortion;
  const ParamRun dist = run_param(mesh, req);
  ASSERT_TRUE(dist.succeeded()) << dist.solve.message;
  EXPECT_EQ(dist.solve.status, SolveStatus::Converged) << dist.solve.message;
  EXPECT_TRUE(dist.solve.certificate.valid);
  const MapDistortion dp = map_distortion(mesh, paper.solve.X), dd = map_distortion(mesh, dist.solve.X);
  EXPECT_LT(dd.conformal_mean, dp.conformal_mean);
  SphereProblem e(mesh.F, paper.target, req.eps_fraction);
  e.set_distortion_objective(mesh.V, req.objective_lambda);
  EXPECT_LT(e.objective(dist.solve.X.data()), e.objective(paper.solve.X.data()));
  EXPECT_NEAR(e.objective(dist.solve.X.data()), dist.solve.final_objective, 1e-9 * dist.solve.final_objective);
}

// energy_correction_max: the exact energy blocks with a small inertia correction where the exact
// matrix is indefinite (the default), or the projected blocks at once (0). Both end converged and
// certified (not necessarily at the same local minimum: the energy is not convex); only the
// default takes corrected steps; a negative cap is refused.
double phase_figure(const SolverSummary& s, const std::string& phase, const std::string& name) {
  for (const SolvePhase& p : s.phases)
    if (p.name == phase)
      for (const auto& [k, v] : p.figures)
        if (k == name) return v;
  ADD_FAILURE() << "no figure " << phase << "." << name;
  return -1;
}

TEST(DistortionObjective, CorrectedExactEnergyBlocksOrProjectedOnes) {
  const TriMesh mesh = shapes::bent_tube(30, 10, 4.0, 0.4, 2.0);
  ParamRequest req;
  req.objective = ObjectiveKind::Distortion;
  const ParamRun corrected = run_param(mesh, req);
  req.solver_options.backend_options = {{"energy_correction_max", "0"}};
  const ParamRun projected = run_param(mesh, req);
  for (const ParamRun* r : {&corrected, &projected}) {
    ASSERT_TRUE(r->succeeded()) << r->solve.message;
    EXPECT_EQ(r->solve.status, SolveStatus::Converged) << r->solve.message;
    EXPECT_TRUE(r->solve.certificate.valid);
  }
  EXPECT_GT(phase_figure(corrected.solve, "assembly", "energy_corrected_steps"), 0);
  EXPECT_EQ(phase_figure(projected.solve, "assembly", "energy_corrected_steps"), 0);
  req.solver_options.backend_options = {{"energy_correction_max", "-1"}};
  EXPECT_THROW(run_param(mesh, req), std::invalid_argument);
}

// The multilevel start with distortion level solves: valid, and its levels solved.
TEST(DistortionObjective, MultilevelStartWithDistortionLevels) {
  const TriMesh mesh = shapes::bent_tube(60, 16, 6.0, 0.4, 2.5);
  const Points target = central_projection(mesh, surface_centroid(mesh));
  MultilevelOptions o;
  o.coarse_vertices = 300;
  o.objective = ObjectiveKind::Distortion;
  const InitResult r = multilevel_init(mesh, target, o);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.method, InitMethod::Multilevel) << r.message;
  EXPECT_GT(r.iterations, 0);
  o.objective = ObjectiveKind::Paper;
  const InitResult rp = multilevel_init(mesh, target, o);
  ASSERT_TRUE(rp.success) << rp.message;
  EXPECT_LT(map_distortion(mesh, r.X).conformal_mean, map_distortion(mesh, rp.X).conformal_mean);
}

TEST(DistortionObjective, BackEndsWithoutTheCapabilityRefuse) {
  const TriMesh mesh = shapes::bumpy_sphere(1, 0.3, 7u);
  bool newton = false;
  int refusing = 0;
  for (const auto& b : available_backends()) {
    if (b.name == "newton") newton = b.distortion_objective;
    if (b.distortion_objective) continue;
    ++refusing;
    auto be = create_backend(b.name);
    ParamRequest req;
    req.solver = b.name;
    req.objective = ObjectiveKind::Distortion;
    try {
      check_param_request(*be, req);
      ADD_FAILURE() << b.name << " accepted the distortion objective";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("does not solve the distortion objective"), std::string::npos) << e.what();
    }
    // and the back-end itself (through its capability guard) when handed such a problem
    const Points target = central_projection(mesh, surface_centroid(mesh));
    SphereProblem p(mesh.F, target, 1e-3);
    p.set_distortion_objective(mesh.V, 0.1);
    const SolverSummary s = be->solve(p, target, SolverOptions{});
    EXPECT_EQ(s.native_status, "unsupported_problem") << b.name;
    EXPECT_EQ(s.status, SolveStatus::Failed);
  }
  EXPECT_TRUE(newton);
  if (refusing == 0) GTEST_SKIP() << "every compiled-in back-end solves the distortion objective";
}

}  // namespace
