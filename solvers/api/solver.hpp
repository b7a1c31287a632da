#pragma once
// The back-end interface (after Ceres' Solve(options, problem, summary)): every back-end solves
// the one SphereProblem from a start map, takes the same SolverOptions and returns the same
// SolverSummary. Its end state always goes through the same certificate (finalize_end_state):
// a back-end never returns an uncertified map as its result.
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "certificate.hpp"
#include "problem.hpp"

namespace sm {

/// Normalised outcome of a solve, comparable across back-ends.
enum class SolveStatus {
  Converged,        ///< stopping rule of the back-end met at its requested tolerance
  Acceptable,       ///< met a looser "acceptable" tolerance
  IterationLimit,   ///< stopped at max_iterations
  TimeLimit,        ///< stopped at time_limit_s
  Infeasible,       ///< back-end reports the constraints cannot be met
  Failed,           ///< numerical or internal failure
  InvalidStart,     ///< refused: the start map is not certified valid
  NotRun            ///< no optimization requested (solver "none")
};
const char* to_string(SolveStatus s);

/// How the returned map was obtained from the back-end's last state.
enum class EndState {
  FinalIterate,      ///< the back-end's final point, rows normalised to |v| = 1, certified
  BestValidIterate,  ///< the final point was not valid; the best (lowest objective) valid point seen
  Start,             ///< nothing better was valid: the start map is returned
  Invalid            ///< not even the start is valid (result must not be used)
};
const char* to_string(EndState s);

struct IterationRecord {
  int iteration = 0;
  double objective = 0;
  double constraint_violation = 0;  ///< max-norm, in the problem's (scaled) units
  double mu = 0;                    ///< barrier parameter where the back-end has one, else 0
  double time_s = 0;                ///< since the start of the solve
};

struct SolverOptions {
  int max_iterations = 3000;
  double tolerance = 1e-6;          ///< the paper's convergence tolerance
  double time_limit_s = 0;          ///< 0: none
  /// Back-end specific options, passed through verbatim (e.g. Ipopt's "mu_strategy"="adaptive").
  std::vector<std::pair<std::string, std::string>> backend_options;
  /// Called once per iteration (from the solving thread). May be empty.
  std::function<void(const IterationRecord&)> progress;
  bool keep_trace = true;           ///< record every iteration in SolverSummary::trace
  CertificateOptions certificate;   ///< tolerances of the end-state certificate
};

struct SolverSummary {
  std::string backend;
  SolveStatus status = SolveStatus::NotRun;
  std::string native_status;        ///< the back-end's own status code name
  std::string message;
  int iterations = 0;
  int objective_evaluations = 0, constraint_evaluations = 0, jacobian_evaluations = 0, hessian_evaluations = 0;
  double time_s = 0;
  double initial_objective = 0;
  double final_objective = 0;       ///< objective of the returned (normalised) map
  double solver_objective = 0;      ///< the back-end's own final objective value
  double final_constraint_violation = 0;
  EndState end_state = EndState::Invalid;
  Certificate certificate;          ///< certificate of the returned map
  std::vector<IterationRecord> trace;
  std::vector<std::pair<std::string, std::string>> options_used;  ///< every option as set
  Points X;                         ///< the returned map (#V x 3)
};

struct BackendInfo {
  std::string name;
  std::string description;
  bool exact_hessian = false;
  bool sparse = false;
  bool handles_equalities = false;     ///< sphere constraints as constraints (vs. a manifold)
  bool feasible_iterates = false;      ///< every iterate is a valid map
  bool edge_constraints = false;       ///< states SphereProblem's edge rows (eq. 13); others refuse such a problem
  /// Can start from a map that violates the orientation rows (a folded map): Ipopt's slacks start
  /// interior whatever the rows' values. sm::run_param passes such a start only with
  /// ParamRequest::allow_invalid_start (`--allow-invalid-start`) and refuses the request for a
  /// back-end without it; the end is certified as always.
  bool accepts_invalid_start = false;
  /// Solves the distortion objective (SphereProblem::objective_kind() == Distortion: the face
  /// energies' Hessians as well as eq. 8's); others refuse such a problem.
  bool distortion_objective = false;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual BackendInfo info() const = 0;
  /// Solves problem from start (#V x 3). Never throws for numerical trouble: reports it in the
  /// summary. Throws std::invalid_argument for an unknown backend option.
  virtual SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) = 0;
};

/// Throws std::invalid_argument when options.backend_options would be refused by backend's solve
/// (unknown key, bad value), without the cost of the real problem: the back-end is run for one
/// iteration on a tiny problem (an octahedron and its own projection). For checking a request
/// before expensive work (initial maps, output directories).
void check_backend_options(Backend& backend, const SolverOptions& options);

/// Back-ends compiled into this build.
std::vector<BackendInfo> available_backends();
/// Creates a back-end by name ("none", "ipopt", ...); nullptr when not compiled in.
std::unique_ptr<Backend> create_backend(const std::string& name);

/// Keeps the best valid point seen during a solve (rows normalised; all dets > 0 in floating
/// point; the exact certificate is applied at the end). Back-ends feed it every point they evaluate.
class ValidIterateTracker {
 public:
  explicit ValidIterateTracker(const SphereProblem& problem) : problem_(problem) {}
  void offer(const double* x);
  bool has_point() const { return has_; }
  const Points& point() const { return best_; }
  double objective() const { return best_f_; }

 private:
  const SphereProblem& problem_;
  Points scratch_, best_;
  bool has_ = false;
  double best_f_ = 0;
};

/// Common end-state rule of every back-end: normalise the final point and certify it; if it is
/// not valid try the tracker's best valid point, then the start. Fills summary.X, end_state,
/// certificate, final_objective.
void finalize_end_state(const SphereProblem& problem, const Points& start, const double* final_x,
                        const ValidIterateTracker* tracker, const SolverOptions& options, SolverSummary& summary);

/// Rows of X scaled to unit length.
Points normalized_rows(const Points& X);

}  // namespace sm
