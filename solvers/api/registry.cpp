// The back-end registry: "none" and every back-end that sm_add_backend (solvers/CMakeLists.txt)
// compiled into this build, by name (the generated registered_backends.cpp lists them).
#include <chrono>

#include "backend_options.hpp"
#include "registered_backends.hpp"
#include "solver.hpp"
#include "timing.hpp"

namespace sm {
namespace {

// "none": returns the start (normalised and certified) unchanged.
class NoneBackend : public Backend {
 public:
  BackendInfo info() const override {
    BackendInfo i{"none", "no optimization: the initial map is the result", false, false, false, true};
    i.version = SM_PROJECT_VERSION;
    i.distortion_objective = true;  // nothing to solve: the start is the result whatever the objective
    return i;
  }
  std::string validate(const SolverOptions& options) const override {
    return refusal_of([&] { BackendOptionReader("none", options.backend_options).finish(); });  // it takes no options
  }
  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    const auto t0 = std::chrono::steady_clock::now();
    check_backend_options(*this, options);
    SolverSummary s;
    s.backend = "none";
    s.status = SolveStatus::NotRun;
    s.native_status = "none";
    s.message = "no optimization requested";
    s.backend_version = SM_PROJECT_VERSION;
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
  std::string validate(const SolverOptions& options) const override { return inner_->validate(options); }
  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    const bool edges_ok = !problem.has_edge_constraints() || info_.edge_constraints;
    const bool objective_ok = problem.objective_kind() == ObjectiveKind::Paper || info_.distortion_objective;
    if (edges_ok && objective_ok) {
      SolverSummary s = inner_->solve(problem, start, options);
      if (s.backend_version.empty()) s.backend_version = info_.version;
      return s;
    }
    SolverSummary s;
    s.backend = info_.name;
    s.status = SolveStatus::Failed;
    s.native_status = "unsupported_problem";
    s.backend_version = info_.version;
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
  for (const RegisteredBackend& b : registered_backends())
    if (b.name == name) return b.make();
  return nullptr;
}

}  // namespace

std::vector<BackendInfo> available_backends() {
  std::vector<BackendInfo> out;
  out.push_back(NoneBackend().info());
  for (const RegisteredBackend& b : registered_backends()) out.push_back(b.info());
  return out;
}

std::unique_ptr<Backend> create_backend(const std::string& name) {
  auto backend = create_unguarded(name);
  if (!backend) return nullptr;
  return std::make_unique<CapabilityGuard>(std::move(backend));
}

}  // namespace sm
