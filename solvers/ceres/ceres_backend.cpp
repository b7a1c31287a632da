// Ceres adapter of SphereProblem ("ceres"; options_used constraint_mode=barrier).
//
// Formulation. Ceres minimises 1/2 sum rho_k(||r_k||^2) over parameter blocks with manifolds and
// bounds, and nothing else, so:
//  - sphere (eq. 9): every vertex is a parameter block of size 3 on ceres::SphereManifold<3>; the
//    start is normalised, and the manifold's Plus keeps |v_i| = 1 at every iterate.
//  - objective (eq. 8): on the sphere sum_i (1 - v0_i . v_i) = 1/2 sum_i |v_i - v0_i|^2, so one
//    residual block per vertex, r_i = v_i - v0_i (3 residuals, Jacobian I): the cost of these
//    blocks IS the problem's objective, exactly.
//  - orientation (eq. 10): one residual per face (ceres::SizedCostFunction<1,3,3,3>, analytic
//    Jacobian), q_f = t0 - t_f for t_f < t0 (else 0), t_f = s det(v_a, v_b, v_c) - e_f
//    (s = orientation_scale, e_f = eps_fraction, lower for a start below it, see below), with a
//    loss function that makes its cost the thresholded log barrier
//        1/2 rho(q^2) = mu w phi(t),   phi(t) = log(t0/t) + t/t0 - 1 (t < t0),  0 (t >= t0),
//    (t0 = "threshold", 1 = the mean face; w = rows per face, the paper mode's three identical rows
//    count three times). The residual is linear in t, and Ceres's loss corrector uses rho' +
//    2 z rho'' = mu w phi''(t), so the barrier's curvature along ddet is exact; the residual
//    sqrt(2 mu w) phi(t) would have had Gauss-Newton curvature too small by 1 + log(t0/t), which
//    made the trust region crawl (measured: 10x the iterations). Evaluate returns false when
//    t <= 0, so a step that would cross the bound (a fortiori flip a face) is rejected and the
//    trust region shrinks: every accepted iterate has every s det > e_f > 0.
//  - trust region: DOGLEG (traditional) by default; Levenberg-Marquardt (option
//    trust_region_strategy) shrinks its radius much harder after a rejected step and took 7x the
//    iterations. Linear solver SPARSE_NORMAL_CHOLESKY with SuiteSparse (Eigen's sparse Cholesky
//    when this Ceres lacks SuiteSparse).
//  - continuation: rounds at mu = mu_init, mu_init * mu_factor, ... down to mu_final ("auto" =
//    tolerance * (1 + |f(start)|) / |F|, as the other barrier back-ends); each round warm-starts
//    from the last (point and trust-region radius) and runs to Ceres's convergence tests with the
//    tolerances set explicitly (function_tolerance at mu_final, round_function_tolerance before,
//    gradient_tolerance, parameter_tolerance; Ceres's defaults stop early).
//  - a start face with 0 < s det <= eps_fraction gets e_f = min(eps_fraction, s det / 2), raised
//    to min(eps_fraction, s det / 2) after every round. While some e_f < eps the rounds are
//    restoration rounds (at most max_restoration_rounds): mu is held, and raised by 1 / mu_factor
//    when the gap to eps did not halve (the barrier is then too weak to push those faces up). If
//    some e_f is still below eps at the end the status is Acceptable (a valid map, not every
//    det >= eps). A start that is not certified valid is refused (InvalidStart): the barrier is
//    undefined at a flipped face.
// Counting: iterations = Ceres's successful + unsuccessful steps, summed over rounds;
// max_iterations bounds that sum (IterationLimit). The iteration callback records the trace
// (objective = the problem's objective at the current iterate), calls progress, offers every
// accepted iterate to the ValidIterateTracker and enforces time_limit_s (TimeLimit). The end
// state goes through finalize_end_state.
#include "ceres_backend.hpp"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "backend_options.hpp"
#include "timing.hpp"

namespace sm {
namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double v) { return BackendOptionReader::format(v); }

struct Config {
  double mu_init = 1e-2;
  double mu_final = 0;  // auto
  double mu_factor = 0.1;
  double threshold = 1.0;
  int max_restoration_rounds = 8;
  double function_tolerance = 1e-12;        // the round at mu_final
  double round_function_tolerance = 1e-8;   // intermediate rounds
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
  int num_threads = 0;  // 0: hardware concurrency
  std::string linear_solver = "sparse_normal_cholesky";
  std::string strategy = "dogleg";
};


// The shared barrier state every face residual reads (Ceres may evaluate in several threads;
// only the solve loop writes, between rounds).
struct BarrierState {
  double mu = 0;
  double weight = 1;      // rows per face
  double t0 = 1;          // threshold
  double s = 1;           // orientation scale
  std::vector<double> e;  // per-face bound on s det (eps_fraction, or lower for a start below it)
};

// Residual of face f: q = t0 - t for t < t0, else 0, with t = s det(v_a, v_b, v_c) - e_f; linear in
// t, so Gauss-Newton is exact along dt. Returns false when t <= 0: the step is rejected.
class FaceBarrier final : public ceres::SizedCostFunction<1, 3, 3, 3> {
 public:
  FaceBarrier(const BarrierState* st, int face) : st_(st), f_(face) {}
  bool Evaluate(double const* const* p, double* residual, double** jac) const override {
    const double *a = p[0], *b = p[1], *c = p[2];
    const double t = st_->s * det3(a, b, c) - st_->e[f_];
    if (!(t > 0)) return false;  // the step would cross the bound: rejected
    const double t0 = st_->t0;
    const bool active = t < t0;
    residual[0] = active ? t0 - t : 0.0;
    if (jac) {
      const double k = active ? -st_->s : 0.0;
      if (jac[0]) {
        jac[0][0] = k * (b[1] * c[2] - b[2] * c[1]);
        jac[0][1] = k * (b[2] * c[0] - b[0] * c[2]);
        jac[0][2] = k * (b[0] * c[1] - b[1] * c[0]);
      }
      if (jac[1]) {
        jac[1][0] = k * (c[1] * a[2] - c[2] * a[1]);
        jac[1][1] = k * (c[2] * a[0] - c[0] * a[2]);
        jac[1][2] = k * (c[0] * a[1] - c[1] * a[0]);
      }
      if (jac[2]) {
        jac[2][0] = k * (a[1] * b[2] - a[2] * b[1]);
        jac[2][1] = k * (a[2] * b[0] - a[0] * b[2]);
        jac[2][2] = k * (a[0] * b[1] - a[1] * b[0]);
      }
    }
    return true;
  }

 private:
  const BarrierState* st_;
  int f_;
};

// The barrier as a Ceres loss of the face residual q = t0 - t (z = q^2): rho(z) = 2 mu w phi(t0 - q)
// with phi(t) = log(t0/t) + t/t0 - 1 = -log(1 - q/t0) - q/t0, so 1/2 rho = mu w phi(t):
//   rho'(z)  = mu w / (t t0)        (> 0),
//   rho''(z) = mu w / (2 t0 t^2 q)  (> 0).
// Ceres's corrector then uses rho' + 2 z rho'' = mu w / t^2 = d2(mu w phi)/dt2 along dt: the
// barrier's curvature is exact, not the Gauss-Newton underestimate (by 1 + log(t0/t)) that the
// residual sqrt(2 mu w) phi would get.
class BarrierLoss final : public ceres::LossFunction {
 public:
  explicit BarrierLoss(const BarrierState* st) : st_(st) {}
  void Evaluate(double z, double rho[3]) const override {
    const double t0 = st_->t0, k = st_->mu * st_->weight;
    const double q = std::sqrt(std::max(z, 0.0));
    const double t = t0 - q;
    if (!(t > 0)) {  // not reached: the residual rejects such points first
      rho[0] = std::numeric_limits<double>::max();
      rho[1] = 1, rho[2] = 0;
      return;
    }
    const double x = q / t0;
    rho[0] = 2 * k * (-std::log1p(-x) - x);
    rho[1] = k / (t * t0);
    rho[2] = q > 0 ? k / (2 * t0 * t * t * q) : 0.0;
  }

 private:
  const BarrierState* st_;
};

// r = v - v0 (3 residuals), Jacobian I.
class TargetResidual final : public ceres::SizedCostFunction<3, 3> {
 public:
  explicit TargetResidual(const double* v0) : v0_{v0[0], v0[1], v0[2]} {}
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    for (int k = 0; k < 3; ++k) r[k] = p[0][k] - v0_[k];
    if (jac && jac[0]) {
      std::fill(jac[0], jac[0] + 9, 0.0);
      jac[0][0] = jac[0][4] = jac[0][8] = 1.0;
    }
    return true;
  }

 private:
  double v0_[3];
};

class Callback final : public ceres::IterationCallback {
 public:
  Callback(const SphereProblem& p, const SolverOptions& o, SolverSummary& sum, ValidIterateTracker& tracker,
           const std::vector<double>& x, const BarrierState& st, Clock::time_point t0)
      : p_(p), o_(o), sum_(sum), tracker_(tracker), x_(x), st_(st), t0_(t0), d_(p.num_faces()) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& it) override {
    const bool first = it.iteration == 0;
    if (!first) radius_ = it.trust_region_radius;
    if (!first) ++sum_.iterations;
    if (!first || !recorded_start_) {
      recorded_start_ = true;
      if (it.step_is_successful) tracker_.offer(x_.data());
      p_.face_dets(x_.data(), d_.data());
      const double min_sd = p_.orientation_scale() * *std::min_element(d_.begin(), d_.end());
      IterationRecord r;
      r.iteration = sum_.iterations;
      r.objective = p_.objective(x_.data());
      r.constraint_violation = std::max(0.0, p_.eps_fraction() - min_sd);
      r.mu = st_.mu;
      r.time_s = elapsed();
      if (o_.keep_trace) sum_.trace.push_back(r);
      if (o_.progress && o_.progress(r) == ProgressAction::Stop) {
        caller_stop_ = true;
        return ceres::SOLVER_TERMINATE_SUCCESSFULLY;  // the current iterate is kept
      }
    }
    if (o_.time_limit_s > 0 && elapsed() > o_.time_limit_s) {
      time_hit_ = true;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool time_hit() const { return time_hit_; }
  bool caller_stop() const { return caller_stop_; }
  double last_radius() const { return radius_; }
  double elapsed() const { return seconds_since(t0_); }

 private:
  const SphereProblem& p_;
  const SolverOptions& o_;
  SolverSummary& sum_;
  ValidIterateTracker& tracker_;
  const std::vector<double>& x_;
  const BarrierState& st_;
  Clock::time_point t0_;
  std::vector<double> d_;
  bool recorded_start_ = false, time_hit_ = false, caller_stop_ = false;
  double radius_ = 0;
};

class CeresBackend : public Backend {
 public:
  BackendInfo info() const override { return ceres_backend_info(); }
  std::string validate(const SolverOptions& options) const override {
    return refusal_of([&] {
      std::vector<std::pair<std::string, std::string>> used;
      const Config c = parse_config(nullptr, options, 0, used);
      if (std::string why; !solver_options(c).IsValid(&why))
        throw std::invalid_argument("ceres: options refused by Ceres: " + why);
    });
  }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "ceres";
    const auto t0 = Clock::now();
    const int n = problem.num_vertices(), m = problem.num_faces();
    if (start.rows() != n) throw std::invalid_argument("ceres: start has the wrong number of rows");
    sum.initial_objective = problem.objective(start.data());
    const Config c = parse_config(&problem, options, sum.initial_objective, sum.options_used);
    auto elapsed = [&] { return seconds_since(t0); };

    const Points X0 = normalized_rows(start);
    const Certificate c0 = certify_sphere_map(problem.faces(), X0, options.certificate);
    std::vector<double> x(X0.data(), X0.data() + X0.size());
    BarrierState st;
    st.s = problem.orientation_scale();
    st.t0 = c.threshold;
    st.weight = problem.rows_per_face();
    const double eps = problem.eps_fraction();
    st.e.assign(m, eps);
    std::vector<double> d(m);
    // Per-face bounds: e_f = min(eps, s det_f / 2) where the current point is below eps, never
    // lowered; returns the number of faces whose bound is still below eps.
    auto raise_bounds = [&](bool first) {
      problem.face_dets(x.data(), d.data());
      int below = 0;
      for (int f = 0; f < m; ++f) {
        const double sd = st.s * d[f], e = std::min(eps, 0.5 * sd);
        st.e[f] = first ? e : std::max(st.e[f], e);
        below += st.e[f] < eps;
      }
      return below;
    };
    int below = raise_bounds(true);
    const int below_start = below;
    const double min_sd0 = st.s * *std::min_element(d.begin(), d.end());
    if (!c0.valid || !(min_sd0 > 0)) {
      sum.status = SolveStatus::InvalidStart;
      sum.native_status = "ceres_invalid_start";
      sum.message = c0.valid ? "a face of the start has floating-point det <= 0; the barrier is undefined: not solved"
                             : "the start is not a certified valid map (the barrier is undefined at a flipped face); "
                               "not solved";
      finalize_end_state(problem, start, nullptr, nullptr, options, sum);
      sum.time_s = elapsed();
      return sum;
    }

    ceres::Problem::Options po;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::SphereManifold<3> sphere;
    BarrierLoss loss(&st);
    ceres::Problem cp(po);
    const double* v0 = problem.target().data();
    for (int i = 0; i < n; ++i) {
      cp.AddParameterBlock(&x[3 * i], 3, &sphere);
      cp.AddResidualBlock(new TargetResidual(v0 + 3 * i), nullptr, &x[3 * i]);
    }
    const Faces& F = problem.faces();
    for (int f = 0; f < m; ++f)
      cp.AddResidualBlock(new FaceBarrier(&st, f), &loss, &x[3 * F(f, 0)], &x[3 * F(f, 1)], &x[3 * F(f, 2)]);

    ValidIterateTracker tracker(problem);
    Callback cb(problem, options, sum, tracker, x, st, t0);

    ceres::Solver::Options so = solver_options(c);
    so.callbacks.push_back(&cb);
    sum.options_used.emplace_back("sparse_linear_algebra_library",
                                  c.linear_solver == "sparse_normal_cholesky"
                                      ? ceres::SparseLinearAlgebraLibraryTypeToString(so.sparse_linear_algebra_library_type)
                                      : "none");
    sum.options_used.emplace_back("num_threads_used", std::to_string(so.num_threads));
    // a combination of options that Ceres refuses (e.g. dogleg with cgnr) is a bad option, found
    // before any work (validate), not a failed solve
    if (std::string why; !so.IsValid(&why)) throw std::invalid_argument("ceres: options refused by Ceres: " + why);

    double mu = c.mu_init;
    int rounds = 0, restoration_rounds = 0;
    bool budget_hit = false, failed = false, converged_last = false;
    std::string native = "NOT_RUN", ceres_msg;
    std::vector<double> x_round;
    double gap = eps - *std::min_element(st.e.begin(), st.e.end());
    for (;;) {
      const bool final_round = mu <= c.mu_final * (1 + 1e-12);
      st.mu = mu;
      if (cb.caller_stop()) break;
      const int left = options.max_iterations - sum.iterations;
      if (left <= 0) {
        budget_hit = true;
        break;
      }
      so.max_num_iterations = left;
      so.function_tolerance = final_round ? c.function_tolerance : c.round_function_tolerance;
      // Warm start the trust region too: the last round's radius (x4) instead of Ceres's 1e4, which
      // would first be shrunk by a run of rejected (boundary-crossing) steps.
      if (cb.last_radius() > 0) so.initial_trust_region_radius = std::min(1e4, 4 * cb.last_radius());
      if (options.time_limit_s > 0) so.max_solver_time_in_seconds = std::max(0.0, options.time_limit_s - elapsed());
      x_round = x;
      ceres::Solver::Summary cs;
      const int iterations_before = sum.iterations;
      const double round_t0 = elapsed();
      ceres::Solve(so, &cp, &cs);
      ++rounds;
      sum.phases.push_back({"round", sum.iterations - iterations_before, elapsed() - round_t0,
                            {{"mu", mu}, {"restoration", below > 0 ? 1.0 : 0.0},
                             {"residual_evaluations", double(cs.num_residual_evaluations)},
                             {"jacobian_evaluations", double(cs.num_jacobian_evaluations)},
                             {"final_cost", cs.final_cost}}});
      sum.objective_evaluations += cs.num_residual_evaluations;
      sum.jacobian_evaluations += cs.num_jacobian_evaluations;
      native = ceres::TerminationTypeToString(cs.termination_type);
      ceres_msg = cs.message;
      if (cs.termination_type == ceres::FAILURE || cs.termination_type == ceres::USER_FAILURE) {
        // Ceres does not promise the parameter blocks then: fall back to the round's start.
        if (!std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); })) x = x_round;
        failed = true;
        break;
      }
      if (cb.caller_stop()) break;
      if (cb.time_hit() || (cs.termination_type == ceres::NO_CONVERGENCE && options.time_limit_s > 0 &&
                            elapsed() >= options.time_limit_s))
        break;
      if (cs.termination_type == ceres::NO_CONVERGENCE) {
        budget_hit = true;
        break;
      }
      below = raise_bounds(false);
      if (below > 0 && restoration_rounds < c.max_restoration_rounds) {
        // Restoration: some bound is still below eps. Hold mu while raising the bounds helps;
        // when it stalls the barrier is too weak to push those faces up: mu <- mu / mu_factor.
        const double g = eps - *std::min_element(st.e.begin(), st.e.end());
        if (g > 0.5 * gap) mu = std::min(mu / c.mu_factor, c.mu_init / std::pow(c.mu_factor, 3));
        gap = g;
        ++restoration_rounds;
        continue;
      }
      if (final_round) {
        converged_last = true;
        break;
      }
      mu = std::max(c.mu_final, mu * c.mu_factor);
    }
    sum.constraint_evaluations = sum.objective_evaluations;
    sum.native_status = native;

    problem.face_dets(x.data(), d.data());
    const double min_sd = st.s * *std::min_element(d.begin(), d.end());
    const bool at_eps = below == 0 && min_sd >= eps;
    std::ostringstream msg;
    msg << "Ceres trust-region barrier: " << rounds << " rounds, last mu " << fmt(mu) << ", " << native << ": " << ceres_msg;
    const bool time_hit = cb.time_hit() || (options.time_limit_s > 0 && elapsed() >= options.time_limit_s && !converged_last);
    if (failed) {
      sum.status = SolveStatus::Failed;
    } else if (cb.caller_stop()) {
      sum.status = SolveStatus::Stopped;
      msg << "; stopped by the caller";
    } else if (time_hit) {
      sum.status = SolveStatus::TimeLimit;
      sum.limit = SolveLimit::Time, sum.limit_value = options.time_limit_s;
    } else if (budget_hit) {
      sum.status = SolveStatus::IterationLimit;
      sum.limit = SolveLimit::Iterations, sum.limit_value = options.max_iterations;
    } else {
      sum.status = at_eps ? SolveStatus::Converged : SolveStatus::Acceptable;
    }
    if (below_start > 0)
      msg << "; " << below_start << " faces of the start were below eps: " << restoration_rounds
          << " restoration rounds";
    if (!at_eps)
      msg << "; " << below << " faces still have a bound below eps (min s det " << fmt(min_sd) << ")";
    sum.message = msg.str();
    sum.options_used.emplace_back("rounds_run", std::to_string(rounds));

    sum.final_constraint_violation = std::max(0.0, eps - min_sd);
    sum.solver_objective = problem.objective(x.data());
    tracker.offer(x.data());
    finalize_end_state(problem, start, x.data(), &tracker, options, sum);
    if (sum.end_state != EndState::FinalIterate)
      sum.message += std::string("; its final point is not a valid map, returned: ") + to_string(sum.end_state);
    sum.time_s = elapsed();
    return sum;
  }

 private:
  // p == nullptr (validate): the options alone; mu_final "auto" is resolved with the problem only.
  static Config parse_config(const SphereProblem* p, const SolverOptions& o, double f0,
                             std::vector<std::pair<std::string, std::string>>& used) {
    Config c;
    BackendOptionReader r("ceres", o.backend_options);
    r.record("constraint_mode", "barrier");
    c.mu_init = r.number("mu_init", c.mu_init, 1e-300, 1e10);
    const std::optional<double> mu_final = r.number_or_auto("mu_final", 1e-300, 1e10);
    c.mu_final = std::min(c.mu_init, mu_final.value_or(p ? o.tolerance * (1 + std::abs(f0)) / p->num_faces() : c.mu_init));
    r.record("mu_final", (mu_final ? "" : "auto=") + BackendOptionReader::format(c.mu_final));
    c.mu_factor = r.number("mu_factor", c.mu_factor, 1e-6, 0.99);
    c.threshold = r.number("threshold", c.threshold, 1e-12, 1e6);
    c.max_restoration_rounds = static_cast<int>(r.integer("max_restoration_rounds", c.max_restoration_rounds, 0, 1000));
    c.function_tolerance = r.number("function_tolerance", c.function_tolerance, 0, 1);
    c.round_function_tolerance = r.number("round_function_tolerance", c.round_function_tolerance, 0, 1);
    c.gradient_tolerance = r.number("gradient_tolerance", c.gradient_tolerance, 0, 1);
    c.parameter_tolerance = r.number("parameter_tolerance", c.parameter_tolerance, 0, 1);
    c.num_threads = static_cast<int>(r.integer("num_threads", c.num_threads, 0, 1024));
    c.linear_solver = r.choice("linear_solver", c.linear_solver, {"sparse_normal_cholesky", "cgnr"});
    c.strategy = r.choice("trust_region_strategy", c.strategy, {"dogleg", "levenberg_marquardt"});
    r.finish();
    used.insert(used.end(), r.used().begin(), r.used().end());
    return c;
  }

  // Ceres' options for c (without the callback).
  static ceres::Solver::Options solver_options(const Config& c) {
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = c.strategy == "dogleg" ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
    so.dogleg_type = ceres::TRADITIONAL_DOGLEG;
    if (c.linear_solver == "sparse_normal_cholesky") {
      so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      so.sparse_linear_algebra_library_type =
          ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE
                                                                                : ceres::EIGEN_SPARSE;
    } else {
      so.linear_solver_type = ceres::CGNR;
    }
    so.function_tolerance = c.function_tolerance;
    so.gradient_tolerance = c.gradient_tolerance;
    so.parameter_tolerance = c.parameter_tolerance;
    so.num_threads = c.num_threads > 0 ? c.num_threads : std::max(1u, std::thread::hardware_concurrency());
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.update_state_every_iteration = true;
    return so;
  }
};

}  // namespace

BackendInfo ceres_backend_info() {
  BackendInfo i{"ceres",
          "Ceres trust region (dogleg, sparse normal Cholesky): vertices on SphereManifold<3>, per-face barrier residuals "
          "that reject steps crossing det = eps (accepted iterates keep every det > 0), continuation on mu",
          false, true, false, false};
  i.version = CERES_VERSION_STRING;
  return i;
}

std::unique_ptr<Backend> make_ceres_backend() { return std::make_unique<CeresBackend>(); }

}  // namespace sm
