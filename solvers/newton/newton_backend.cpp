// Native back-end "newton": a primal log-barrier Newton method on the product of unit spheres for
// the one SphereProblem (eq. 8-10). Every iterate is strictly feasible, so every iterate is a
// valid map; the end state still goes through finalize_end_state (exact certificate).
//
// Method (the barrier model, its tangent coordinates and derivatives: newton_barrier.hpp).
//  - Unknowns: a tangent step per vertex (2 numbers in an orthonormal tangent basis), retraction
//    = normalisation, so the sphere constraints (eq. 9) hold exactly and have no multipliers.
//  - Barrier objective Phi_mu = f - mu sum_f log(s det_f - eps_w), on the problem's scaled rows
//    (s = orientation_scale); eps_w = eps_fraction unless the start violates it (below).
//  - Newton step: H p = -grad Phi_mu with H the Riemannian Hessian made positive definite: the
//    objective part (v_i . v0_i) I_2 clamped at 0, every face's 6x6 barrier block projected onto
//    the PSD cone, plus delta I (delta = regularization * mean diagonal; raised x100 and
//    refactored when the factorization fails). Sparse Cholesky (CHOLMOD supernodal, or Eigen's
//    SimplicialLDLT), symbolic analysis once.
//  - Line search that never leaves the feasible set: along v_i + t p_i (straight tangent steps)
//    det of a face is a cubic in t; t_max = min over faces of its first root of s det(t) = eps_w
//    (normalisation divides det by >= 1, so t_max bounds the feasible step from above and keeps
//    every det > 0 up to it: the map stays a degree-1 cover along the whole step). Start at
//    min(1, boundary_fraction * t_max), then Armijo backtracking on Phi_mu at the retracted
//    points; a trial point with some s det <= eps_w has Phi = +inf and is rejected.
//  - mu: mu_0 = mu_init, or "auto": mu_init_factor * |grad f| / |grad B| (balances the objective's
//    and the barrier's tangent gradients at the start). The iterate counts as centred for mu when
//    the Newton decrement lambda^2 = -grad Phi . p satisfies lambda^2 / 2 <= centering_tol * mu
//    (i.e. the decrement of Phi/mu, the self-concordant scaling, is below centering_tol), or
//    lambda^2 / 2 is at rounding level; the step is still taken, then
//    mu <- max(mu_final / 2, min(mu_factor * mu, mu^mu_power)) (Ipopt's monotone rule).
//  - Start below eps: if some face of the start has s det <= eps_fraction (but > 0) the barrier is
//    undefined there, so the working bound is eps_w = eps_start_fraction * min_f s det_f; after
//    every step it is raised to min(eps_fraction, eps_start_fraction * min_f s det_f) when that is
//    larger. The summary's message says so; if eps_w has not reached eps_fraction at the end the
//    status is Acceptable (the map is valid, but not every det >= eps).
//
// Stopping rule. Converged when, with eps_w = eps_fraction, the iterate is centred for mu and
//      m * mu <= tolerance * (1 + |f|)        (m = number of faces, tolerance = SolverOptions::tolerance)
// m * mu is the duality gap of the barrier problem's central point (lambda_f = mu / (s det_f -
// eps) are the multipliers of the orientation rows, with complementarity lambda_f * slack_f = mu
// each): for a convex problem it bounds f - f*, here it bounds the complementarity of the
// approximate KKT point. IterationLimit at max_iterations Newton steps, TimeLimit at
// time_limit_s (checked after every step). Failed when the factorization fails even with a large
// regularization or the line search fails 5 times in a row. A line search that makes no progress
// (rounding level) counts as centred; when that happens at the final mu the status is Acceptable.
#include "newton_backend.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#ifdef SM_NEWTON_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

#include "newton_barrier.hpp"

namespace sm {
namespace {

using Clock = std::chrono::steady_clock;
using SpMat = Eigen::SparseMatrix<double>;

// Sparse SPD solver with the symbolic analysis done once.
class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  virtual void analyze(const SpMat& lower) = 0;
  virtual bool factorize(const SpMat& lower) = 0;
  virtual void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
};

class LdltSolver : public LinearSolver {
 public:
  void analyze(const SpMat& A) override { s_.analyzePattern(A); }
  bool factorize(const SpMat& A) override {
    s_.factorize(A);
    if (s_.info() != Eigen::Success) return false;
    return (s_.vectorD().array() > 0).all();
  }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { x = s_.solve(b); }

 private:
  Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> s_;
};

#ifdef SM_NEWTON_HAVE_CHOLMOD
class CholmodSolver : public LinearSolver {
 public:
  CholmodSolver() { s_.cholmod().print = 0; }
  void analyze(const SpMat& A) override { s_.analyzePattern(A); }
  bool factorize(const SpMat& A) override {
    s_.factorize(A);
    return s_.info() == Eigen::Success;
  }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { x = s_.solve(b); }

 private:
  Eigen::CholmodSupernodalLLT<SpMat, Eigen::Lower> s_;
};
#endif

struct Options {
  std::string linear_solver, hessian;
  bool mu_auto = true;
  double mu_init = 0, mu_init_factor = 1, mu_factor = 0.2, mu_power = 1.5, centering_tol = 0.1;
  double regularization = 1e-10, armijo = 1e-4, backtrack = 0.5, boundary_fraction = 0.9;
  double eps_start_fraction = 0.5;
  int max_backtracks = 60, threads = 0;
};

double parse_double(const std::string& key, const std::string& v, double lo, double hi, bool lo_open) {
  size_t used = 0;
  double d = 0;
  try {
    d = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(d) || d > hi || d < lo || (lo_open && d == lo))
    throw std::invalid_argument("newton: invalid value '" + v + "' for option " + key);
  return d;
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

Options parse_options(const SolverOptions& so, std::vector<std::pair<std::string, std::string>>& used) {
  std::map<std::string, std::string> kv = {
#ifdef SM_NEWTON_HAVE_CHOLMOD
      {"linear_solver", "cholmod"},
#else
      {"linear_solver", "ldlt"},
#endif
      {"hessian", "exact_first"}, {"mu_init", "auto"},          {"mu_init_factor", "1"},      {"mu_factor", "0.2"},
      {"mu_power", "1.5"},          {"centering_tol", "0.1"},     {"regularization", "1e-10"},
      {"armijo", "0.0001"},         {"backtrack", "0.5"},         {"max_backtracks", "60"},
      {"boundary_fraction", "0.9"}, {"eps_start_fraction", "0.5"}, {"threads", "0"},
  };
  for (const auto& [k, v] : so.backend_options) {
    if (!kv.count(k)) throw std::invalid_argument("newton: unknown option '" + k + "'");
    kv[k] = v;
  }
  Options o;
  o.linear_solver = kv["linear_solver"];
  if (o.linear_solver != "ldlt"
#ifdef SM_NEWTON_HAVE_CHOLMOD
      && o.linear_solver != "cholmod"
#endif
  )
    throw std::invalid_argument("newton: invalid value '" + o.linear_solver + "' for option linear_solver");
  o.hessian = kv["hessian"];
  if (o.hessian != "exact_first" && o.hessian != "projected")
    throw std::invalid_argument("newton: invalid value '" + o.hessian + "' for option hessian");
  if (kv["mu_init"] == "auto") {
    o.mu_auto = true;
  } else {
    o.mu_auto = false;
    o.mu_init = parse_double("mu_init", kv["mu_init"], 0, 1e12, true);
  }
  o.mu_init_factor = parse_double("mu_init_factor", kv["mu_init_factor"], 0, 1e12, true);
  o.mu_factor = parse_double("mu_factor", kv["mu_factor"], 0, 0.99, true);
  o.mu_power = parse_double("mu_power", kv["mu_power"], 1, 2, false);
  o.centering_tol = parse_double("centering_tol", kv["centering_tol"], 0, 1e6, true);
  o.regularization = parse_double("regularization", kv["regularization"], 0, 1, false);
  o.armijo = parse_double("armijo", kv["armijo"], 0, 0.5, true);
  o.backtrack = parse_double("backtrack", kv["backtrack"], 0, 0.9, true);
  o.max_backtracks = static_cast<int>(parse_double("max_backtracks", kv["max_backtracks"], 1, 1000, false));
  o.boundary_fraction = parse_double("boundary_fraction", kv["boundary_fraction"], 0, 1, true);
  if (o.boundary_fraction >= 1) throw std::invalid_argument("newton: boundary_fraction must be < 1");
  o.eps_start_fraction = parse_double("eps_start_fraction", kv["eps_start_fraction"], 0, 1, true);
  if (o.eps_start_fraction >= 1) throw std::invalid_argument("newton: eps_start_fraction must be < 1");
  o.threads = static_cast<int>(parse_double("threads", kv["threads"], 0, 1024, false));
  for (const auto& [k, v] : kv) used.emplace_back(k, v);
  return o;
}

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

class NewtonBackend : public Backend {
 public:
  BackendInfo info() const override { return newton_backend_info(); }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "newton";
    const auto t0 = Clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    const Options opt = parse_options(options, sum.options_used);
    ThreadScope threads(opt.threads);

    const int n = problem.num_vertices(), m = problem.num_faces();
    sum.initial_objective = problem.objective(start.data());
    if (start.rows() != n) throw std::invalid_argument("newton: start has the wrong number of rows");

    // Refuse a start that is not a certified valid map.
    Points X0 = normalized_rows(start);
    const Certificate c0 = certify_sphere_map(problem.faces(), X0, options.certificate);
    if (!c0.valid) {
      sum.status = SolveStatus::InvalidStart;
      sum.native_status = "newton_invalid_start";
      sum.message = "the start is not a certified valid map; not solved";
      finalize_end_state(problem, start, nullptr, nullptr, options, sum);
      sum.time_s = elapsed();
      return sum;
    }

    newton::BarrierModel model(problem);
    ValidIterateTracker tracker(problem);
    const double eps = problem.eps_fraction();
    const double tol = options.tolerance;

    std::vector<double> x(X0.data(), X0.data() + 3 * n), y(3 * n), E(6 * n);
    std::vector<double> gf(2 * n), gb(2 * n), hf(n), hb(model.nnz()), hfp(n), hbp(model.nnz());
    Eigen::VectorXd g(2 * n), p(2 * n);
    SpMat H = model.pattern();

    // Working bound.
    double min_sdet = model.min_scaled_det(x.data());
    double eps_w = eps;
    const double start_min_sdet = min_sdet;
    if (!(min_sdet > eps)) eps_w = std::min(eps, opt.eps_start_fraction * min_sdet);
    const bool lowered = eps_w < eps;

    std::unique_ptr<LinearSolver> ls;
#ifdef SM_NEWTON_HAVE_CHOLMOD
    if (opt.linear_solver == "cholmod") ls = std::make_unique<CholmodSolver>();
#endif
    if (!ls) ls = std::make_unique<LdltSolver>();
    ls->analyze(H);

    auto violation = [&](double msd) { return std::max(0.0, eps - msd); };
    auto mu_final = [&](double f) { return tol * (1 + std::abs(f)) / m; };

    newton::tangent_bases(x.data(), n, E.data());
    model.derivatives(x.data(), E.data(), eps_w, false, gf.data(), gb.data(), hf.data(), hb.data());
    ++sum.hessian_evaluations, ++sum.jacobian_evaluations;
    bool projected_ready = false;
    double f = problem.objective(x.data());
    double mu;
    if (opt.mu_auto) {
      double nf = 0, nb = 0;
      for (int k = 0; k < 2 * n; ++k) nf += gf[k] * gf[k], nb += gb[k] * gb[k];
      mu = nb > 0 ? opt.mu_init_factor * std::sqrt(nf / nb) : 0;
      mu = std::max(mu, 0.5 * mu_final(f));
    } else {
      mu = opt.mu_init;
    }
    double phi = model.value(x.data(), mu, eps_w);
    ++sum.objective_evaluations, ++sum.constraint_evaluations;
    tracker.offer(x.data());

    double reg_scale = opt.regularization;
    int ls_fail_streak = 0, outer = 0, refactor = 0, factorizations = 0;
    int exact_steps = 0, exact_failed = 0, projected_steps = 0;
    double t_deriv = 0, t_fact = 0, t_proj = 0, t_ls = 0;
    bool stalled_at_final = false;
    std::string native = "newton_failed", why;
    SolveStatus status = SolveStatus::Failed;

    auto record = [&](double msd) {
      IterationRecord r;
      r.iteration = sum.iterations;
      r.objective = f;
      r.constraint_violation = violation(msd);
      r.mu = mu;
      r.time_s = elapsed();
      if (options.keep_trace) sum.trace.push_back(r);
      if (options.progress) options.progress(r);
    };
    record(min_sdet);

    // Assembles H = diag(hf) + mu * hb + delta I and factorizes it; for the projected Hessian the
    // regularization is raised until the factorization succeeds.
    auto factor = [&](const std::vector<double>& hfv, const std::vector<double>& hbv, bool escalate) {
      const auto tf = Clock::now();
      double* hv = H.valuePtr();
      const int nnz = model.nnz();
      double diag_sum = 0;
      for (int k = 0; k < nnz; ++k) hv[k] = mu * hbv[k];
      for (int i = 0; i < n; ++i) {
        const auto& dp = model.diagonal_positions(i);
        hv[dp[0]] += hfv[i], hv[dp[2]] += hfv[i];
        diag_sum += std::abs(hv[dp[0]]) + std::abs(hv[dp[2]]);
      }
      const double mean_diag = std::max(diag_sum / (2 * n), 1e-300);
      bool ok = false;
      double delta_in = 0;  // regularization currently on the diagonal
      for (int attempt = 0; attempt < (escalate ? 12 : 1) && !ok; ++attempt) {
        const double delta = std::max(reg_scale * mean_diag, 1e-14);
        for (int i = 0; i < n; ++i) {
          const auto& dp = model.diagonal_positions(i);
          hv[dp[0]] += delta - delta_in, hv[dp[2]] += delta - delta_in;
        }
        delta_in = delta;
        ok = ls->factorize(H);
        ++factorizations;
        if (!ok && escalate) {
          reg_scale = std::max(reg_scale * 100, 1e-12);
          ++refactor;
        }
      }
      if (ok && escalate) reg_scale = std::max(opt.regularization, reg_scale / 10);
      t_fact += std::chrono::duration<double>(Clock::now() - tf).count();
      return ok;
    };

    for (;;) {
      // Newton system at x for (mu, eps_w): the exact Hessian when it is positive definite
      // (hessian = exact_first), else the PSD-projected one.
      for (int k = 0; k < 2 * n; ++k) g[k] = gf[k] + mu * gb[k];
      bool ok = false;
      if (opt.hessian == "exact_first") {
        ok = factor(hf, hb, false);
        if (ok) ++exact_steps;
        else ++exact_failed;
      }
      if (!ok) {
        if (!projected_ready) {
          const auto tp = Clock::now();
          model.projected(hf.data(), hfp.data(), hbp.data());
          projected_ready = true;
          t_proj += std::chrono::duration<double>(Clock::now() - tp).count();
        }
        ok = factor(hfp, hbp, true);
        if (ok) ++projected_steps;
      }
      if (!ok) {
        native = "newton_factorization_failed";
        why = "the Newton matrix could not be factorized even with regularization " + fmt(reg_scale);
        status = SolveStatus::Failed;
        break;
      }
      ls->solve(-g, p);
      const double lam2 = -g.dot(p);
      if (!std::isfinite(lam2)) {
        native = "newton_nonfinite_step";
        why = "the Newton step is not finite";
        status = SolveStatus::Failed;
        break;
      }
      const bool centred =
          lam2 / 2 <= opt.centering_tol * mu || lam2 / 2 <= 1e-15 * (1 + std::abs(phi)) || lam2 <= 0;

      // Feasible line search.
      bool accepted = false;
      double f_new = f, msd_new = min_sdet, phi_new = phi;
      const auto tl = Clock::now();
      if (lam2 > 0) {
        const double t_cap = 1.0 / opt.boundary_fraction;
        const double tmax = model.max_step(x.data(), E.data(), p.data(), eps_w, t_cap);
        double t = std::min(1.0, opt.boundary_fraction * tmax);
        for (int b = 0; b < opt.max_backtracks && t > 0; ++b) {
          newton::retract(x.data(), E.data(), p.data(), t, n, y.data());
          phi_new = model.value(y.data(), mu, eps_w, &f_new, &msd_new);
          ++sum.objective_evaluations, ++sum.constraint_evaluations;
          if (phi_new <= phi - opt.armijo * t * lam2 + 1e-14 * std::abs(phi)) {
            accepted = true;
            break;
          }
          t *= opt.backtrack;
        }
      }
      t_ls += std::chrono::duration<double>(Clock::now() - tl).count();
      if (accepted) {
        x.swap(y);
        phi = phi_new, f = f_new, min_sdet = msd_new;
        ++sum.iterations;
        ls_fail_streak = 0;
        tracker.offer(x.data());
        record(min_sdet);
      } else if (lam2 > 0) {
        ++ls_fail_streak;
      }
      if (ls_fail_streak >= 5) {
        native = "newton_line_search_failed";
        why = "the line search failed 5 times in a row";
        status = SolveStatus::Failed;
        break;
      }

      // Raise the working bound towards eps_fraction.
      bool fn_changed = false;
      if (eps_w < eps) {
        const double e2 = std::min(eps, opt.eps_start_fraction * min_sdet);
        if (e2 > eps_w) eps_w = e2, fn_changed = true;
      }
      // Centred (or no progress possible): stop or decrease mu.
      const bool done_mu = centred || (!accepted && lam2 > 0);
      if (done_mu) {
        const bool gap_ok = m * mu <= tol * (1 + std::abs(f));
        if (gap_ok && eps_w >= eps) {
          if (centred) {
            native = "newton_converged";
            status = SolveStatus::Converged;
          } else {
            native = "newton_stalled_at_final_mu";
            status = SolveStatus::Acceptable;
            stalled_at_final = true;
          }
          break;
        }
        if (gap_ok && !fn_changed) {  // eps_w < eps and it can no longer be raised
          native = "newton_converged_lowered_eps";
          status = SolveStatus::Acceptable;
          break;
        }
        const double mu_new = std::max(0.5 * mu_final(f), std::min(opt.mu_factor * mu, std::pow(mu, opt.mu_power)));
        if (mu_new < mu) mu = mu_new, fn_changed = true, ++outer;
      }
      if (fn_changed) {
        phi = model.value(x.data(), mu, eps_w);
        ++sum.objective_evaluations, ++sum.constraint_evaluations;
      }
      if (sum.iterations >= options.max_iterations) {
        native = "newton_iteration_limit";
        status = SolveStatus::IterationLimit;
        break;
      }
      if (options.time_limit_s > 0 && elapsed() > options.time_limit_s) {
        native = "newton_time_limit";
        status = SolveStatus::TimeLimit;
        break;
      }
      if (accepted || fn_changed) {
        newton::tangent_bases(x.data(), n, E.data());
        const auto td = Clock::now();
        model.derivatives(x.data(), E.data(), eps_w, false, gf.data(), gb.data(), hf.data(), hb.data());
        t_deriv += std::chrono::duration<double>(Clock::now() - td).count();
        ++sum.hessian_evaluations, ++sum.jacobian_evaluations;
        projected_ready = false;
      }
    }

    if (status == SolveStatus::Converged && lowered && eps_w < eps) status = SolveStatus::Acceptable;
    sum.status = status;
    sum.native_status = native;
    std::ostringstream msg;
    msg << native << ": " << sum.iterations << " Newton steps, " << outer << " mu updates, final mu " << fmt(mu)
        << ", gap bound m*mu = " << fmt(m * mu);
    if (!why.empty()) msg << "; " << why;
    msg << "; Hessian: exact " << exact_steps << " times, projected " << projected_steps << " times ("
        << exact_failed << " exact factorizations failed), " << factorizations << " factorizations";
    if (refactor > 0) msg << ", regularization raised " << refactor << " times";
    msg << "; time: derivatives " << fmt(t_deriv) << " s, projection " << fmt(t_proj) << " s, factorization "
        << fmt(t_fact) << " s, line search " << fmt(t_ls) << " s";
    if (stalled_at_final) msg << "; the line search made no progress at the final mu";
    if (lowered)
      msg << "; the start had min scaled det " << fmt(start_min_sdet) << " <= eps_fraction " << fmt(eps)
          << ", so the working bound started at " << fmt(opt.eps_start_fraction * start_min_sdet)
          << (eps_w >= eps ? " and was raised back to eps_fraction"
                           : " and could only be raised to " + fmt(eps_w) + " (not every det >= eps)");
    sum.message = msg.str();
    sum.solver_objective = f;
    sum.final_constraint_violation = violation(min_sdet);
    finalize_end_state(problem, start, x.data(), &tracker, options, sum);
    if (sum.end_state != EndState::FinalIterate)
      sum.message += std::string("; its final point is not a valid map, returned: ") + to_string(sum.end_state);
    sum.time_s = elapsed();
    return sum;
  }

};

}  // namespace

BackendInfo newton_backend_info() {
  return {"newton",
          "native primal log-barrier Newton on the product of spheres (PSD-projected face Hessians, sparse "
          "Cholesky, feasible line search); every iterate valid",
          true, true, false, true};
}

std::unique_ptr<Backend> make_newton_backend() { return std::make_unique<NewtonBackend>(); }

}  // namespace sm
