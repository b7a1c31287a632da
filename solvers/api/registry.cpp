// The back-end registry: every back-end compiled into this build, by name.
#include <chrono>

#include "backend_options.hpp"
#include "solver.hpp"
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
    return {"none", "no optimization: the initial map is the result", false, false, false, true};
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
    s.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
  }
};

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

}  // namespace sm
