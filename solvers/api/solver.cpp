#include "solver.hpp"

#include <cmath>

#include "shapes.hpp"

namespace sm {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::Converged: return "converged";
    case SolveStatus::Acceptable: return "acceptable";
    case SolveStatus::IterationLimit: return "iteration_limit";
    case SolveStatus::TimeLimit: return "time_limit";
    case SolveStatus::Infeasible: return "infeasible";
    case SolveStatus::Failed: return "failed";
    case SolveStatus::InvalidStart: return "invalid_start";
    case SolveStatus::NotRun: return "not_run";
  }
  return "unknown";
}

const char* to_string(EndState s) {
  switch (s) {
    case EndState::FinalIterate: return "final_iterate";
    case EndState::BestValidIterate: return "best_valid_iterate";
    case EndState::Start: return "start";
    case EndState::Invalid: return "invalid";
  }
  return "unknown";
}

Points normalized_rows(const Points& X) {
  Points Y = X;
  for (Eigen::Index i = 0; i < Y.rows(); ++i) {
    const double len = Y.row(i).norm();
    if (len > 0 && std::isfinite(len)) Y.row(i) /= len;
  }
  return Y;
}

void ValidIterateTracker::offer(const double* x) {
  const int n = problem_.num_vertices();
  scratch_.resize(n, 3);
  double* y = scratch_.data();
  for (int i = 0; i < 3 * n; i += 3) {
    const double len = std::sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2]);
    if (!(len > 0) || !std::isfinite(len)) return;
    y[i] = x[i] / len, y[i + 1] = x[i + 1] / len, y[i + 2] = x[i + 2] / len;
  }
  const double f = problem_.objective(y);
  if (has_ && f >= best_f_) return;
  const Faces& F = problem_.faces();
  for (Eigen::Index k = 0; k < F.rows(); ++k)
    if (!(det3(y + 3 * F(k, 0), y + 3 * F(k, 1), y + 3 * F(k, 2)) > 0)) return;
  best_.swap(scratch_);
  best_f_ = f;
  has_ = true;
}

void finalize_end_state(const SphereProblem& problem, const Points& start, const double* final_x,
                        const ValidIterateTracker* tracker, const SolverOptions& options, SolverSummary& summary) {
  const int n = problem.num_vertices();
  auto accept = [&](Points X, EndState how) {
    Certificate c = certify_sphere_map(problem.faces(), X, options.certificate);
    if (!c.valid) return false;
    summary.final_objective = problem.objective(X.data());
    summary.certificate = c;
    summary.X = std::move(X);
    summary.end_state = how;
    return true;
  };
  if (final_x) {
    Points X(n, 3);
    std::copy(final_x, final_x + 3 * n, X.data());
    if (accept(normalized_rows(X), EndState::FinalIterate)) return;
  }
  if (tracker && tracker->has_point() && accept(tracker->point(), EndState::BestValidIterate)) return;
  if (accept(normalized_rows(start), EndState::Start)) return;
  summary.X = normalized_rows(start);
  summary.certificate = certify_sphere_map(problem.faces(), summary.X, options.certificate);
  summary.final_objective = problem.objective(summary.X.data());
  summary.end_state = EndState::Invalid;
}

void check_backend_options(Backend& backend, const SolverOptions& options) {
  if (options.backend_options.empty()) return;
  const TriMesh octa = shapes::octahedron();
  SphereProblem tiny(octa.F, octa.V, kDefaultEpsFraction);
  SolverOptions probe = options;
  probe.max_iterations = 1;
  probe.time_limit_s = 0;
  probe.progress = nullptr;
  probe.keep_trace = false;
  backend.solve(tiny, octa.V, probe);  // throws std::invalid_argument for a refused option
}

}  // namespace sm
