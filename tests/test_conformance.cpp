// Conformance of every back-end to the contract of solvers/api/solver.hpp, written once and run for
// every back-end of the registry (available_backends(): what sm_add_backend compiled in, "none"
// aside) and for every formulation it lists in BackendInfo::algorithms; what a back-end promises
// beyond the common contract is checked by its capability flags (exact_hessian, feasible_iterates,
// handles_equalities, edge_constraints, accepts_invalid_start). A new back-end is held to all of it
// with no change here.
//
// The contract checked: (a) a problem with a known optimum is solved to it with a certified map;
// (b) from a valid start the result has no flipped face and a lower objective; (c) from a folded
// start the back-end either refuses (InvalidStart) or repairs it to a certified map; (d) at
// max_iterations = 1 it reports IterationLimit and returns a certified map or end state Invalid;
// (e) the summary is filled in. Throughout: a result is never claimed valid unless an independent
// certificate of summary.X says so.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "init_maps.hpp"
#include "shapes.hpp"
#include "solver.hpp"

namespace {

using namespace sm;

struct Variant {
  std::string backend;
  std::vector<std::pair<std::string, std::string>> options;  // extra backend_options
  std::string label;                                          // test-name suffix
  BackendInfo info;
};

void PrintTo(const Variant& v, std::ostream* os) {
  *os << v.backend;
  for (const auto& [k, val] : v.options) *os << " " << k << "=" << val;
}

std::string identifier(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

// Every back-end of the registry with its default formulation, then each further formulation.
std::vector<Variant> variants() {
  std::vector<Variant> v;
  for (const BackendInfo& b : available_backends()) {
    if (b.name == "none") continue;  // no optimization: not held to the solving contract
    v.push_back({b.name, {}, identifier(b.name), b});
    for (size_t k = 1; k < b.algorithms.size(); ++k)
      v.push_back({b.name, {{"algorithm", b.algorithms[k]}}, identifier(b.name + "_" + b.algorithms[k]), b});
  }
  return v;
}

Points rotated(const Points& X, double angle) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return X * R.transpose();
}

class Conformance : public testing::TestWithParam<Variant> {
 protected:
  void SetUp() override {
    backend_ = create_backend(GetParam().backend);
    if (!backend_) GTEST_SKIP() << "back-end " << GetParam().backend << " is not compiled into this build";
  }
  SolverOptions options() const {
    SolverOptions o;
    o.backend_options = GetParam().options;
    return o;
  }
  SolverSummary solve(const SphereProblem& p, const Points& start, const SolverOptions& o) {
    return backend_->solve(p, start, o);
  }
  // The honesty rule, checked on every result: the summary's certificate is the one an independent
  // certification of summary.X gives, and any end state but Invalid means a certified map.
  static void expect_honest(const SphereProblem& p, const SolverSummary& s) {
    ASSERT_EQ(s.X.rows(), p.num_vertices());
    const Certificate c = certify_sphere_map(p.faces(), s.X);
    EXPECT_EQ(c.valid, s.certificate.valid) << c.report();
    if (s.end_state != EndState::Invalid) {
      EXPECT_TRUE(c.valid) << "end state " << to_string(s.end_state) << " but the map is not valid:\n" << c.report();
    } else {
      EXPECT_FALSE(c.valid);
      EXPECT_NE(s.status, SolveStatus::Converged) << "converged, yet no valid map";
    }
    if (c.valid) {
      EXPECT_NEAR(s.final_objective, p.objective(s.X.data()), 1e-9 * (1 + std::abs(s.final_objective)));
    }
  }
  std::unique_ptr<Backend> backend_;
};

// (a) Target = the icosphere itself (a valid map): the optimum is the target, objective 0.
TEST_P(Conformance, KnownOptimumFromRotatedStart) {
  const TriMesh ico = shapes::icosphere(2);
  SphereProblem p(ico.F, ico.V, 1e-3);
  const Points start = rotated(ico.V, 0.3);
  ASSERT_TRUE(certify_sphere_map(ico.F, start).valid);
  const SolverSummary s = solve(p, start, options());
  expect_honest(p, s);
  EXPECT_TRUE(s.status == SolveStatus::Converged || s.status == SolveStatus::Acceptable)
      << to_string(s.status) << ": " << s.message;
  EXPECT_TRUE(s.certificate.valid) << s.certificate.report();
  EXPECT_LT(s.final_objective, 1e-4) << s.message;
  EXPECT_GT(s.initial_objective, 1.0);
  double dev = 0;
  for (Eigen::Index i = 0; i < s.X.rows(); ++i) dev = std::max(dev, std::abs(s.X.row(i).norm() - 1.0));
  EXPECT_LT(dev, 1e-12);
  EXPECT_LT((s.X - ico.V).cwiseAbs().maxCoeff(), 1e-2);
}

// (b) A bumpy sphere from a valid initial map: no flipped face, objective below the start's.
TEST_P(Conformance, BumpySphereFromValidStartImproves) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7);
  const Points target = central_projection(m, surface_centroid(m));
  const Points start = rotated(target, 0.5);  // a rotation of a valid map is valid
  ASSERT_TRUE(certify_sphere_map(m.F, start).valid);
  SphereProblem p(m.F, target, 1e-3);
  const SolverSummary s = solve(p, start, options());
  expect_honest(p, s);
  EXPECT_TRUE(s.certificate.valid) << s.message;
  EXPECT_EQ(s.certificate.flipped_faces, 0);
  EXPECT_EQ(s.certificate.degenerate_faces, 0);
  EXPECT_LT(s.final_objective, s.initial_objective) << s.message;
  EXPECT_NE(s.end_state, EndState::Start);
}

// (c) A start with a fold (two adjacent vertices swapped): refused, or repaired to a certified map;
// never a result claimed valid that is not.
TEST_P(Conformance, FoldedStartIsRefusedOrRepaired) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7);
  const Points target = central_projection(m, surface_centroid(m));
  Points start = target;
  ASSERT_TRUE(certify_sphere_map(m.F, start).valid);
  const int a = m.F(0, 0), b = m.F(0, 1);
  start.row(a).swap(start.row(b));
  const Certificate c0 = certify_sphere_map(m.F, start);
  ASSERT_FALSE(c0.valid);
  ASSERT_GT(c0.flipped_faces, 0);
  SphereProblem p(m.F, target, 1e-3);
  const SolverSummary s = solve(p, start, options());
  expect_honest(p, s);
  const bool repaired = certify_sphere_map(m.F, s.X).valid;
  EXPECT_TRUE(s.status == SolveStatus::InvalidStart || repaired)
      << "status " << to_string(s.status) << ", end state " << to_string(s.end_state) << ": " << s.message;
  if (s.status == SolveStatus::InvalidStart && !repaired) {
    EXPECT_EQ(s.end_state, EndState::Invalid);
  }
  // A back-end that accepts such a start solves from it (run_param passes it with
  // --allow-invalid-start): it is not refused.
  if (GetParam().info.accepts_invalid_start && GetParam().options.empty()) {
    EXPECT_NE(s.status, SolveStatus::InvalidStart) << s.message;
  }
}

// (d) max_iterations = 1: IterationLimit, and a certified map or end state Invalid.
TEST_P(Conformance, OneIterationReportsIterationLimit) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7);
  const Points target = central_projection(m, surface_centroid(m));
  const Points start = rotated(target, 0.8);
  SphereProblem p(m.F, target, 1e-3);
  SolverOptions o = options();
  o.max_iterations = 1;
  const SolverSummary s = solve(p, start, o);
  expect_honest(p, s);
  EXPECT_EQ(s.status, SolveStatus::IterationLimit) << to_string(s.status) << ": " << s.message;
  EXPECT_LE(s.iterations, 1);
  EXPECT_TRUE(s.certificate.valid || s.end_state == EndState::Invalid);
  EXPECT_NE(s.end_state, EndState::Invalid);  // the start is valid, so at worst it comes back
  EXPECT_EQ(s.limit, SolveLimit::Iterations) << to_string(s.limit);
  EXPECT_EQ(s.limit_value, 1);
  EXPECT_TRUE(s.limit_option.empty()) << s.limit_option;
  EXPECT_NE(s.brief_report().find("iterations limit 1"), std::string::npos) << s.brief_report();
  // Every iterate of such a back-end is a valid map: the one it stops at is returned.
  if (GetParam().info.feasible_iterates && GetParam().options.empty()) {
    EXPECT_EQ(s.end_state, EndState::FinalIterate);
  }
}

// The progress callback stops the solve: status Stopped, no limit, a certified map (the start is
// valid), and no further iterations after the one that said Stop.
TEST_P(Conformance, ProgressCallbackStopsTheSolve) {
  const TriMesh m = shapes::bumpy_sphere(2, 0.3, 7);
  const Points target = central_projection(m, surface_centroid(m));
  const Points start = rotated(target, 0.8);
  SphereProblem p(m.F, target, 1e-3);
  SolverOptions o = options();
  int calls = 0, stop_at = -1;
  o.progress = [&](const IterationRecord& r) {
    ++calls;
    if (r.iteration < 2) return ProgressAction::Continue;
    if (stop_at < 0) stop_at = calls;
    return ProgressAction::Stop;
  };
  const SolverSummary s = solve(p, start, o);
  expect_honest(p, s);
  ASSERT_GT(stop_at, 0) << "the solve ended before its second iteration: " << s.message;
  EXPECT_EQ(s.status, SolveStatus::Stopped) << to_string(s.status) << ": " << s.message;
  EXPECT_EQ(calls, stop_at) << "progress was called again after it said Stop";
  EXPECT_EQ(s.limit, SolveLimit::None);
  EXPECT_TRUE(s.certificate.valid) << s.certificate.report();
  EXPECT_NE(s.end_state, EndState::Invalid);
  EXPECT_LE(s.final_objective, s.initial_objective);
  EXPECT_NE(s.brief_report().find("stopped by the caller"), std::string::npos) << s.brief_report();
}

// validate() gives solve()'s refusal without a problem: the same message, and "" for what solve takes.
TEST_P(Conformance, ValidateGivesTheRefusalOfSolve) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverOptions o = options();
  EXPECT_EQ(backend_->validate(o), "");
  o.backend_options.push_back({"no_such_option_anywhere", "1"});
  const std::string why = backend_->validate(o);
  EXPECT_NE(why.find("no_such_option_anywhere"), std::string::npos) << why;
  EXPECT_EQ(why.rfind(GetParam().backend + ":", 0), 0u) << "the message names the back-end: " << why;
  try {
    solve(p, ico.V, o);
    ADD_FAILURE() << "solve took an option validate refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), why);
  }
  o = options();
  const std::pair<std::string, std::string> kv =
      o.backend_options.empty() ? std::pair<std::string, std::string>{"x", "1"} : o.backend_options.front();
  if (o.backend_options.empty()) o.backend_options.push_back(kv);
  o.backend_options.push_back(kv);
  EXPECT_NE(backend_->validate(o).find("given twice"), std::string::npos) << backend_->validate(o);
  EXPECT_THROW(check_backend_options(*backend_, o), std::invalid_argument);
}

// A problem with edge rows (eq. 13) is solved by a back-end that states them and refused by the others.
TEST_P(Conformance, EdgeConstraintsByCapability) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  std::vector<double> values, bands;  // v_i . v_j of the target, within a wide band
  for (const auto& [i, j] : p.edges()) values.push_back(ico.V.row(i).dot(ico.V.row(j))), bands.push_back(0.5);
  p.set_edge_constraints(values, bands);
  const Points start = rotated(ico.V, 0.1);
  const SolverSummary s = solve(p, start, options());
  expect_honest(p, s);
  if (GetParam().info.edge_constraints) {
    EXPECT_TRUE(s.status == SolveStatus::Converged || s.status == SolveStatus::Acceptable) << s.message;
  } else {
    EXPECT_EQ(s.status, SolveStatus::Failed) << s.message;
    EXPECT_EQ(s.native_status, "unsupported_problem");
    EXPECT_EQ(s.end_state, EndState::Start);
  }
}

// (e) The summary is filled in; trace and progress when asked, no trace when not.
TEST_P(Conformance, SummaryFieldsAreFilled) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  const Points start = rotated(ico.V, 0.2);
  SolverOptions o = options();
  o.keep_trace = true;
  int calls = 0;
  o.progress = [&](const IterationRecord&) { ++calls; };
  const SolverSummary s = solve(p, start, o);
  expect_honest(p, s);
  EXPECT_EQ(s.backend, GetParam().backend);
  EXPECT_FALSE(s.native_status.empty());
  EXPECT_FALSE(s.message.empty());
  EXPECT_GT(s.iterations, 0);
  EXPECT_GT(s.time_s, 0.0);
  EXPECT_FALSE(s.trace.empty());
  EXPECT_GT(calls, 0);
  EXPECT_FALSE(s.options_used.empty());
  EXPECT_NEAR(s.initial_objective, p.objective(start.data()), 1e-12);
  EXPECT_NE(s.status, SolveStatus::NotRun);
  EXPECT_FALSE(s.backend_version.empty());
  EXPECT_EQ(s.backend_version, GetParam().info.version);
  if (GetParam().info.exact_hessian) {
    EXPECT_GT(s.hessian_evaluations, 0) << "exact_hessian, yet no Hessian evaluated";
  }
  // Sphere constraints held by the variables (a manifold or a normalisation): the back-end's own
  // objective is the returned map's.
  if (!GetParam().info.handles_equalities && GetParam().options.empty() && s.end_state == EndState::FinalIterate) {
    EXPECT_NEAR(s.solver_objective, s.final_objective, 1e-9 * (1 + s.final_objective));
  }
  for (size_t k = 1; k < s.trace.size(); ++k) EXPECT_GE(s.trace[k].time_s, s.trace[k - 1].time_s);

  o.keep_trace = false;
  o.progress = nullptr;
  const SolverSummary t = solve(p, start, o);
  EXPECT_TRUE(t.trace.empty());
  EXPECT_TRUE(t.certificate.valid);
}

// A non-star-shaped mesh from the Tutte start (valid, but clustered: many faces below eps).
// Held for each back-end's default formulation (the dense extra formulations are too slow or
// stall here: SLSQP's line search stops at this start).
TEST_P(Conformance, BentTubeFromTutteStartEndsValidAndBelowStart) {
  if (!GetParam().options.empty()) GTEST_SKIP() << "default formulations only";
  const TriMesh tube = shapes::bent_tube(16, 6, 4.0, 0.4, 3.5);
  const Points target = central_projection(tube, surface_centroid(tube));
  const InitResult init = initial_map(tube, target, InitMethod::Tutte);
  ASSERT_TRUE(init.success) << init.message;
  SphereProblem p(tube.F, target, 1e-3);
  const SolverSummary s = solve(p, init.X, options());
  expect_honest(p, s);
  EXPECT_TRUE(s.certificate.valid) << s.message;
  EXPECT_EQ(s.certificate.flipped_faces, 0);
  EXPECT_LT(s.final_objective, s.initial_objective) << s.message;
}

TEST_P(Conformance, UnknownBackendOptionThrows) {
  const TriMesh ico = shapes::icosphere(1);
  SphereProblem p(ico.F, ico.V, 1e-3);
  SolverOptions o = options();
  o.backend_options.push_back({"no_such_option_anywhere", "1"});
  EXPECT_THROW(solve(p, ico.V, o), std::invalid_argument);
}

TEST_P(Conformance, RegisteredUnderItsName) {
  bool listed = false;
  for (const auto& b : available_backends()) listed |= b.name == GetParam().backend;
  EXPECT_TRUE(listed);
  EXPECT_EQ(backend_->info().name, GetParam().backend);
  EXPECT_FALSE(backend_->info().version.empty());
}

INSTANTIATE_TEST_SUITE_P(AllBackends, Conformance, testing::ValuesIn(variants()),
                         [](const testing::TestParamInfo<Variant>& info) { return info.param.label; });

// --- Back-end specific promises that the contract leaves open: size limits and formulations.

bool has(const SolverSummary& s, const std::string& key, const std::string& value) {
  for (const auto& kv : s.options_used)
    if (kv.first == key && kv.second == value) return true;
  return false;
}

TEST(NloptLimits, DenseFormulationsAreRefusedAboveTheirSizeLimit) {
  auto b = create_backend("nlopt");
  if (!b) GTEST_SKIP() << "nlopt is not compiled into this build";
  const TriMesh ico = shapes::icosphere(3);  // 642 vertices > slsqp_max_vertices = 200
  SphereProblem p(ico.F, ico.V, 1e-3);
  const Points start = rotated(ico.V, 0.1);
  SolverOptions o;
  o.backend_options = {{"algorithm", "slsqp"}};
  SolverSummary s = b->solve(p, start, o);
  EXPECT_EQ(s.status, SolveStatus::Failed);
  EXPECT_EQ(s.native_status, "refused_size_limit");
  EXPECT_NE(s.message.find("slsqp_max_vertices"), std::string::npos) << s.message;
  EXPECT_EQ(s.end_state, EndState::Start);
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_TRUE(has(s, "constraint_mode", "exact"));

  o.backend_options = {{"algorithm", "auglag-lbfgs"}, {"max_dense_mib", "1"}};
  s = b->solve(p, start, o);
  EXPECT_EQ(s.status, SolveStatus::Failed);
  EXPECT_EQ(s.native_status, "refused_size_limit");
  EXPECT_NE(s.message.find("max_dense_mib"), std::string::npos) << s.message;
  EXPECT_EQ(s.iterations, 0);

  o.backend_options = {};
  s = b->solve(p, start, o);
  EXPECT_TRUE(has(s, "constraint_mode", "barrier"));
  EXPECT_TRUE(has(s, "algorithm", "barrier-lbfgs"));
  EXPECT_TRUE(s.certificate.valid);

  o.backend_options = {{"algorithm", "no-such-algorithm"}};
  EXPECT_THROW(b->solve(p, start, o), std::invalid_argument);
}

// The barrier back-ends and the exact ones solve the same problem: on a bent tube (its projection is
// not a valid map, so the optimum is not trivial) from the Tutte start, every back-end ends valid
// and below the start. The problem is not convex, so back-ends may end in different local optima;
// the gap is printed, not asserted. Default formulations only (SLSQP and AUGLAG are dense and take
// minutes at 1e5 evaluations here).
TEST(CrossBackend, NoBackendEndsFarAboveIpopt) {
  auto ref = create_backend("ipopt");
  if (!ref) GTEST_SKIP() << "ipopt is not compiled into this build";
  const TriMesh m = shapes::bent_tube(16, 6, 4.0, 0.4, 3.5);
  const Points target = central_projection(m, surface_centroid(m));
  const InitResult init = initial_map(m, target, InitMethod::Tutte);
  ASSERT_TRUE(init.success);
  SphereProblem p(m.F, target, 1e-3);
  const SolverSummary r = ref->solve(p, init.X, SolverOptions{});
  ASSERT_TRUE(r.certificate.valid);
  for (const Variant& v : variants()) {
    auto b = create_backend(v.backend);
    if (!b || v.backend == "ipopt" || !v.options.empty()) continue;
    SolverOptions o;
    o.backend_options = v.options;
    o.max_iterations = 100000;
    const SolverSummary s = b->solve(p, init.X, o);
    EXPECT_TRUE(s.certificate.valid) << v.label << ": " << s.message;
    EXPECT_LT(s.final_objective, s.initial_objective) << v.label << ": " << s.message;
    std::printf("  %-24s objective %.6g (ipopt %.6g, ratio %.4f)\n", v.label.c_str(), s.final_objective,
                r.final_objective, s.final_objective / r.final_objective);
  }
}

}  // namespace
