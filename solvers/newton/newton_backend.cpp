// Native back-end "newton": a primal-dual log-barrier Newton method on the product of unit spheres
// for the one SphereProblem (eq. 8-10). Every iterate is strictly feasible, so every iterate is a
// valid map; the end state still goes through finalize_end_state (exact certificate), and every
// iterate is offered to the ValidIterateTracker.
//
// Method, in parts (each operates on the one NewtonState, newton_state.hpp):
//  - the barrier model Phi_mu = f - mu sum_f log(s det_f - eps_w) in tangent coordinates, with
//    normalisation as retraction, and its Riemannian derivatives: newton_barrier.hpp;
//  - the Newton direction, H p = -grad Phi_mu with H by phase (PSD-projected face blocks at the
//    first mu level, then the primal-dual Hessian with inertia correction): newton_step.hpp;
//  - the linear solve (sparse LDL^T or CHOLMOD, inertia correction, the reduced strong-set solve
//    with preconditioned conjugate gradients): newton_linear.hpp;
//  - the line search that never leaves the feasible set (exact step bound from the det cubics,
//    Armijo backtracking): newton_line_search.hpp;
//  - the barrier schedule (mu_0, centring, decreases of mu, the working bound eps_w of a start
//    below eps, the multipliers) and the stopping rule (duality gap m mu <= tolerance (1 + |f|) at
//    a centred point with the KKT residual below kkt_tol x tolerance): newton_schedule.hpp;
//  - the options, each default once: newton_options.hpp.
// The loop below: compute the direction, test centring, search the line, accept, let the schedule
// stop or move mu. Besides the schedule's ends: IterationLimit at max_iterations Newton steps,
// TimeLimit at time_limit_s (checked after every step), Stopped when the progress callback says so;
// Failed when no descent direction can be computed or the line search fails 5 times in a row.
// The measurements behind the method and its defaults: solvers/newton/README.md.
//
// SM_NEWTON_DEBUG in the environment prints one line per Newton step on stderr; with
// SM_NEWTON_INERTIA as well, every exact step also factorizes the uncorrected matrix and prints its
// number of negative pivots (= negative eigenvalues), a diagnostic that costs one more
// factorization per step.
#include "newton_backend.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "backend_options.hpp"
#include "newton_barrier.hpp"
#include "newton_line_search.hpp"
#include "newton_linear.hpp"
#include "newton_options.hpp"
#include "newton_schedule.hpp"
#include "newton_state.hpp"
#include "newton_step.hpp"
#include "timing.hpp"

namespace sm {
namespace {

using Clock = std::chrono::steady_clock;
using newton::NewtonState;

std::string fmt(double v) { return BackendOptionReader::format(v); }

// Restores the OpenMP thread count on exit.
struct ThreadScope {
  explicit ThreadScope(int n) {
#ifdef _OPENMP
    old_ = omp_get_max_threads();
    if (n > 0) omp_set_num_threads(n);
#else
    (void)n;
#endif
  }
  ~ThreadScope() {
#ifdef _OPENMP
    omp_set_num_threads(old_);
#endif
  }
  int old_ = 1;
};

// The clock of a solve, its trace (keep_trace) and the progress callback.
class Recorder {
 public:
  Recorder(const SolverOptions& options, SolverSummary& sum) : t0_(Clock::now()), options_(options), sum_(sum) {}
  double elapsed() const { return seconds_since(t0_); }
  // One trace entry for the current iterate; a Stop from the callback sets s.caller_stop.
  void operator()(NewtonState& s, double eps) {
    IterationRecord r;
    r.iteration = s.iterations;
    r.objective = s.f;
    r.constraint_violation = std::max(0.0, eps - s.min_sdet);
    r.mu = s.mu;
    r.time_s = elapsed();
    if (options_.keep_trace) sum_.trace.push_back(r);
    if (options_.progress && options_.progress(r) == ProgressAction::Stop) s.caller_stop = true;
  }

 private:
  Clock::time_point t0_;
  const SolverOptions& options_;
  SolverSummary& sum_;
};

// The limits checked before and after every step (the time limit only after): true when the solve
// ends, with s.status and s.native set.
bool limit_reached(NewtonState& s, const SolverOptions& options, const Recorder& clock, bool check_time) {
  if (s.caller_stop) {
    s.native = "newton_stopped_by_caller";
    s.status = SolveStatus::Stopped;
  } else if (s.iterations >= options.max_iterations) {
    s.native = "newton_iteration_limit";
    s.status = SolveStatus::IterationLimit;
  } else if (check_time && options.time_limit_s > 0 && clock.elapsed() > options.time_limit_s) {
    s.native = "newton_time_limit";
    s.status = SolveStatus::TimeLimit;
  } else {
    return false;
  }
  return true;
}

void fail(NewtonState& s, const char* native, const char* why) {
  s.native = native;
  s.why = why;
  s.status = SolveStatus::Failed;
}

// SM_NEWTON_DEBUG: one line per Newton step on stderr.
void print_step(const NewtonState& s, const newton::LineSearchResult& ls) {
  std::fprintf(stderr, "it %d mu %.3e exact %d delta %.2e lam2 %.3e tmax %.3e t %.3e acc %d f %.10f msd %.3e",
               s.iterations, s.mu, (int)s.used_exact, s.used_exact ? s.delta_exact : s.delta_proj, s.lam2, ls.tmax,
               ls.t, (int)ls.accepted, ls.f, ls.min_sdet);
  int nneg = 0;
  double hmin = 1;
  for (int i = 0; i < s.n; ++i) nneg += s.hf[i] < 0, hmin = std::min(hmin, s.hf[i]);
  std::fprintf(stderr, " | hf<0 %d min %.3f |g| %.3e", nneg, hmin, s.g.cwiseAbs().maxCoeff());
  if (ls.blocking >= 0)
    std::fprintf(stderr, " | face %d c %.3e mu/c %.3e cap %.3e", ls.blocking, s.c[ls.blocking], s.mu / s.c[ls.blocking],
                 s.cap[ls.blocking]);
  std::fprintf(stderr, "\n");
}

// The summary's status, counts, typed figures per phase and message (before finalize_end_state).
void summarize(const NewtonState& s, const newton::Options& opt, const std::string& solver_name, double eps,
               bool distortion, const SolverOptions& options, SolverSummary& sum) {
  const newton::Figures& fig = s.fig;
  sum.status = s.status;
  sum.native_status = s.native;
  sum.iterations = s.iterations;
  sum.objective_evaluations = sum.constraint_evaluations = s.value_evaluations;
  sum.hessian_evaluations = sum.jacobian_evaluations = s.derivative_evaluations;
  if (s.status == SolveStatus::IterationLimit)
    sum.limit = SolveLimit::Iterations, sum.limit_value = options.max_iterations;
  if (s.status == SolveStatus::TimeLimit) sum.limit = SolveLimit::Time, sum.limit_value = options.time_limit_s;
  sum.phases = {
      {"barrier", s.outer, -1,
       {{"final_mu", s.mu}, {"gap_bound", s.m * s.mu}, {"kkt_residual", s.kkt_res}, {"kkt_scale", s.kkt_scale},
        {"kkt_extra_steps", double(s.kkt_extra)}, {"stalls", double(s.stalls)},
        {"multiplier_clamps", double(s.z_clamped)}, {"extrapolation_trials", double(fig.extrapolations)}}},
      {"derivatives", sum.hessian_evaluations, fig.t_deriv, {}},
      {"assembly", fig.exact_steps + fig.projected_steps, fig.t_asm,
       {{"exact_hessian_steps", double(fig.exact_steps)}, {"projected_hessian_steps", double(fig.projected_steps)},
        {"capped_face_blocks", double(fig.capped_faces)},
        // distortion objective: exact-phase steps that took the energy's projected face blocks
        // (its exact ones were indefinite)
        {"objective_projected_steps", double(fig.objective_projected_steps)},
        // and those that took its exact blocks with an inertia correction <= energy_correction_max
        {"energy_corrected_steps", double(fig.energy_corrected_steps)}}},
      {"factorization", fig.factorizations, fig.t_fact,
       {{"retries", double(fig.refactor)}, {"corrected_steps", double(fig.corrected_steps)},
        {"largest_delta", fig.max_delta}, {"analyses", double(fig.reduced_analyses)},
        {"analysis_time_s", fig.t_analysis}}},
      {"reduced_solve", fig.reduced_steps, -1,
       {{"mean_strong_vertices", fig.reduced_steps ? double(fig.reduced_vertices) / fig.reduced_steps : 0.0},
        {"largest_threshold", fig.reduced_thr_max}, {"cg_iterations", double(fig.pcg_iterations)},
        {"fallbacks", double(fig.reduced_fallbacks)}}},
      {"line_search", sum.iterations, fig.t_ls, {}},
  };
  std::ostringstream msg;
  msg << s.native << ": " << s.iterations << " Newton steps, linear solver " << solver_name << ", "
      << (opt.dual ? "primal-dual Hessian" : "Hessian " + opt.hessian);
  if (!s.why.empty()) msg << "; " << s.why;
  if (distortion) msg << "; distortion objective";
  if (s.caller_stop) msg << "; stopped by the caller";
  if (s.stalls > 0)
    msg << "; stopped as stalled at the final mu (Phi fell by <= " << fmt(opt.stall_fraction) << " x m mu over "
        << opt.stall_steps << " steps)";
  if (s.kkt_stagnated) msg << "; KKT residual stagnated above kkt_tol x tolerance";
  if (s.stalled_at_final) msg << "; the line search made no progress at the final mu";
  if (s.lowered)
    msg << "; the start had min scaled det " << fmt(s.start_min_sdet) << " <= eps_fraction " << fmt(eps)
        << ", so the working bound started at " << fmt(opt.eps_start_fraction * s.start_min_sdet)
        << (s.eps_w >= eps ? " and was raised back to eps_fraction"
                           : " and could only be raised to " + fmt(s.eps_w) + " (not every det >= eps)");
  sum.message = msg.str();
  sum.solver_objective = s.f;
  sum.final_constraint_violation = std::max(0.0, eps - s.min_sdet);
}

class NewtonBackend : public Backend {
 public:
  NewtonBackend()
      : debug_(std::getenv("SM_NEWTON_DEBUG") != nullptr),
        inertia_(debug_ && std::getenv("SM_NEWTON_INERTIA") != nullptr) {}
  BackendInfo info() const override { return newton_backend_info(); }
  std::string validate(const SolverOptions& options) const override {
    return refusal_of([&] {
      std::vector<std::pair<std::string, std::string>> used;
      newton::parse_options(options, used);
    });
  }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "newton";
    Recorder record(options, sum);
    const newton::Options opt = newton::parse_options(options, sum.options_used);
    ThreadScope threads(opt.threads);

    if (start.rows() != problem.num_vertices())
      throw std::invalid_argument("newton: start has the wrong number of rows");
    sum.initial_objective = problem.objective(start.data());
    // Refuse a start that is not a certified valid map.
    const Points X0 = normalized_rows(start);
    if (!certify_sphere_map(problem.faces(), X0, options.certificate).valid) {
      sum.status = SolveStatus::InvalidStart;
      sum.native_status = "newton_invalid_start";
      sum.message = "the start is not a certified valid map; not solved";
      finalize_end_state(problem, start, nullptr, nullptr, options, sum);
      sum.time_s = record.elapsed();
      return sum;
    }

    const newton::BarrierModel model(problem);
    ValidIterateTracker tracker(problem);
    NewtonState s(model, X0);
    const newton::BarrierSchedule schedule(model, opt, options.tolerance);
    schedule.start_bound(s);
    newton::LinearSolve linear(model, opt, debug_);
    newton::NewtonStep step(model, opt, linear, inertia_);
    newton::evaluate_derivatives(model, s);
    s.f = problem.objective(s.x.data());
    schedule.start_mu(s);
    newton::evaluate_phi(model, s);
    tracker.offer(s.x.data());
    record(s, schedule.eps());

    while (!limit_reached(s, options, record, false)) {
      if (!step.compute(s, schedule.cg_tolerance(s))) {
        fail(s, "newton_factorization_failed",
             "no descent direction: the Newton matrix could not be factorized accurately even with the largest "
             "regularization");
        break;
      }
      const newton::Centring centring = schedule.centring(s);
      const newton::LineSearchResult ls = newton::line_search(model, opt, s);
      if (debug_) print_step(s, ls);
      if (ls.accepted) {
        step.accepted(s, ls.t, s.phi - ls.phi);
        s.x.swap(s.y);
        s.phi = ls.phi, s.f = ls.f, s.min_sdet = ls.min_sdet;
        schedule.accepted(s, ls.t);
        ++s.iterations, s.ls_fail_streak = 0;
        tracker.offer(s.x.data());
        record(s, schedule.eps());
      } else if (s.lam2 > 0) {
        ++s.ls_fail_streak;
      }
      if (s.ls_fail_streak >= 5) {
        fail(s, "newton_line_search_failed", "the line search failed 5 times in a row");
        break;
      }
      if (schedule.after_step(s, ls.accepted, centring)) break;
      if (limit_reached(s, options, record, true)) break;
      if (ls.accepted || s.level_changed) {  // the derivatives and multipliers of the new point or level
        if (!s.fresh) newton::evaluate_derivatives(model, s);
        if (opt.dual) schedule.clamp_multipliers(s);
      }
      s.fresh = false;
    }

    schedule.final_status(s);
    summarize(s, opt, linear.solver_name(), schedule.eps(), problem.objective_kind() == ObjectiveKind::Distortion,
              options, sum);
    finalize_end_state(problem, start, s.x.data(), &tracker, options, sum);
    if (sum.end_state != EndState::FinalIterate)
      sum.message += std::string("; its final point is not a valid map, returned: ") + to_string(sum.end_state);
    sum.time_s = record.elapsed();
    return sum;
  }

 private:
  bool debug_ = false;    // SM_NEWTON_DEBUG set: one line per Newton step on stderr
  bool inertia_ = false;  // and SM_NEWTON_INERTIA: the negative pivots of the uncorrected exact matrix
};

}  // namespace

BackendInfo newton_backend_info() {
  BackendInfo i{"newton",
          "native log-barrier Newton on the product of spheres (PSD-projected face Hessians far from the "
          "solution, then the exact Hessian with inertia correction; sparse Cholesky; line search that keeps "
          "every det > eps); every iterate a valid map",
          true, true, false, true};
  i.version = SM_PROJECT_VERSION;
  i.distortion_objective = true;
  return i;
}

std::unique_ptr<Backend> make_newton_backend() { return std::make_unique<NewtonBackend>(); }

}  // namespace sm
