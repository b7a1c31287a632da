// NLopt adapter of SphereProblem ("nlopt"). Three formulations, by the backend option "algorithm":
//
// "barrier-lbfgs" (default; options_used constraint_mode=barrier). NLopt's local gradient methods
//   take no sphere constraints cheaply (only SLSQP takes equalities, densely), so the sphere is
//   built into the variables: u_i in R^3 free, v_i = u_i / |u_i| inside the objective (eq. 9 then
//   holds exactly at every evaluated point), and orientation (eq. 10) by a barrier:
//     Phi(u) = f(v) + mu * w * sum_f phi(t_f),   t_f = s det_f(v) - eps_fraction,
//   f = the problem's objective (eq. 8) at v, s = orientation_scale, w = rows per face (the paper
//   mode's three identical rows count three times), and phi the thresholded log barrier
//     phi(t) = log(t0/t) + t/t0 - 1  for t < t0,   0 for t >= t0      (t0 = "threshold", 1 = the
//   mean face), C^1, >= 0, -> +inf as t -> 0, so only faces near the bound feel it. L-BFGS has no
//   feasibility hook (no line search to clip), so below t_lo = lo_fraction * min(mu, t0) phi is
//   continued by its second-order Taylor polynomial at t_lo: finite everywhere (a line search that
//   overshoots sees a steep but finite value and backtracks), and steep enough (slope about
//   mu / t_lo = 1 / lo_fraction per unit t) that minimisers stay at t > 0. The same continuation
//   pushes the faces of a start below eps (or even folded) up: such starts are run, not refused.
//   Gradient: chain rule through the normalisation, dPhi/du_i = (I - v_i v_i^T) g_i / |u_i| with
//   g_i = grad f (the problem's exact objective_gradient at v) + mu w sum_{f at i} phi'(t_f) s
//   ddet_f/dv_i, ddet/dv_a = v_b x v_c (cyclically).
//   Continuation: rounds of L-BFGS, mu <- mu * mu_factor from mu_init down to mu_final (the round at
//   mu_final is the last), u renormalised between rounds; mu_final "auto" = tolerance * (1 +
//   |f(start)|) / |F| (bounds the barrier's complementarity sum mu * #faces by tolerance * (1 + |f|),
//   the newton back-end's rule). A round ends by NLopt's ftol_rel (round_ftol, final_ftol at
//   mu_final) or by our gradient test (NLopt has none): max-norm of the Riemannian gradient <=
//   max(gradient_tolerance, centring * mu) (gradient_tolerance = SolverOptions::tolerance; the
//   final round uses gradient_tolerance alone). Status: Converged when the last round ends by one
//   of these; Acceptable if it ended roundoff-limited or some face ends with s det < eps (a valid
//   map, but below the bound); a start that is not a valid map either ends on a certified map or
//   gets InvalidStart with end state Invalid.
//
// "auglag-lbfgs" (constraint_mode=exact). NLOPT_AUGLAG (Birgin-Martinez augmented Lagrangian) on
//   the exact problem: variables x = the problem's, objective f(x), sphere equalities |v_i|^2 - 1 = 0
//   (tolerance sphere_tol, 1e-8; the result is normalised anyway) and orientation inequalities eps_fraction - s det_f <= 0 (tolerance
//   1e-2 eps_fraction, as Ipopt's constr_viol_tol), all with the problem's exact Jacobian. The
//   subsidiary LD_LBFGS gets its own stopping rule (ftol_rel = local_ftol, plus an absolute one),
//   without which it runs to maxeval; the outer loop has ftol_rel = tolerance and an absolute test
//   (an optimum with f = 0 otherwise ends in "nlopt failure"). NLopt takes constraint gradients
//   dense: a vector constraint of m rows needs an m x 3|V| buffer, and every evaluation touches
//   (|V| + |C_o|) * 3|V| numbers. Size limit: refused (status Failed, native refused_size_limit, the
//   start returned) when 8 bytes * 3|V| * max(|V|, |C_o|) > max_dense_mib (256 MiB by default:
//   about |V| > 2300 per-face, |V| > 1350 in paper mode). It is slow well below that (bunny-502:
//   about 1e5 evaluations, 80 s).
//
// "slsqp" (constraint_mode=exact). NLOPT_LD_SLSQP on the same exact problem (sphere_tol 1e-5: NLopt
//   keeps the best point feasible within the tolerances, and at 1e-8 SLSQP stalled at a start that
//   it had left for a near-optimal, slightly off-sphere point): dense BFGS and dense
//   least-squares subproblems, O(n^2) memory and O(n^3) time per iteration (n = 3|V|). Size limit:
//   refused (status Failed) when |V| > slsqp_max_vertices (200 by default; measured on a loaded
//   2-core machine: icosphere(2), 162 vertices, 6 iterations, 1-4 s; a 98-vertex bent tube, 225
//   iterations, 43 s; bunny-502 had not finished after 15 min), or above max_dense_mib. Its line
//   search can stall at a start and then report FTOL_REACHED: reported Failed ("stalled") when
//   the objective did not decrease and the start is certainly not a KKT point.
//
// Counting. SolverSummary::iterations counts outer iterations, bounded by
// SolverOptions::max_iterations: barrier, the rounds (each an L-BFGS minimisation at fixed mu; the
// L-BFGS iterations inside, which NLopt does not count, are counted as the evaluations that lowered
// the round's best value, the round's first point aside: SolverSummary::phases, one "round" each);
// exact, the objective evaluations (NLopt exposes no AUGLAG / SLSQP iteration count; SLSQP takes
// about one evaluation per iteration). Objective evaluations have their own budget,
// max_evaluations (default "auto" = max(kMinEvaluations, kEvaluationsPerVertex * |V|)).
// SolverSummary::limit says which ended a solve. The trace has one record per evaluation
// (objective = the problem's objective at the evaluated point, normalised for barrier;
// constraint_violation in the problem's scaled units), and so has the progress callback; a Stop
// from it is a forced stop (status Stopped). The budgets are enforced in our callbacks (AUGLAG
// hands its subsidiary optimizer "maxeval - used", and 0 there means unlimited).
//
// Exceptions. nlopt::roundoff_limited, "nlopt failure" (std::runtime_error), forced stops and the
// rest are caught and mapped to statuses; the best point seen is kept. A failure or roundoff stop
// restarts the optimizer once from the best point (barrier: per round; exact: from the best valid
// point, fresh multipliers); a failure that persists is status Failed. Every evaluated point is
// offered to a ValidIterateTracker; the end state goes through finalize_end_state (an exact run
// stopped early returns the best valid point evaluated when it beats NLopt's last outer iterate).
#include "nlopt_backend.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <new>
#include <sstream>
#include <stdexcept>

#include "backend_options.hpp"
#include "timing.hpp"

namespace sm {
namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double v) { return BackendOptionReader::format(v); }

const char* result_name(nlopt::result r) {
  switch (r) {
    case nlopt::FAILURE: return "FAILURE";
    case nlopt::INVALID_ARGS: return "INVALID_ARGS";
    case nlopt::OUT_OF_MEMORY: return "OUT_OF_MEMORY";
    case nlopt::ROUNDOFF_LIMITED: return "ROUNDOFF_LIMITED";
    case nlopt::FORCED_STOP: return "FORCED_STOP";
    case nlopt::SUCCESS: return "SUCCESS";
    case nlopt::STOPVAL_REACHED: return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED: return "FTOL_REACHED";
    case nlopt::XTOL_REACHED: return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED: return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED: return "MAXTIME_REACHED";
    default: return "UNKNOWN";
  }
}

// Runs opt.optimize and turns NLopt's exceptions back into result codes (x keeps what NLopt left).
nlopt::result run_optimize(nlopt::opt& opt, std::vector<double>& x, double& fx, std::string& what) {
  try {
    return opt.optimize(x, fx);
  } catch (const nlopt::roundoff_limited&) {
    what = "roundoff-limited";
    return nlopt::ROUNDOFF_LIMITED;
  } catch (const nlopt::forced_stop&) {
    what = "forced stop";
    return nlopt::FORCED_STOP;
  } catch (const std::bad_alloc&) {
    what = "out of memory";
    return nlopt::OUT_OF_MEMORY;
  } catch (const std::invalid_argument& e) {
    what = e.what();
    return nlopt::INVALID_ARGS;
  } catch (const std::runtime_error& e) {
    what = e.what();
    return nlopt::FAILURE;
  }
}

bool is_success(nlopt::result r) {
  return r == nlopt::SUCCESS || r == nlopt::STOPVAL_REACHED || r == nlopt::FTOL_REACHED || r == nlopt::XTOL_REACHED;
}

struct Config {
  std::string algorithm = "barrier-lbfgs";
  long max_evaluations = 0;
  // barrier
  double mu_init = 1e-2;
  double mu_final = 0;  // 0: auto
  double mu_factor = 0.1;
  double threshold = 1.0;
  double lo_fraction = 0.1;
  double round_ftol = 1e-8;   // intermediate rounds
  double final_ftol = 1e-8;  // the round at mu_final (1e-10 took 2-4x the evaluations: results/backends/nlopt_defaults.md)
  double gtol = 0;      // final-round gradient tolerance (default SolverOptions::tolerance)
  double centring = 1;  // intermediate rounds: gradient tolerance centring * mu
  int lbfgs_memory = 10;
  // exact
  double local_ftol = 1e-8;
  double sphere_tol = 1e-8;  // default 1e-8 for auglag-lbfgs, 1e-5 for slsqp
  double max_dense_mib = 256;
  int slsqp_max_vertices = 200;
};

// The default evaluation budget: kEvaluationsPerVertex * |V|, at least kMinEvaluations (measured:
// results/backends/nlopt_defaults.md).
constexpr long kEvaluationsPerVertex = 100, kMinEvaluations = 20000;

// p == nullptr (validate): the options alone; what depends on the problem ("auto" values) is
// resolved only with one.
Config parse_config(const SphereProblem* p, const SolverOptions& o, double f0,
                    std::vector<std::pair<std::string, std::string>>& used) {
  Config c;
  BackendOptionReader r("nlopt", o.backend_options);
  c.algorithm = r.choice("algorithm", c.algorithm, {"barrier-lbfgs", "auglag-lbfgs", "slsqp"});
  const bool barrier = c.algorithm == "barrier-lbfgs";
  r.record("constraint_mode", barrier ? "barrier" : "exact");
  const std::optional<double> max_eval = r.number_or_auto("max_evaluations", 1, 1e12);
  if (max_eval && *max_eval != std::floor(*max_eval))
    throw std::invalid_argument("nlopt: option max_evaluations must be an integer");
  c.max_evaluations = max_eval ? static_cast<long>(*max_eval)
                               : std::max(kMinEvaluations, kEvaluationsPerVertex * (p ? p->num_vertices() : 0));
  r.record("max_evaluations", (max_eval ? "" : "auto=") + std::to_string(c.max_evaluations));
  if (barrier) {
    c.mu_init = r.number("mu_init", c.mu_init, 1e-300, 1e10);
    const std::optional<double> mu_final = r.number_or_auto("mu_final", 1e-300, 1e10);
    c.mu_final = std::min(c.mu_init, mu_final.value_or(p ? o.tolerance * (1 + std::abs(f0)) / p->num_faces() : c.mu_init));
    r.record("mu_final", (mu_final ? "" : "auto=") + fmt(c.mu_final));
    c.mu_factor = r.number("mu_factor", c.mu_factor, 1e-6, 0.99);
    c.threshold = r.number("threshold", c.threshold, 1e-12, 1e6);
    c.lo_fraction = r.number("lo_fraction", c.lo_fraction, 1e-12, 0.5);
    c.round_ftol = r.number("round_ftol", c.round_ftol, 0, 1);
    c.final_ftol = r.number("final_ftol", c.final_ftol, 0, 1);
    c.gtol = r.number("gradient_tolerance", o.tolerance, 1e-300, 1e6);
    c.centring = r.number("centring", c.centring, 0, 1e12);
    c.lbfgs_memory = static_cast<int>(r.integer("lbfgs_memory", c.lbfgs_memory, 1, 1000));
  } else {
    if (c.algorithm == "auglag-lbfgs") c.local_ftol = r.number("local_ftol", c.local_ftol, 0, 1);
    r.record("ftol_rel", o.tolerance);
    // SLSQP keeps as its result the best point feasible within the tolerances; its iterates approach
    // the sphere slowly, and at 1e-8 it stalled at the start (measured), so it gets a looser one.
    c.sphere_tol = r.number("sphere_tol", c.algorithm == "slsqp" ? 1e-5 : 1e-8, 0, 1);
    if (p) r.record("orientation_tol", 1e-2 * p->eps_fraction());
    c.max_dense_mib = r.number("max_dense_mib", c.max_dense_mib, 0, 1e9);
    if (c.algorithm == "slsqp")
      c.slsqp_max_vertices = static_cast<int>(r.integer("slsqp_max_vertices", c.slsqp_max_vertices, 0, 1000000000));
  }
  r.finish("algorithm " + c.algorithm);
  used.insert(used.end(), r.used().begin(), r.used().end());
  return c;
}

inline void cross3(const double* a, const double* b, double* o) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}

// Shared state of one solve: counting, trace, progress, tracker.
struct Run {
  const SphereProblem& p;
  const SolverOptions& o;
  SolverSummary& sum;
  ValidIterateTracker tracker;
  Clock::time_point t0;
  double mu = 0;  // for the trace

  Run(const SphereProblem& pr, const SolverOptions& op, SolverSummary& s)
      : p(pr), o(op), sum(s), tracker(pr), t0(Clock::now()) {}
  long budget = 0;           // evaluations allowed
  bool budget_hit = false;    // an evaluation past the budget was refused (forced stop)
  bool iteration_hit = false;  // max_iterations iterations were made (forced stop)
  bool caller_stop = false;    // the progress callback returned Stop (forced stop)
  bool evaluations_are_iterations = true;  // exact formulations; barrier: rounds are its iterations
  long inner_iterations = 0;  // barrier: L-BFGS iterations, all rounds
  // NLopt's own maxeval is not enough: AUGLAG hands its subsidiary optimizer "maxeval - used", and
  // 0 there means "no limit". So every callback checks the budgets itself.
  void charge() {
    if (sum.objective_evaluations >= budget) {
      budget_hit = true;
      throw nlopt::forced_stop();
    }
    if (evaluations_are_iterations) {
      if (sum.iterations >= o.max_iterations) {
        iteration_hit = true;
        throw nlopt::forced_stop();
      }
      ++sum.iterations;
    }
    ++sum.objective_evaluations;
  }
  bool stopped_by_limit() const { return budget_hit || iteration_hit || caller_stop; }
  double elapsed() const { return seconds_since(t0); }
  void record(double f, double viol) {
    IterationRecord r;
    r.iteration = sum.iterations;
    r.objective = f;
    r.constraint_violation = viol;
    r.mu = mu;
    r.time_s = elapsed();
    if (o.keep_trace) sum.trace.push_back(r);
    if (o.progress && o.progress(r) == ProgressAction::Stop) {
      caller_stop = true;
      throw nlopt::forced_stop();  // NLopt returns its best point
    }
  }
  double remaining_time() const { return o.time_limit_s > 0 ? o.time_limit_s - elapsed() : 0; }
};

// ------------------------------------------------------------------------------------------------
// barrier-lbfgs

class BarrierObjective {
 public:
  BarrierObjective(Run& run, const Config& c) : run_(run), c_(c), p_(run.p) {
    const int n = p_.num_vertices();
    v_.resize(3 * n);
    gv_.resize(3 * n);
    r_.resize(n);
    w_ = p_.rows_per_face();
  }

  // The round's barrier weight and continuation point t_lo.
  void begin_round(double mu) {
    mu_ = mu;
    t_lo_ = c_.lo_fraction * std::min(mu, c_.threshold);
    best_phi_ = std::numeric_limits<double>::infinity();
    centred_ = false;
  }
  const std::vector<double>& best_u() const { return best_u_; }
  bool has_best() const { return std::isfinite(best_phi_); }

  double operator()(unsigned nvar, const double* u, double* grad) {
    const int n = p_.num_vertices();
    run_.charge();
    std::vector<double>& r = r_;
    for (int i = 0; i < n; ++i) {
      const double* ui = u + 3 * i;
      r[i] = std::sqrt(ui[0] * ui[0] + ui[1] * ui[1] + ui[2] * ui[2]);
      if (!(r[i] > 0) || !std::isfinite(r[i])) {
        if (grad) std::fill(grad, grad + nvar, 0.0);
        return HUGE_VAL;
      }
      for (int k = 0; k < 3; ++k) v_[3 * i + k] = ui[k] / r[i];
    }
    const double f = p_.objective(v_.data());
    if (grad) p_.objective_gradient(v_.data(), gv_.data());
    const Faces& F = p_.faces();
    const double s = p_.orientation_scale(), eps = p_.eps_fraction(), t0 = c_.threshold, tl = t_lo_;
    const double phi_lo = std::log(t0 / tl) + tl / t0 - 1, dphi_lo = -1 / tl + 1 / t0, ddphi_lo = 1 / (tl * tl);
    double B = 0, min_sd = std::numeric_limits<double>::infinity();
    const double scale = mu_ * w_;
    for (Eigen::Index fc = 0; fc < F.rows(); ++fc) {
      const double *a = &v_[3 * F(fc, 0)], *b = &v_[3 * F(fc, 1)], *c = &v_[3 * F(fc, 2)];
      const double sd = s * det3(a, b, c);
      min_sd = std::min(min_sd, sd);
      const double t = sd - eps;
      if (t >= t0) continue;
      double phi, dphi;
      if (t >= tl) {
        phi = std::log(t0 / t) + t / t0 - 1;
        dphi = -1 / t + 1 / t0;
      } else {
        const double d = t - tl;
        phi = phi_lo + dphi_lo * d + 0.5 * ddphi_lo * d * d;
        dphi = dphi_lo + ddphi_lo * d;
      }
      B += phi;
      if (grad) {
        const double k = scale * dphi * s;
        double g[3];
        cross3(b, c, g);
        for (int q = 0; q < 3; ++q) gv_[3 * F(fc, 0) + q] += k * g[q];
        cross3(c, a, g);
        for (int q = 0; q < 3; ++q) gv_[3 * F(fc, 1) + q] += k * g[q];
        cross3(a, b, g);
        for (int q = 0; q < 3; ++q) gv_[3 * F(fc, 2) + q] += k * g[q];
      }
    }
    const double phi_total = f + scale * B;
    double gmax = 0;  // max-norm of the Riemannian gradient (tangent part of g at v)
    if (grad) {
      for (int i = 0; i < n; ++i) {
        const double* vi = &v_[3 * i];
        const double* gi = &gv_[3 * i];
        const double dot = gi[0] * vi[0] + gi[1] * vi[1] + gi[2] * vi[2];
        for (int q = 0; q < 3; ++q) {
          const double tq = gi[q] - dot * vi[q];
          gmax = std::max(gmax, std::abs(tq));
          grad[3 * i + q] = tq / r[i];
        }
      }
    }
    run_.tracker.offer(v_.data());
    const bool improved = phi_total < best_phi_;
    if (improved) {
      // an evaluation that lowered the round's best value (not its first point) is an L-BFGS
      // iteration: NLopt exposes no iteration count
      if (std::isfinite(best_phi_)) ++run_.inner_iterations;
      best_phi_ = phi_total;
      best_u_.assign(v_.begin(), v_.end());
    }
    run_.record(f, std::max(0.0, p_.eps_fraction() - min_sd));
    // Centred for this mu: stop the round (NLopt has no gradient test of its own).
    if (grad && improved && gmax <= gtol_ && std::isfinite(phi_total)) {
      centred_ = true;
      throw nlopt::forced_stop();
    }
    return phi_total;
  }
  void set_gradient_tolerance(double g) { gtol_ = g; }
  bool centred() const { return centred_; }

  static double callback(unsigned n, const double* x, double* grad, void* data) {
    return (*static_cast<BarrierObjective*>(data))(n, x, grad);
  }

 private:
  Run& run_;
  const Config& c_;
  const SphereProblem& p_;
  std::vector<double> v_, gv_, r_, best_u_;
  int w_ = 1;
  double mu_ = 0, t_lo_ = 0, gtol_ = 0;
  bool centred_ = false;
  double best_phi_ = std::numeric_limits<double>::infinity();
};

void normalise(std::vector<double>& x) {
  for (size_t i = 0; i < x.size(); i += 3) {
    const double r = std::sqrt(x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2]);
    if (r > 0 && std::isfinite(r)) x[i] /= r, x[i + 1] /= r, x[i + 2] /= r;
  }
}

void solve_barrier(Run& run, const Config& c, std::vector<double>& x, bool start_valid) {
  const SphereProblem& p = run.p;
  SolverSummary& sum = run.sum;
  const unsigned nvar = static_cast<unsigned>(p.num_variables());
  BarrierObjective obj(run, c);
  normalise(x);

  nlopt::result last = nlopt::SUCCESS;
  std::string last_what;
  bool time_hit = false, final_failed = false, final_roundoff = false;
  int rounds = 0, restarts = 0, centred_rounds = 0;
  double mu = c.mu_init;
  for (;;) {
    const bool final_round = mu <= c.mu_final * (1 + 1e-12);
    run.mu = mu;
    obj.begin_round(mu);
    obj.set_gradient_tolerance(final_round ? c.gtol : std::max(c.gtol, c.centring * mu));
    nlopt::result r = nlopt::SUCCESS;
    // A round is one outer iteration (an L-BFGS minimisation at fixed mu).
    if (sum.iterations >= run.o.max_iterations) {
      run.iteration_hit = true;
      break;
    }
    ++sum.iterations;
    const long inner0 = run.inner_iterations, evaluations0 = sum.objective_evaluations;
    const double t_round = run.elapsed();
    int round_restarts = 0;
    bool round_centred = false;
    for (int attempt = 0; attempt < 2; ++attempt) {
      const long left = c.max_evaluations - sum.objective_evaluations;
      if (left <= 0) run.budget_hit = true;
      if (run.stopped_by_limit()) break;
      if (run.o.time_limit_s > 0 && run.remaining_time() <= 0) {
        time_hit = true;
        break;
      }
      nlopt::opt opt(nlopt::LD_LBFGS, nvar);
      opt.set_min_objective(&BarrierObjective::callback, &obj);
      opt.set_ftol_rel(final_round ? c.final_ftol : c.round_ftol);
      opt.set_maxeval(static_cast<int>(std::min<long>(left, std::numeric_limits<int>::max())));
      if (run.o.time_limit_s > 0) opt.set_maxtime(run.remaining_time());
      opt.set_vector_storage(static_cast<unsigned>(c.lbfgs_memory));
      double fx = 0;
      std::string what;
      r = run_optimize(opt, x, fx, what);
      if (obj.has_best()) x = obj.best_u();  // the best point of the round (what NLopt returns too)
      normalise(x);
      if (r == nlopt::FORCED_STOP && obj.centred()) {
        r = nlopt::SUCCESS;
        what = "gradient test";
        ++centred_rounds;
        round_centred = true;
      } else if (r == nlopt::FORCED_STOP && run.stopped_by_limit()) {
        what.clear();
      }
      if (r == nlopt::MAXEVAL_REACHED) run.budget_hit = true;
      last = r;
      last_what = what;
      if (r == nlopt::MAXTIME_REACHED) time_hit = true;
      if (r != nlopt::FAILURE && r != nlopt::ROUNDOFF_LIMITED) break;
      ++restarts, ++round_restarts;  // fresh L-BFGS memory from the best point once
    }
    ++rounds;
    sum.phases.push_back({"round", run.inner_iterations - inner0, run.elapsed() - t_round,
                          {{"mu", mu},
                           {"evaluations", double(sum.objective_evaluations - evaluations0)},
                           {"ended_by_gradient_test", round_centred ? 1.0 : 0.0},
                           {"restarts", double(round_restarts)}}});
    if (run.stopped_by_limit() || time_hit || r == nlopt::OUT_OF_MEMORY || r == nlopt::INVALID_ARGS ||
        r == nlopt::FORCED_STOP)
      break;
    if (final_round) {
      final_failed = r == nlopt::FAILURE;
      final_roundoff = r == nlopt::ROUNDOFF_LIMITED;
      break;
    }
    mu = std::max(c.mu_final, mu * c.mu_factor);
  }

  sum.native_status = last_what == "gradient test" ? "FORCED_STOP(gradient_test)" : result_name(last);
  std::ostringstream msg;
  msg << "barrier L-BFGS: " << rounds << " rounds, NLopt " << sum.native_status;
  if (!last_what.empty() && last_what != "gradient test") msg << " (" << last_what << ")";
  if (run.caller_stop) {
    sum.status = SolveStatus::Stopped;
    msg << "; stopped by the caller";
  } else if (run.iteration_hit) {
    sum.status = SolveStatus::IterationLimit;
    sum.limit = SolveLimit::Iterations, sum.limit_value = run.o.max_iterations;
  } else if (run.budget_hit) {
    sum.status = SolveStatus::IterationLimit;
    sum.limit = SolveLimit::Evaluations, sum.limit_value = double(c.max_evaluations), sum.limit_option = "max_evaluations";
  } else if (time_hit) {
    sum.status = SolveStatus::TimeLimit;
    sum.limit = SolveLimit::Time, sum.limit_value = run.o.time_limit_s;
  } else if (last == nlopt::OUT_OF_MEMORY || last == nlopt::INVALID_ARGS || last == nlopt::FORCED_STOP ||
             final_failed) {
    sum.status = SolveStatus::Failed;
  } else if (final_roundoff) {
    sum.status = SolveStatus::Acceptable;
  } else {
    sum.status = SolveStatus::Converged;
  }
  if (!start_valid) msg << "; the start was not a valid map";
  std::vector<double> d(p.num_faces());
  p.face_dets(x.data(), d.data());
  const double min_sd = p.orientation_scale() * *std::min_element(d.begin(), d.end());
  sum.final_constraint_violation = std::max(0.0, p.eps_fraction() - min_sd);
  if (min_sd < p.eps_fraction()) {
    msg << "; some face has s det = " << fmt(min_sd) << " < eps (the barrier is continued below eps; a start "
        << "below eps may not have been pushed up)";
    if (sum.status == SolveStatus::Converged) sum.status = SolveStatus::Acceptable;
  }
  sum.message = msg.str();
  sum.solver_objective = p.objective(x.data());
  sum.options_used.emplace_back("rounds_run", std::to_string(rounds));
}

// ------------------------------------------------------------------------------------------------
// auglag-lbfgs and slsqp: the exact problem, dense constraint gradients.

class ExactProblem {
 public:
  explicit ExactProblem(Run& run) : run_(run), p_(run.p) {
    const int nnz = p_.jacobian_nnz();
    rows_.resize(nnz);
    cols_.resize(nnz);
    vals_.resize(nnz);
    p_.jacobian_structure(rows_.data(), cols_.data());
    g_.resize(p_.num_constraints());
  }

  double objective(unsigned, const double* x, double* grad) {
    run_.charge();
    const double f = p_.objective(x);
    if (grad) p_.objective_gradient(x, grad);
    run_.tracker.offer(x);
    run_.record(f, violation(x));
    return f;
  }
  // |v_i|^2 - 1 = 0
  void sphere(unsigned m, double* result, unsigned n, const double* x, double* grad) {
    ++run_.sum.constraint_evaluations;
    for (unsigned i = 0; i < m; ++i) {
      const double* v = x + 3 * i;
      result[i] = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - 1.0;
    }
    if (grad) {
      ++run_.sum.jacobian_evaluations;
      std::fill(grad, grad + static_cast<size_t>(m) * n, 0.0);
      for (unsigned i = 0; i < m; ++i)
        for (unsigned k = 0; k < 3; ++k) grad[static_cast<size_t>(i) * n + 3 * i + k] = 2.0 * x[3 * i + k];
    }
  }
  // eps_fraction - s det_f <= 0 (every orientation row of the problem)
  void orientation(unsigned m, double* result, unsigned n, const double* x, double* grad) {
    ++run_.sum.constraint_evaluations;
    p_.constraints(x, g_.data());
    const int nv = p_.num_vertices();
    for (unsigned r = 0; r < m; ++r) result[r] = p_.eps_fraction() - g_[nv + r];
    if (grad) {
      ++run_.sum.jacobian_evaluations;
      std::fill(grad, grad + static_cast<size_t>(m) * n, 0.0);
      p_.jacobian_values(x, vals_.data());
      for (size_t k = 3 * static_cast<size_t>(nv); k < vals_.size(); ++k)
        grad[static_cast<size_t>(rows_[k] - nv) * n + cols_[k]] = -vals_[k];
    }
  }
  double violation(const double* x) {
    p_.constraints(x, g_.data());
    const int nv = p_.num_vertices();
    double v = 0;
    for (int i = 0; i < nv; ++i) v = std::max(v, std::abs(g_[i] - 1.0));
    for (int r = nv; r < p_.num_constraints(); ++r) v = std::max(v, p_.eps_fraction() - g_[r]);
    return v;
  }

  static double f_cb(unsigned n, const double* x, double* g, void* d) {
    return static_cast<ExactProblem*>(d)->objective(n, x, g);
  }
  static void sphere_cb(unsigned m, double* r, unsigned n, const double* x, double* g, void* d) {
    static_cast<ExactProblem*>(d)->sphere(m, r, n, x, g);
  }
  static void orient_cb(unsigned m, double* r, unsigned n, const double* x, double* g, void* d) {
    static_cast<ExactProblem*>(d)->orientation(m, r, n, x, g);
  }

 private:
  Run& run_;
  const SphereProblem& p_;
  std::vector<int> rows_, cols_;
  std::vector<double> vals_, g_;
};

void solve_exact(Run& run, const Config& c, std::vector<double>& x, bool start_valid) {
  const SphereProblem& p = run.p;
  SolverSummary& sum = run.sum;
  const unsigned n = static_cast<unsigned>(p.num_variables());
  const unsigned nv = static_cast<unsigned>(p.num_vertices());
  const unsigned no = static_cast<unsigned>(p.num_orientation_constraints());
  const bool slsqp = c.algorithm == "slsqp";

  // Size limits (before any allocation).
  const double dense_mib = 8.0 * n * std::max(nv, no) / (1024.0 * 1024.0);
  std::string refuse;
  if (slsqp && static_cast<int>(nv) > c.slsqp_max_vertices)
    refuse = "slsqp is dense (O(n^2) memory, O(n^3) time per iteration, n = 3|V|): refused for |V| = " +
             std::to_string(nv) + " > slsqp_max_vertices = " + std::to_string(c.slsqp_max_vertices) +
             "; use algorithm=barrier-lbfgs";
  else if (dense_mib > c.max_dense_mib)
    refuse = "NLopt takes constraint gradients dense: " + fmt(dense_mib) + " MiB (8 bytes * 3|V| * max(|V|, |C_o|)) > "
             "max_dense_mib = " + fmt(c.max_dense_mib) + "; refused, use algorithm=barrier-lbfgs";
  if (!refuse.empty()) {
    sum.status = SolveStatus::Failed;
    sum.native_status = "refused_size_limit";
    sum.message = refuse;
    x.clear();
    return;
  }

  ExactProblem ep(run);
  const double otol = 1e-2 * p.eps_fraction();
  nlopt::result r;
  std::string what;
  double fx = 0;
  int restarts = 0;
  const double fscale = 1 + std::abs(run.sum.initial_objective);
  for (int attempt = 0;; ++attempt) {
    nlopt::opt opt(slsqp ? nlopt::LD_SLSQP : nlopt::AUGLAG, n);
    opt.set_min_objective(&ExactProblem::f_cb, &ep);
    opt.add_equality_mconstraint(&ExactProblem::sphere_cb, &ep, std::vector<double>(nv, c.sphere_tol));
    opt.add_inequality_mconstraint(&ExactProblem::orient_cb, &ep, std::vector<double>(no, otol));
    // Relative and absolute tests: at an optimum with f = 0 (a target that is itself a valid map)
    // a relative test alone never holds and L-BFGS ends in "nlopt failure".
    opt.set_ftol_rel(run.o.tolerance);
    opt.set_ftol_abs(1e-3 * run.o.tolerance * fscale);
    const long left = std::min<long>(c.max_evaluations - sum.objective_evaluations, run.o.max_iterations - sum.iterations);
    opt.set_maxeval(static_cast<int>(std::min<long>(std::max(1L, left), std::numeric_limits<int>::max())));
    if (run.o.time_limit_s > 0) opt.set_maxtime(std::max(1e-3, run.remaining_time()));
    if (!slsqp) {
      nlopt::opt local(nlopt::LD_LBFGS, n);
      local.set_ftol_rel(c.local_ftol);
      local.set_ftol_abs(c.local_ftol * 1e-2 * fscale);
      local.set_vector_storage(static_cast<unsigned>(c.lbfgs_memory));
      opt.set_local_optimizer(local);
    }
    what.clear();
    r = run_optimize(opt, x, fx, what);
    if (r == nlopt::FORCED_STOP && run.stopped_by_limit()) what.clear();
    if (r == nlopt::MAXEVAL_REACHED)  // maxeval is the smaller of the two budgets left
      (sum.objective_evaluations >= c.max_evaluations ? run.budget_hit : run.iteration_hit) = true;
    // "nlopt failure" / roundoff (often at a point that is fine): restart once from the best valid
    // point evaluated, with fresh multipliers and quasi-Newton memory.
    if ((r != nlopt::FAILURE && r != nlopt::ROUNDOFF_LIMITED) || attempt >= 1) break;
    ++restarts;
    if (run.tracker.has_point()) x.assign(run.tracker.point().data(), run.tracker.point().data() + n);
  }
  sum.native_status = result_name(r);
  sum.solver_objective = p.objective(x.data());
  const double viol = ep.violation(x.data());
  sum.final_constraint_violation = viol;
  const bool feasible = viol <= std::max(c.sphere_tol, otol);
  std::ostringstream msg;
  msg << (slsqp ? "SLSQP" : "AUGLAG(L-BFGS)") << ": NLopt " << sum.native_status;
  if (!what.empty()) msg << " (" << what << ")";
  if (restarts) msg << " after " << restarts << " restart(s) from the best valid point (failure/roundoff)";
  msg << ", constraint violation " << fmt(viol);
  if (run.caller_stop) {
    sum.status = SolveStatus::Stopped;
    msg << "; stopped by the caller";
  } else if (run.budget_hit && !run.iteration_hit) {
    sum.status = SolveStatus::IterationLimit;
    sum.limit = SolveLimit::Evaluations, sum.limit_value = double(c.max_evaluations), sum.limit_option = "max_evaluations";
  } else if (run.iteration_hit) {
    sum.status = SolveStatus::IterationLimit;
    sum.limit = SolveLimit::Iterations, sum.limit_value = run.o.max_iterations;
  } else if (r == nlopt::MAXTIME_REACHED) {
    sum.status = SolveStatus::TimeLimit;
    sum.limit = SolveLimit::Time, sum.limit_value = run.o.time_limit_s;
  } else if (is_success(r)) {
    sum.status = feasible ? SolveStatus::Converged : SolveStatus::Failed;
    if (!feasible) msg << " above the tolerances: not converged";
    // False convergence: SLSQP's line search can stall at the start, and its ftol test then fires
    // with nothing done. Call it that when the start is not a KKT point for certain: no orientation
    // row near its bound, and a tangential objective gradient that is not ~0.
    const double f_end = p.objective(x.data());
    if (sum.status == SolveStatus::Converged &&
        f_end >= sum.initial_objective - 1e-12 * (1 + std::abs(sum.initial_objective))) {
      std::vector<double> g(n), cons(p.num_constraints());
      p.objective_gradient(x.data(), g.data());
      p.constraints(x.data(), cons.data());
      double gmax = 0, slack = std::numeric_limits<double>::infinity();
      for (unsigned i = 0; i < nv; ++i) {
        const double* v = &x[3 * i];
        const double* gi = &g[3 * i];
        const double vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        const double dot = (gi[0] * v[0] + gi[1] * v[1] + gi[2] * v[2]) / vv;
        for (int q = 0; q < 3; ++q) gmax = std::max(gmax, std::abs(gi[q] - dot * v[q]));
      }
      for (int k = static_cast<int>(nv); k < p.num_constraints(); ++k) slack = std::min(slack, cons[k] - p.eps_fraction());
      if (gmax > std::sqrt(run.o.tolerance) && slack > 10 * otol) {
        sum.status = SolveStatus::Failed;
        msg << "; but the objective did not decrease from the start, which is not a KKT point (no orientation row "
               "near its bound, tangential gradient " << fmt(gmax) << "): stalled";
      } else {
        msg << "; the objective did not decrease from the start";
      }
    }
  } else if (r == nlopt::ROUNDOFF_LIMITED) {
    sum.status = feasible ? SolveStatus::Acceptable : SolveStatus::Failed;
  } else {
    sum.status = SolveStatus::Failed;
  }
  if (!start_valid) msg << "; the start was not a valid map";
  sum.message = msg.str();
  // Stopped early: NLopt's x is AUGLAG's last outer iterate (possibly still the start); when a
  // better valid point was evaluated since, the end state is that one (BestValidIterate).
  if (sum.status != SolveStatus::Converged && sum.status != SolveStatus::Acceptable && run.tracker.has_point()) {
    std::vector<double> y = x;
    normalise(y);
    if (run.tracker.objective() < p.objective(y.data())) x.clear();
  }
}

class NloptBackend : public Backend {
 public:
  BackendInfo info() const override { return nlopt_backend_info(); }
  std::string validate(const SolverOptions& options) const override {
    return refusal_of([&] {
      std::vector<std::pair<std::string, std::string>> used;
      parse_config(nullptr, options, 0, used);
    });
  }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "nlopt";
    const auto t0 = Clock::now();
    if (start.rows() != problem.num_vertices()) throw std::invalid_argument("nlopt: start has the wrong number of rows");
    sum.initial_objective = problem.objective(start.data());
    const Config c = parse_config(&problem, options, sum.initial_objective, sum.options_used);

    const Points X0 = normalized_rows(start);
    const bool start_valid = certify_sphere_map(problem.faces(), X0, options.certificate).valid;
    Run run(problem, options, sum);
    run.budget = c.max_evaluations;
    run.evaluations_are_iterations = c.algorithm != "barrier-lbfgs";
    std::vector<double> x(X0.data(), X0.data() + X0.size());
    if (c.algorithm == "barrier-lbfgs")
      solve_barrier(run, c, x, start_valid);
    else
      solve_exact(run, c, x, start_valid);

    finalize_end_state(problem, start, x.empty() ? nullptr : x.data(), &run.tracker, options, sum);
    if (sum.end_state == EndState::Invalid) {
      // Only possible when the start is not valid (a valid start is returned at worst), and no valid
      // map was reached from it: never a status that looks usable.
      sum.status = SolveStatus::InvalidStart;
      sum.message += "; no valid map was reached (end state invalid)";
    } else if (sum.native_status == "refused_size_limit") {
      sum.message += "; the start is returned";
    } else if (sum.end_state != EndState::FinalIterate) {
      sum.message += std::string("; returned: ") + to_string(sum.end_state) +
                     (x.empty() ? " (better than NLopt's last outer iterate)" : " (the final point is not a valid map)");
    }
    sum.time_s = seconds_since(t0);
    return sum;
  }
};

}  // namespace

BackendInfo nlopt_backend_info() {
  BackendInfo i{"nlopt",
                "NLopt: barrier L-BFGS on normalised vertices (default), AUGLAG(L-BFGS) or SLSQP on the exact problem "
                "(dense, size-limited); option algorithm",
                false, false, false, false};
  int major = 0, minor = 0, bugfix = 0;
  nlopt_version(&major, &minor, &bugfix);
  i.version = std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix);
  i.algorithms = {"barrier-lbfgs", "auglag-lbfgs", "slsqp"};
  return i;
}

std::unique_ptr<Backend> make_nlopt_backend() { return std::make_unique<NloptBackend>(); }

}  // namespace sm
