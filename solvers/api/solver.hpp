#pragma once
// The back-end interface (after Ceres' Solve(options, problem, summary)): every back-end solves
// the one SphereProblem from a start map, takes the same SolverOptions and returns the same
// SolverSummary. Its end state always goes through the same certificate (finalize_end_state):
// a back-end never returns an uncertified map as its result.
#include <functional>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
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
  NotRun,           ///< no optimization requested (solver "none")
  Stopped           ///< stopped by the caller (SolverOptions::progress returned ProgressAction::Stop)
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

/// The budget that ended a solve (SolverSummary::limit): None when no budget did (converged,
/// failed, stopped by the caller).
enum class SolveLimit {
  None,
  Iterations,   ///< SolverOptions::max_iterations (or the back-end option that replaces it)
  Evaluations,  ///< the back-end's evaluation budget (e.g. nlopt's max_evaluations)
  Time          ///< SolverOptions::time_limit_s (or the back-end option that replaces it)
};
const char* to_string(SolveLimit l);

/// What the progress callback tells the back-end after an iteration.
enum class ProgressAction { Continue, Stop };

struct IterationRecord {
  int iteration = 0;
  double objective = 0;
  double constraint_violation = 0;  ///< max-norm, in the problem's (scaled) units
  double mu = 0;                    ///< barrier parameter where the back-end has one, else 0
  double time_s = 0;                ///< since the start of the solve
};

/// The progress callback of SolverOptions: called once per iteration from the solving thread. It
/// returns ProgressAction::Stop to end the solve early; a callable that returns nothing means
/// Continue. Every back-end honours Stop at its next iteration boundary (Ipopt's
/// intermediate_callback returning false, NLopt's forced stop, Ceres' IterationCallback, newton's
/// loop): the solve ends with status Stopped through finalize_end_state like any other (the last
/// iterate when it is certified valid, else the best valid one evaluated, else the start).
class ProgressCallback {
 public:
  ProgressCallback() = default;
  ProgressCallback(std::nullptr_t) {}
  template <class F, class R = std::invoke_result_t<F&, const IterationRecord&>,
            class = std::enable_if_t<std::is_void_v<R> || std::is_same_v<R, ProgressAction>>>
  ProgressCallback(F f) {  // NOLINT: implicit, so that plain lambdas are callbacks
    if constexpr (std::is_void_v<R>)
      fn_ = [f = std::move(f)](const IterationRecord& r) mutable {
        f(r);
        return ProgressAction::Continue;
      };
    else
      fn_ = std::move(f);
  }
  explicit operator bool() const { return static_cast<bool>(fn_); }
  ProgressAction operator()(const IterationRecord& r) const { return fn_ ? fn_(r) : ProgressAction::Continue; }

 private:
  std::function<ProgressAction(const IterationRecord&)> fn_;
};

struct SolverOptions {
  /// Iteration budget in outer iterations for every back-end, never function evaluations: an Ipopt
  /// iteration, a Newton step, a Ceres trust-region step, a barrier round of nlopt (an L-BFGS
  /// minimisation at fixed mu; its exact formulations: an evaluation). Evaluation budgets are the
  /// back-ends' own, scaled to the problem (nlopt's max_evaluations).
  int max_iterations = 3000;
  double tolerance = 1e-6;          ///< the paper's convergence tolerance
  double time_limit_s = 0;          ///< 0: none
  /// Back-end specific options, passed through verbatim (e.g. Ipopt's "mu_strategy"="adaptive").
  std::vector<std::pair<std::string, std::string>> backend_options;
  /// Called once per iteration (from the solving thread); may be empty; may stop the solve.
  ProgressCallback progress;
  bool keep_trace = true;           ///< record every iteration in SolverSummary::trace
  CertificateOptions certificate;   ///< tolerances of the end-state certificate
};

/// Typed figures of one phase of a solve (newton's factorizations or line search, a barrier round
/// of nlopt or ceres): how often it ran, the time in it where measured, and further named numbers.
struct SolvePhase {
  std::string name;
  long count = 0;      ///< times the phase ran (factorizations, rounds, steps)
  double time_s = -1;  ///< wall time in it; -1: not measured
  std::vector<std::pair<std::string, double>> figures;  ///< further named numbers, in a fixed order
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
  /// The budget that ended the solve, its value in effect and the option that set it: empty for
  /// SolverOptions' own (max_iterations, time_limit_s), else the back-end option's key (Ipopt's
  /// "max_iter", nlopt's "max_evaluations").
  SolveLimit limit = SolveLimit::None;
  double limit_value = 0;
  std::string limit_option;
  std::vector<SolvePhase> phases;   ///< typed per-phase figures (empty where a back-end has none)
  std::string backend_version;      ///< BackendInfo::version of the back-end that solved

  /// One line (after Ceres' Summary::BriefReport): back-end, status (native), iterations, time,
  /// objective start -> end, end state, and the limit that ended the solve if one did.
  std::string brief_report() const;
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
  /// Version of the library behind the back-end (Ipopt's IPOPT_VERSION, nlopt_version, Ceres'
  /// CERES_VERSION_STRING; the project's for the native ones).
  std::string version{};
  /// The formulations selectable by the back-end option "algorithm", the default first; empty when
  /// the back-end has no such option. The conformance suite holds every one to the contract.
  std::vector<std::string> algorithms{};
  /// Solves the distortion objective (SphereProblem::objective_kind() == Distortion: the face
  /// energies' Hessians as well as eq. 8's); others refuse such a problem.
  bool distortion_objective = false;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual BackendInfo info() const = 0;
  /// The refusal solve would give for options, without a problem and without solving (after Ceres'
  /// Solver::Options::IsValid): "" when they are accepted, else the message naming the back-end,
  /// the key and what it takes (unknown key, key given twice, bad value, out of range, a
  /// combination the library refuses). For checking a request before expensive work.
  virtual std::string validate(const SolverOptions& options) const = 0;
  /// Solves problem from start (#V x 3). Never throws for numerical trouble: reports it in the
  /// summary. Throws std::invalid_argument (validate's message) for options validate refuses.
  virtual SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) = 0;
};

/// Throws std::invalid_argument with backend.validate(options)'s message when it is not empty.
void check_backend_options(const Backend& backend, const SolverOptions& options);

/// validate() of a back-end whose options are read by a function that throws
/// std::invalid_argument: its message, or "" when it does not throw.
template <class F>
std::string refusal_of(F&& read_options) {
  try {
    read_options();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// Back-ends compiled into this build ("none" first, then in the order solvers/CMakeLists.txt adds
/// them with sm_add_backend).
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
