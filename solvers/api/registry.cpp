// The back-end registry: every back-end compiled into this build, by name.
#include <chrono>

#include "backend_options.hpp"
#include "solver.hpp"
#include "timing.hpp"
#ifdef SM_HAVE_IPOPT
#include "ipopt_backend.hpp"
#endif
#ifdef SM_HAVE_NEWTON
#include "newton_backend.hpp"
#endif
#ifdef SM_HAVE_NLOPT
#include "nlopt_backend.hpp"
#endif
#ifdef SM_HAVE_CERES
#include "ceres_backend.hpp"
#endif

namespace sm {
namespace {

// "none": returns the start (normalised and certified) unchanged.
class NoneBackend : public Backend {
 public:
  BackendInfo info() const override {
    return {"none", "no optimization: the initial map is the result", false, false, false, true, false, false, true};
  }
  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    const auto t0 = std::chrono::steady_clock::now();
    BackendOptionReader("none", options.backend_options).finish();  // it takes no options
    SolverSummary s;
    s.backend = "none";
    s.status = SolveStatus::NotRun;
    s.native_status = "none";
    s.message = "no optimization requested";
    s.initial_objective = problem.objective(start.data());
    s.solver_objective = s.initial_objective;
    finalize_end_state(problem, start, nullptr, nullptr, options, s);
    s.time_s = seconds_since(t0);
    return s;
  }
};

// Refuses a problem with rows the back-end does not state (it would solve another problem and
// call the result converged).
class CapabilityGuard : public Backend {
 public:
  explicit CapabilityGuard(std::unique_ptr<Backend> inner) : inner_(std::move(inner)), info_(inner_->info()) {}
  BackendInfo info() const override { return info_; }
  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    const bool edges_ok = !problem.has_edge_constraints() || info_.edge_constraints;
    const bool objective_ok = problem.objective_kind() == ObjectiveKind::Paper || info_.distortion_objective;
    if (edges_ok && objective_ok) return inner_->solve(problem, start, options);
    SolverSummary s;
    s.backend = info_.name;
    s.status = SolveStatus::Failed;
    s.native_status = "unsupported_problem";
    s.message = !edges_ok ? info_.name + " does not state edge constraints (eq. 13); use a back-end that does (ipopt)"
                          : info_.name + " does not solve the distortion objective; use a back-end that does "
                                         "(newton, ipopt)";
    s.initial_objective = s.solver_objective = problem.objective(start.data());
    finalize_end_state(problem, start, nullptr, nullptr, options, s);
    return s;
  }

 private:
  std::unique_ptr<Backend> inner_;
  BackendInfo info_;
};

std::unique_ptr<Backend> create_unguarded(const std::string& name) {
  if (name == "none") return std::make_unique<NoneBackend>();
#ifdef SM_HAVE_IPOPT
  if (name == "ipopt") return make_ipopt_backend();
#endif
#ifdef SM_HAVE_NEWTON
  if (name == "newton") return make_newton_backend();
#endif
#ifdef SM_HAVE_NLOPT
  if (name == "nlopt") return make_nlopt_backend();
#endif
#ifdef SM_HAVE_CERES
  if (name == "ceres") return make_ceres_backend();
#endif
  return nullptr;
}

}  // namespace

std::vector<BackendInfo> available_backends() {
  std::vector<BackendInfo> out;
  out.push_back(NoneBackend().info());
#ifdef SM_HAVE_IPOPT
  out.push_back(ipopt_backend_info());
#endif
#ifdef SM_HAVE_NEWTON
  out.push_back(newton_backend_info());
#endif
#ifdef SM_HAVE_NLOPT
  out.push_back(nlopt_backend_info());
#endif
#ifdef SM_HAVE_CERES
  out.push_back(ceres_backend_info());
#endif
  return out;
}

std::unique_ptr<Backend> create_backend(const std::string& name) {
  auto backend = create_unguarded(name);
  if (!backend) return nullptr;
  return std::make_unique<CapabilityGuard>(std::move(backend));
}

}  // namespace sm
