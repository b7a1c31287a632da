// --init auto as a sequence of starts (sm::AutoStarts, starts/multilevel.hpp) walked by
// sm::run_param (pipeline/): a start the back-end cannot leave (a failure at step 0, or before any
// valid iterate better than the start: issue 17, newton's line search on a tutte start whose
// smallest det is 2e-18) leads to the next start in the auto order, recorded in the run and its
// stats record; the advice for a map below eps names no eps at rounding level.
#include <gtest/gtest.h>

#include <string>

#include "multilevel.hpp"
#include "pipeline.hpp"
#include "shapes.hpp"

namespace sm {
namespace {

// A star-shaped bumpy sphere (642 V): laplace unfolds at once, tutte is valid, the multilevel
// start refines it from a quarter of its size.
TriMesh bumpy() { return shapes::bumpy_sphere(3, 0.3, 7); }

Points target_of(const TriMesh& m) { return central_projection(m, surface_centroid(m)); }

// A back-end that cannot leave its first `stuck` starts: it fails at step 0 there (as newton's
// line search did), returning the start as its final point; afterwards it is newton.
class StuckBackend : public Backend {
 public:
  explicit StuckBackend(int stuck, bool improve_then_fail = false)
      : stuck_(stuck), improve_then_fail_(improve_then_fail), inner_(create_backend("newton")) {}
  BackendInfo info() const override {
    BackendInfo i = inner_->info();
    i.name = "stuck";
    return i;
  }
  std::string validate(const SolverOptions& options) const override { return inner_->validate(options); }
  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    ++calls;
    if (stuck_-- > 0) {
      SolverSummary s;
      s.backend = "stuck";
      s.status = SolveStatus::Failed;
      s.native_status = "stuck_line_search_failed";
      s.message = "the line search failed at the start";
      s.initial_objective = s.solver_objective = problem.objective(start.data());
      finalize_end_state(problem, start, start.data(), nullptr, options, s);
      return s;
    }
    if (improve_then_fail_) {  // a few good steps, then a failure: the start was left
      SolverOptions few = options;
      few.max_iterations = 3;
      SolverSummary s = inner_->solve(problem, start, few);
      s.status = SolveStatus::Failed;
      s.native_status = "failed_after_steps";
      return s;
    }
    return inner_->solve(problem, start, options);
  }
  int calls = 0;

 private:
  int stuck_;
  bool improve_then_fail_;
  std::unique_ptr<Backend> inner_;
};

TEST(AutoStarts, OffersTheStartsInTheAutoOrderAndRecordsWhyEachWasLeft) {
  const TriMesh m = bumpy();
  const Points target = target_of(m);
  AutoStarts chain(m, target, InitOptions{}, kDefaultEpsFraction);
  ASSERT_TRUE(chain.next());
  EXPECT_EQ(chain.current().method, InitMethod::Laplace);
  EXPECT_TRUE(chain.current().success);
  chain.leave("newton could not leave the laplace start (test)");
  ASSERT_TRUE(chain.next());
  EXPECT_EQ(chain.current().method, InitMethod::Tutte);
  chain.leave("newton could not leave the tutte start (test)");
  ASSERT_TRUE(chain.next());  // a small mesh: refined from a quarter of its size, not its auto start again
  EXPECT_EQ(chain.current().method, InitMethod::Multilevel) << chain.result().message;
  EXPECT_TRUE(certify_sphere_map(m.F, chain.current().X).valid);
  chain.leave("newton could not leave the multilevel start (test)");
  EXPECT_FALSE(chain.next());

  const InitResult r = chain.result();
  EXPECT_EQ(r.method, InitMethod::Multilevel);  // the last offered
  ASSERT_EQ(r.attempts.size(), 3u);
  EXPECT_EQ(r.attempts[0].left_because, "newton could not leave the laplace start (test)");
  EXPECT_EQ(r.attempts[1].left_because, "newton could not leave the tutte start (test)");
  EXPECT_EQ(r.attempts[2].left_because, "newton could not leave the multilevel start (test)");
  for (const auto& a : r.attempts) EXPECT_EQ(a.X.rows(), 0);  // maps are not kept twice
  EXPECT_NE(r.message.find("tutte used instead"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("so the multilevel start was used"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("no start is left in the auto order"), std::string::npos) << r.message;
}

TEST(AutoStarts, ComputeStartStillStopsAtTheFirstUsableStart) {
  const TriMesh m = bumpy();
  const InitResult r = compute_start(m, target_of(m), InitMethod::Auto, InitOptions{}, kDefaultEpsFraction);
  EXPECT_EQ(r.method, InitMethod::Laplace);
  EXPECT_TRUE(r.success);
  ASSERT_EQ(r.attempts.size(), 1u);
  EXPECT_TRUE(r.attempts[0].left_because.empty());
  EXPECT_EQ(r.X.rows(), m.num_vertices());
}

TEST(StuckAtStart, FailuresBeforeAValidImprovingIterate) {
  SolverSummary s;
  s.status = SolveStatus::Failed;
  s.native_status = "newton_line_search_failed";
  s.iterations = 0;
  s.end_state = EndState::FinalIterate;
  EXPECT_NE(stuck_at_start(s).find("after 0 steps"), std::string::npos);
  s.iterations = 4;
  s.end_state = EndState::Start;
  EXPECT_NE(stuck_at_start(s), "");
  s.end_state = EndState::BestValidIterate;
  s.initial_objective = 2, s.final_objective = 2;
  EXPECT_NE(stuck_at_start(s).find("none below the start"), std::string::npos);
  s.final_objective = 1;  // left the start, then failed: kept
  EXPECT_EQ(stuck_at_start(s), "");
  s.iterations = 0;  // limits and successes are never a reason to change the start
  for (SolveStatus st : {SolveStatus::Converged, SolveStatus::Acceptable, SolveStatus::IterationLimit,
                         SolveStatus::TimeLimit, SolveStatus::NotRun}) {
    s.status = st;
    EXPECT_EQ(stuck_at_start(s), "") << to_string(st);
  }
  s.status = SolveStatus::Infeasible;
  EXPECT_NE(stuck_at_start(s), "");
}

ParamRequest auto_request() {
  ParamRequest req;
  req.init = InitMethod::Auto;
  req.solver = "stuck";
  req.solver_options.max_iterations = 200;
  return req;
}

// Issue 17: before this, auto kept the start the back-end could not leave (exit 3, a map below eps).
TEST(AutoStarts, RunParamMovesOnWhenTheBackEndCannotLeaveTheStart) {
  const TriMesh m = bumpy();
  StuckBackend stuck(1);
  const ParamRun run = run_param(m, auto_request(), stuck);
  EXPECT_EQ(stuck.calls, 2);
  EXPECT_EQ(run.init.method, InitMethod::Tutte) << run.init.message;
  ASSERT_EQ(run.left_starts.size(), 1u);
  EXPECT_EQ(run.left_starts[0].method, InitMethod::Laplace);
  EXPECT_EQ(run.left_starts[0].solve.native_status, "stuck_line_search_failed");
  EXPECT_TRUE(run.valid);
  EXPECT_TRUE(run.succeeded()) << run.solve.message;
  EXPECT_GT(run.solve.iterations, 0);
  EXPECT_NE(run.init.message.find("stuck could not leave the laplace start (failed, stuck_line_search_failed after 0 steps)"),
            std::string::npos)
      << run.init.message;

  // The stats record: which starts were tried, why each was left, the solve from the left one.
  LoadedMesh lm;
  lm.mesh = m;
  lm.topology = analyse_topology(m);
  ParamRequest req = auto_request();
  const nlohmann::json j = param_stats(lm, "bumpy", req, run, 0);
  EXPECT_EQ(j["init"], "tutte");
  EXPECT_EQ(j["starts_tried"], nlohmann::json({"laplace", "tutte"}));
  ASSERT_EQ(j["init_attempts"].size(), 2u);
  EXPECT_EQ(j["init_attempts"][0]["method"], "laplace");
  EXPECT_FALSE(j["init_attempts"][0]["used"].get<bool>());
  EXPECT_NE(j["init_attempts"][0]["left_because"].get<std::string>().find("could not leave"), std::string::npos);
  EXPECT_EQ(j["init_attempts"][0]["solve"]["solver_status"], "stuck_line_search_failed");
  EXPECT_EQ(j["init_attempts"][0]["solve"]["iterations"], 0);
  EXPECT_TRUE(j["init_attempts"][1]["used"].get<bool>());
  EXPECT_EQ(j["init_attempts"][1]["left_because"], "");
  EXPECT_FALSE(j["init_attempts"][1].contains("solve"));
  EXPECT_TRUE(j["succeeded"].get<bool>());
  // the time of the abandoned solve is counted
  EXPECT_GE(run.time_solve_s, run.left_starts[0].solve.time_s);
}

TEST(AutoStarts, RunParamGoesOnToTheMultilevelStart) {
  const TriMesh m = bumpy();
  StuckBackend stuck(2);
  const ParamRun run = run_param(m, auto_request(), stuck);
  EXPECT_EQ(run.init.method, InitMethod::Multilevel) << run.init.message;
  ASSERT_EQ(run.left_starts.size(), 2u);
  EXPECT_EQ(run.left_starts[1].method, InitMethod::Tutte);
  EXPECT_TRUE(run.succeeded()) << run.solve.message;
}

TEST(AutoStarts, WhenEveryStartIsLeftTheLastSolveIsKeptAndTheAdviceNamesNoTinyEps) {
  const TriMesh m = bumpy();
  StuckBackend stuck(3);
  const ParamRun run = run_param(m, auto_request(), stuck);
  EXPECT_EQ(stuck.calls, 3);
  EXPECT_EQ(run.init.method, InitMethod::Multilevel);
  EXPECT_EQ(run.left_starts.size(), 2u);  // the third is run.solve itself
  EXPECT_EQ(run.solve.native_status, "stuck_line_search_failed");
  EXPECT_TRUE(run.valid);  // the start, certified, written with exit 3 by the command line
  EXPECT_FALSE(run.succeeded());
  EXPECT_NE(run.init.message.find("no start is left in the auto order"), std::string::npos) << run.init.message;
  const std::string advice = below_eps_advice(run, m, kDefaultEpsFraction, InitMethod::Auto, "stuck");
  EXPECT_EQ(advice.find("e.g. --eps"), std::string::npos) << advice;
  EXPECT_NE(advice.find("a smaller --eps is not the remedy"), std::string::npos) << advice;
  EXPECT_NE(advice.find("could not move from the multilevel start (nor from the laplace start or the tutte start)"),
            std::string::npos)
      << advice;
  EXPECT_NE(advice.find("--solver ipopt"), std::string::npos) << advice;
  std::cout << "advice: " << advice << "\n";
}

TEST(AutoStarts, OnlyAutoMovesOnAndOnlyFromAStartThatWasNotLeft) {
  const TriMesh m = bumpy();
  {  // a start the user chose is kept: exit 3 with the start, as before
    StuckBackend stuck(1);
    ParamRequest req = auto_request();
    req.init = InitMethod::Tutte;
    const ParamRun run = run_param(m, req, stuck);
    EXPECT_EQ(stuck.calls, 1);
    EXPECT_TRUE(run.left_starts.empty());
    EXPECT_EQ(run.init.method, InitMethod::Tutte);
    EXPECT_EQ(run.solve.status, SolveStatus::Failed);
  }
  {  // a failure after steps that improved on the start is the solve's outcome, not the start's
    StuckBackend failing(0, true);
    const ParamRun run = run_param(m, auto_request(), failing);
    EXPECT_EQ(failing.calls, 1);
    EXPECT_TRUE(run.left_starts.empty());
    EXPECT_EQ(run.init.method, InitMethod::Laplace);
    EXPECT_EQ(run.solve.native_status, "failed_after_steps");
  }
}

}  // namespace
}  // namespace sm
