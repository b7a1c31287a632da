// The Ipopt back-end on problems with known answers, through the registry.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "init_maps.hpp"
#include "shapes.hpp"
#include "solver.hpp"

namespace {

using namespace sm;

Points rotated(const Points& X, double angle) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return X * R.transpose();
}

TEST(Ipopt, RegisteredWithCapabilities) {
  bool found = false;
  for (const auto& b : available_backends())
    if (b.name == "ipopt") found = b.exact_hessian && b.sparse && b.handles_equalities;
  EXPECT_TRUE(found);
  EXPECT_NE(create_backend("ipopt"), nullptr);
  EXPECT_EQ(create_backend("no-such-solver"), nullptr);
}

// Target = the icosphere itself (already a valid map): the optimum is the target, objective 0.
TEST(Ipopt, RecoversKnownOptimumFromRotatedStart) {
  const TriMesh ico = shapes::icosphere(2);
  SphereProblem p(ico.F, ico.V, 1e-3);
  const Points start = rotated(ico.V, 0.3);
  ASSERT_TRUE(certify_sphere_map(ico.F, start).valid);
  SolverSummary s = create_backend("ipopt")->solve(p, start, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::Converged) << s.message;
  EXPECT_EQ(s.end_state, EndState::FinalIterate);
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_NEAR(s.final_objective, 0.0, 1e-6);
  EXPECT_LT((s.X - ico.V).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_GT(s.iterations, 0);
  EXPECT_FALSE(s.trace.empty());
}

TEST(Ipopt, NonStarShapedMeshEndsValidAndBelowStart) {
  const TriMesh tube = shapes::bent_tube(24, 10, 6.0, 0.4, 3.5);
  const Points target = central_projection(tube, surface_centroid(tube));
  InitResult init = initial_map(tube, target, InitMethod::Tutte);
  ASSERT_TRUE(init.success) << init.message;
  SphereProblem p(tube.F, target, 1e-3);
  SolverSummary s = create_backend("ipopt")->solve(p, init.X, SolverOptions{});
  EXPECT_TRUE(s.certificate.valid) << s.certificate.report();
  EXPECT_LT(s.final_objective, s.initial_objective);
  EXPECT_EQ(s.certificate.flipped_faces, 0);
}

TEST(Ipopt, IterationLimitIsReportedAndMapStaysValid) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7);
  const Points target = central_projection(m, surface_centroid(m));
  const Points start = rotated(target, 0.8);
  SphereProblem p(m.F, target, 1e-3);
  SolverOptions o;
  o.max_iterations = 2;
  SolverSummary s = create_backend("ipopt")->solve(p, start, o);
  EXPECT_EQ(s.status, SolveStatus::IterationLimit);
  EXPECT_EQ(s.native_status, "Maximum_Iterations_Exceeded");
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_NE(s.end_state, EndState::Invalid);
}

TEST(Ipopt, OptionsPassThroughAndBadOptionsThrow) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverOptions o;
  o.backend_options = {{"mu_strategy", "adaptive"}, {"tol", "1e-7"}};
  SolverSummary s = create_backend("ipopt")->solve(p, rotated(ico.V, 0.1), o);
  EXPECT_TRUE(s.certificate.valid);
  bool has = false;
  for (const auto& kv : s.options_used) has |= kv.first == "mu_strategy" && kv.second == "adaptive";
  EXPECT_TRUE(has);
  // every refusal names the option and what it takes
  auto refusal = [&](std::vector<std::pair<std::string, std::string>> given) {
    o.backend_options = std::move(given);
    try {
      create_backend("ipopt")->solve(p, ico.V, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal({{"no_such_ipopt_option", "1"}}), "ipopt: unknown option 'no_such_ipopt_option'");
  EXPECT_EQ(refusal({{"tol", "abc"}}), "ipopt: option tol=abc is not a number in (0, inf)");
  EXPECT_EQ(refusal({{"tol", "0x1p-3"}}), "ipopt: option tol=0x1p-3 is not a number in (0, inf)");
  EXPECT_EQ(refusal({{"max_iter", "1.5"}}), "ipopt: option max_iter=1.5 is not an integer in [0, inf)");
  EXPECT_EQ(refusal({{"max_iter", "99999999999"}}), "ipopt: option max_iter=99999999999 is not an integer in [0, inf)");
  EXPECT_EQ(refusal({{"max_iter", "2000000000"}, {"acceptable_tol", "1e-320"}}), "accepted");  // 10 digits; tiny
  EXPECT_EQ(refusal({{"mu_strategy", "fast"}}), "ipopt: option mu_strategy=fast: the value must be one of monotone, adaptive");
  EXPECT_EQ(refusal({{"tol", "1e-7"}, {"tol", "1e-8"}}), "ipopt: option tol given twice (1e-7, 1e-8)");
  EXPECT_NE(refusal({{"output_file", "a b.txt"}}).find("cannot be passed to Ipopt"), std::string::npos);
}

TEST(Ipopt, PaperModeTriplicatesConstraintsSameOptimum) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem per(ico.F, ico.V, 1e-3, ConstraintMode::PerFace);
  SphereProblem paper(ico.F, ico.V, 1e-3, ConstraintMode::Paper);
  EXPECT_EQ(paper.num_constraints(), ico.num_vertices() + 3 * ico.num_faces());
  const Points start = rotated(ico.V, 0.2);
  SolverSummary a = create_backend("ipopt")->solve(per, start, SolverOptions{});
  SolverSummary b = create_backend("ipopt")->solve(paper, start, SolverOptions{});
  EXPECT_TRUE(a.certificate.valid);
  EXPECT_TRUE(b.certificate.valid);
  EXPECT_NEAR(a.final_objective, b.final_objective, 1e-6);
}

TEST(NoneBackend, ReturnsCertifiedStart) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverSummary s = create_backend("none")->solve(p, ico.V, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::NotRun);
  EXPECT_EQ(s.end_state, EndState::Start);
  EXPECT_TRUE(s.certificate.valid);
  // An invalid start is never returned as valid.
  Points bad = ico.V;
  bad.row(0) *= -1;
  SolverSummary t = create_backend("none")->solve(p, bad, SolverOptions{});
  EXPECT_EQ(t.end_state, EndState::Invalid);
  EXPECT_FALSE(t.certificate.valid);
}

}  // namespace
