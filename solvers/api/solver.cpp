#include "solver.hpp"

#include <cmath>
#include <sstream>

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
    case SolveStatus::Stopped: return "stopped";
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

const char* to_string(SolveLimit l) {
  switch (l) {
    case SolveLimit::None: return "none";
    case SolveLimit::Iterations: return "iterations";
    case SolveLimit::Evaluations: return "evaluations";
    case SolveLimit::Time: return "time";
  }
  return "unknown";
}

std::string SolverSummary::brief_report() const {
  std::ostringstream s;
  s.precision(6);
  s << backend << ": " << to_string(status) << " (" << native_status << "), " << iterations << " it, " << time_s
    << " s, objective " << initial_objective << " -> " << final_objective << ", " << to_string(end_state);
  if (limit != SolveLimit::None) {
    s << ", " << to_string(limit) << " limit ";
    if (!limit_option.empty()) s << limit_option << "=";
    s << limit_value;
  }
  if (status == SolveStatus::Stopped) s << ", stopped by the caller";
  return s.str();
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

void check_backend_options(const Backend& backend, const SolverOptions& options) {
  const std::string why = backend.validate(options);
  if (!why.empty()) throw std::invalid_argument(why);
}

}  // namespace sm
