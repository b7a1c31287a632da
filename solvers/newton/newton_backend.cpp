// Native back-end "newton": a log-barrier Newton method on the product of unit spheres for the
// one SphereProblem (eq. 8-10). Every iterate is strictly feasible, so every iterate is a valid
// map; the end state still goes through finalize_end_state (exact certificate), and every
// iterate is offered to the ValidIterateTracker.
//
// Method (the barrier model, tangent coordinates and derivatives: newton_barrier.hpp).
//  - Unknowns: a tangent step per vertex (2 numbers in an orthonormal tangent basis), retraction
//    = normalisation: the sphere constraints (eq. 9) hold exactly and have no multipliers.
//  - Barrier objective Phi_mu = f - mu sum_f log(s det_f - eps_w) on the problem's scaled rows
//    (s = orientation_scale, eps_w = eps_fraction unless the start violates it, see below); one
//    barrier term per face in both ConstraintModes.
//  - Newton system H p = -grad Phi_mu (Riemannian gradient and Hessian, derivatives checked
//    against finite differences in tests/test_newton.cpp). H, by phase:
//     * first mu level (projected_levels = 1): every face's 6x6 barrier block projected onto the
//       PSD cone (Eigen::SelfAdjointEigenSolver) and the objective part (v_i . v0_i) I_2 clamped
//       at 0: robust far from the solution, where the barrier's det Hessians are strongly
//       indefinite;
//     * afterwards, with dual = on (the default): the primal-dual Hessian (below);
//     * afterwards, with dual = off (hessian = capped): the exact Hessian, except that a face much nearer its bound
//       than the central path puts it (mu / slack > curvature_cap x its multiplier mu / slack at
//       the last centred point) has the negative part of its curvature weighted by that cap;
//       made positive definite by an inertia correction delta * sigma * I as in Ipopt (sigma = the
//       objective's mean curvature; delta = regularization first, after a corrected step
//       delta_last / correction_decay, on failure raised x100 from the minimum then x8, up to
//       max_correction); if that fails, or the step is not a descent direction, the projected
//       matrix (with more regularization if needed).
//    The exact Hessian alone converges quadratically at the end, the projected one only
//    linearly; the per-face projection keeps the negative curvature of distant faces from
//    forcing a global shift early on.
//    The projected phase also ends after projected_max_steps steps (it converges only linearly: on
//    cow-2904 it took 124 steps before the switch rule fired).
//  - Primal-dual Hessian (dual = on). Profiling the iteration count (bunny-1839: 151 steps) showed
//    that most steps were taken with a large inertia correction (delta up to 500 sigma, decaying
//    /3 per step over ~15 steps, again and again): the primal barrier Hessian weights face f's
//    curvature by mu / c_f and mu / c_f^2, which after a decrease of mu, or off the central path,
//    are poor estimates of the multipliers (a face whose slack must shrink 10x carries a 10x too
//    small weight, a face far too near its bound a huge one). As in Ipopt the multipliers are
//    separate variables z_f: the Newton step of the perturbed KKT system
//       grad f - sum z_f grad c_f = 0,   z_f c_f = mu
//    with dz eliminated is  [Hf + sum_f (z_f K_f + z_f / c_f G_f G_f^T)] p = -grad Phi_mu  (the
//    same right-hand side: p is a descent direction of Phi_mu whenever the matrix is positive
//    definite, so the line search on Phi_mu is unchanged), and after the primal step t p:
//       dz_f = mu / c_f - z_f - (z_f / c_f) t G_f . p,  z <- z + a_z dz  (a_z: fraction to the
//    boundary dual_tau), then z_f is clamped to [1 / dual_kappa, dual_kappa] x mu / c_f (Ipopt's
//    kappa_Sigma safeguard, here 10 by default). z starts at mu / c. The curvature cap and the
//    predictor are not used (z carries the previous level's multipliers into the new one, which
//    is what the predictor did). Measured with the other new defaults (centering_tol 1,
//    projected_max_steps 40, kkt_tol 1): bunny-1839 151 -> 87 steps, spot-2930 86 -> 52,
//    frog-9555 146 -> 95, cow-2904 716 -> 201 (results/newton/README.md).
//  - Predictor (dual = off): the first step after a decrease of mu uses the barrier Hessian of the previous
//    mu with the gradient of the new one (the tangent of the central path: a face on its bound
//    shrinks its slack by mu_new / mu_old instead of overshooting into the bound).
//  - Linear algebra: the 2|V| x 2|V| matrix (lower triangle, fixed pattern, symbolic analysis
//    once) by Eigen's SimplicialLDLT (below 20000 vertices) or CHOLMOD (METIS ordering,
//    supernodal when it pays), with one step of iterative refinement.
//  - Reduced solve (exact-Hessian steps; reduced_tol > 0). Profiling showed the sparse
//    factorization at > 90% of the time (frog-9555: ~75 ms per factorization, 216 of them). Once
//    mu has dropped, a face far from its bound couples its vertices weakly: its block entries
//    mu / c^2 G G^T + mu / c K are far below the objective's curvature sigma ~ 1; only the faces
//    near their bounds (about 10% of the faces at the end) couple strongly. Strong vertices S: those
//    of faces with a coupling entry > reduced_tol * sigma, and those with hf <= 0. Preconditioner
//    M = [H_SS 0; 0 blockdiag(H_ii)] (same inertia correction delta as the full matrix; the
//    Cholesky factor is of H_SS only, analysed again whenever S changed since the last step);
//    conjugate gradients on the full shifted H to a relative residual pcg_tol. Since the dropped
//    couplings are O(reduced_tol) relative to the diagonal, CG needs ~5-15 iterations (sparse
//    products) and the step is the Newton step to pcg_tol (an inexact Newton step; pcg_tol 1e-6
//    gives frog-9555 the same 95 steps and objective as 1e-10 with 732 instead of 1335 CG
//    iterations, so 1e-6 is the default), at the final mu to pcg_tol_final (1e-10).
//    When S holds more than reduced_max_fraction |V| (at the first mu levels, or every level of a
//    thin start, all couplings are large), the threshold rises x3 at a time up to reduced_tol_max
//    x sigma: CG then needs more iterations but the factor is of a smaller set (measured with
//    reduced_tol_max 1 and 100 interleaved, 17 shared meshes 313-13878 V: from the barycentric
//    start 29.8 -> 26.3 s in all, frog-9555 2.21 -> 1.83 s with the same 97 steps, its 14 full
//    factorizations of the first level gone; from the Laplacian start 25.5 -> 22.0 s;
//    reduced_max_fraction 0.3 instead of 0.7 made both slower: results/newton/README.md, round 5).
//    The strong block is always factorized by Eigen's simplicial LDL^T: CHOLMOD there (METIS or
//    AMD ordering) was slower on nefertiti-49971 (35 / 43 against 55 steps in 30 s), its set S
//    changing at almost every step, so that each factorization comes with a new analysis.
//    Falls back to the full factorization when |S| is still above that, on a non-positive
//    curvature d^T H d in CG, or when CG does not converge.
//    reduced_projected = on (default): the same for the PSD-projected steps of the first phase,
//    which were full factorizations (frog-9555: 13 of them, ~1 s of 3 s); measured frog 2.19 /
//    2.12 s -> 1.75 / 1.67 s, bunny-1839 0.44 -> 0.39 s, the same iterates.
//  - Extrapolation (extrapolate > 1, default off): after an accepted full step t is doubled while
//    Phi_mu falls, up to extrapolate (and the feasible bound). Tried against the slow shifted
//    steps; it added steps (bunny 151 -> 191), so it is off.
//  - Line search that never leaves the feasible set: along v_i + t p_i (straight tangent steps)
//    det of a face is a cubic in t; t_max = min over faces of its first root of s det(t) = eps_w
//    (normalisation divides det by >= 1, so t_max bounds the feasible step from above and keeps
//    every det > 0 up to it: the map stays a degree-1 cover along the whole step). Start at
//    min(1, boundary_fraction * t_max), then Armijo backtracking on Phi_mu at the retracted
//    points; a trial point with some s det <= eps_w has Phi = +inf and is rejected.
//  - mu: mu_0 = mu_init, or "auto": mu_init_factor * |grad f| / |grad B| (balances the objective's
//    and the barrier's tangent gradients at the start; with mu_auto_clip = on, B's gradient with
//    every slack counted as at least eps_fraction, see below). The iterate is centred for mu when the
//    Newton decrement lambda^2 = -grad Phi . p has lambda^2 / 2 <= centering_tol * mu (the
//    decrement of Phi / mu, the self-concordant scaling) or is at rounding level; the step is
//    still taken, then mu <- max(mu_final / 2, min(mu_factor * mu, mu^mu_power)).
//  - Start below eps: if some face of the start has s det <= eps_fraction (but > 0) the barrier is
//    undefined there, so the working bound starts at eps_w = eps_start_fraction * min_f s det_f
//    and after every step is raised to min(eps_fraction, eps_start_fraction * min_f s det_f) when
//    that is larger; mu is not decreased in a step where eps_w rose, and when the iterate is
//    centred with eps_w still low, mu is raised x10 (up to eps_mu_boosts times) to push the small
//    faces up. The summary's message says what happened; if eps_w has not reached eps_fraction
//    at the end the status is Acceptable (the map is valid, but not every det >= eps).
//
// Stopping rule. Converged when, with eps_w = eps_fraction, the iterate is centred for mu,
//      m * mu <= tolerance * (1 + |f|)        (m = number of faces, tolerance = SolverOptions::tolerance)
// and (kkt_tol > 0) the KKT residual after the final step, max_k |grad Phi_mu|_k (the tangential
// gradient of the Lagrangian with the barrier multipliers mu / c_f), is <= kkt_tol * tolerance *
// max(1, the largest objective or barrier force component), or the Newton decrement is at
// rounding level and an extra step did not halve the residual (then it lies in directions of
// huge barrier curvature, where the rounding of the slacks limits it). Otherwise up to kkt_max_steps more
// Newton steps at the final mu; if they do not reach it the status is Acceptable
// (newton_kkt_residual_above_tol). The residual is in the message. At the final mu, a level
// whose Phi_mu fell by at most stall_fraction x m * mu over the last stall_steps steps ends as
// Acceptable too (newton_stalled_at_final_mu).
// m * mu is the duality gap of the barrier problem's central point (lambda_f = mu / (s det_f -
// eps) are the multipliers of the orientation rows, each with complementarity lambda_f * slack_f
// = mu): for a convex problem it bounds f - f*, here it bounds the complementarity of the
// approximate KKT point. IterationLimit at max_iterations Newton steps, TimeLimit at
// time_limit_s (checked after every step). Failed when no descent direction can be computed or
// the line search fails 5 times in a row. A line search that makes no progress counts as
// centred; when that happens at the final mu the status is Acceptable.
//
// Options (SolverOptions::backend_options; an unknown key or a bad value throws
// std::invalid_argument): see parse_options() for the list and defaults; every option is
// reported with its value in SolverSummary::options_used. SM_NEWTON_DEBUG in the environment
// prints one line per Newton step on stderr; with SM_NEWTON_INERTIA as well, every exact step
// also factorizes the uncorrected matrix and prints its number of negative pivots (= negative
// eigenvalues), a diagnostic that costs one more factorization per step.
#include "newton_backend.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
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

#include "backend_options.hpp"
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
  /// True when the matrix is positive definite (numerically) and factorized.
  virtual bool factorize(const SpMat& lower) = 0;
  virtual void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
};

// Eigen's simplicial LDL^T (AMD ordering); positive definite when every pivot is positive.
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
  CholmodSolver(bool supernodal, const std::string& ordering) {
    s_.cholmod().print = 0;
    s_.cholmod().supernodal = supernodal ? CHOLMOD_SUPERNODAL : CHOLMOD_AUTO;
    if (ordering != "auto") {
      s_.cholmod().nmethods = 1;
      s_.cholmod().method[0].ordering =
          ordering == "amd" ? CHOLMOD_AMD : ordering == "metis" ? CHOLMOD_METIS : CHOLMOD_NESDIS;
      s_.cholmod().postorder = 1;
    }
  }
  void analyze(const SpMat& A) override { s_.analyzePattern(A); }
  bool factorize(const SpMat& A) override {
    s_.factorize(A);
    return s_.info() == Eigen::Success;
  }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { x = s_.solve(b); }

 private:
  Eigen::CholmodDecomposition<SpMat, Eigen::Lower> s_;
};
#endif

// Every default once, here: parse_options reads each option with the field's default value.
struct Options {
  std::string linear_solver, hessian, ordering, projection;
  double curvature_cap = 10, max_correction = 1e10, correction_decay = 3, correction_increase = 8, projected_switch = 0.5;
  double extrapolate = 1;
  bool dual = true, dual_projected = false, reduced_projected = true;
  double dual_kappa = 10, dual_tau = 0.99;
  bool mu_auto = true, mu_auto_clip = true;
  double mu_init = 0, mu_init_factor = 1, mu_factor = 0.1, mu_power = 1, centering_tol = 1;
  double regularization = 1e-12, armijo = 1e-4, backtrack = 0.5, boundary_fraction = 0.9;
  double eps_start_fraction = 0.5;
  double reduced_tol = 1, reduced_tol_max = 100, reduced_max_fraction = 0.7, pcg_tol = 1e-6, pcg_tol_final = 1e-10;
  int pcg_max_iter = 100, projected_max_steps = 40, kkt_max_steps = 20, stall_steps = 20;
  double stall_fraction = 0.01;
  double kkt_tol = 1;
  int max_backtracks = 60, threads = 0, projected_levels = 1, predictor_steps = 1, eps_mu_boosts = 6;
};

std::string fmt(double v) { return BackendOptionReader::format(v); }

// Smallest double above lo / largest below hi: the open ends of option ranges.
double above(double lo) { return std::nextafter(lo, std::numeric_limits<double>::infinity()); }
double below(double hi) { return std::nextafter(hi, -std::numeric_limits<double>::infinity()); }

bool on_off(BackendOptionReader& r, const std::string& key, const char* dflt) {
  return r.choice(key, dflt, {"on", "off"}) == "on";
}

Options parse_options(const SolverOptions& so, std::vector<std::pair<std::string, std::string>>& used) {
  BackendOptionReader r("newton", so.backend_options);
  Options o;
#ifdef SM_NEWTON_HAVE_CHOLMOD
  o.linear_solver = r.choice("linear_solver", "auto", {"auto", "ldlt", "cholmod", "cholmod_supernodal"});
  o.ordering = r.choice("ordering", "metis", {"auto", "amd", "metis", "nesdis"});
#else
  o.linear_solver = r.choice("linear_solver", "auto", {"auto", "ldlt"});
  o.ordering = r.choice("ordering", "amd", {"auto", "amd", "metis", "nesdis"});
#endif
  o.hessian = r.choice("hessian", "capped", {"capped", "exact", "projected"});
  o.dual = on_off(r, "dual", "on");
  o.dual_projected = on_off(r, "dual_projected", "off");
  o.reduced_projected = on_off(r, "reduced_projected", "on");
  o.dual_kappa = r.number("dual_kappa", o.dual_kappa, 1, 1e30);
  o.dual_tau = r.number("dual_tau", o.dual_tau, above(0), 1);
  o.projection = r.choice("projection", "clamp", {"clamp", "abs"});
  o.curvature_cap = r.number("curvature_cap", o.curvature_cap, 1, 1e30);
  o.max_correction = r.number("max_correction", o.max_correction, 0, 1e30);
  o.correction_decay = r.number("correction_decay", o.correction_decay, 1, 1e30);
  o.correction_increase = r.number("correction_increase", o.correction_increase, above(1), 1e30);
  o.extrapolate = r.number("extrapolate", o.extrapolate, 1, 1e30);
  o.projected_switch = r.number("projected_switch", o.projected_switch, 0, 1);
  const std::optional<double> mu_init = r.number_or_auto("mu_init", above(0), 1e12);
  o.mu_auto = !mu_init;
  if (mu_init) o.mu_init = *mu_init;
  r.record("mu_init", mu_init ? fmt(*mu_init) : "auto");
  o.mu_init_factor = r.number("mu_init_factor", o.mu_init_factor, above(0), 1e12);
  o.mu_auto_clip = on_off(r, "mu_auto_clip", "on");
  o.mu_factor = r.number("mu_factor", o.mu_factor, above(0), 0.99);
  o.mu_power = r.number("mu_power", o.mu_power, 1, 2);
  o.centering_tol = r.number("centering_tol", o.centering_tol, above(0), 1e6);
  o.regularization = r.number("regularization", o.regularization, 0, 1);
  o.armijo = r.number("armijo", o.armijo, above(0), 0.5);
  o.backtrack = r.number("backtrack", o.backtrack, above(0), 0.9);
  o.max_backtracks = static_cast<int>(r.integer("max_backtracks", o.max_backtracks, 1, 1000));
  o.boundary_fraction = r.number("boundary_fraction", o.boundary_fraction, above(0), below(1));
  o.eps_start_fraction = r.number("eps_start_fraction", o.eps_start_fraction, above(0), below(1));
  o.threads = static_cast<int>(r.integer("threads", o.threads, 0, 1024));
  o.projected_levels = static_cast<int>(r.integer("projected_levels", o.projected_levels, 0, 1000));
  o.predictor_steps = static_cast<int>(r.integer("predictor_steps", o.predictor_steps, 0, 1000));
  o.eps_mu_boosts = static_cast<int>(r.integer("eps_mu_boosts", o.eps_mu_boosts, 0, 100));
  o.reduced_tol = r.number("reduced_tol", o.reduced_tol, 0, 1e30);
  o.reduced_tol_max = r.number("reduced_tol_max", o.reduced_tol_max, 0, 1e30);
  o.reduced_max_fraction = r.number("reduced_max_fraction", o.reduced_max_fraction, 0, 1);
  o.pcg_tol = r.number("pcg_tol", o.pcg_tol, above(0), 1);
  o.pcg_tol_final = r.number("pcg_tol_final", o.pcg_tol_final, above(0), 1);
  o.pcg_max_iter = static_cast<int>(r.integer("pcg_max_iter", o.pcg_max_iter, 1, 100000));
  o.projected_max_steps = static_cast<int>(r.integer("projected_max_steps", o.projected_max_steps, 0, 1000000000));
  o.kkt_tol = r.number("kkt_tol", o.kkt_tol, 0, 1e30);
  o.kkt_max_steps = static_cast<int>(r.integer("kkt_max_steps", o.kkt_max_steps, 0, 1000000000));
  o.stall_steps = static_cast<int>(r.integer("stall_steps", o.stall_steps, 0, 1000000000));
  o.stall_fraction = r.number("stall_fraction", o.stall_fraction, 0, 1);
  r.finish();
  used.insert(used.end(), r.used().begin(), r.used().end());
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
  NewtonBackend()
      : debug_(std::getenv("SM_NEWTON_DEBUG") != nullptr),
        inertia_(debug_ && std::getenv("SM_NEWTON_INERTIA") != nullptr) {}
  BackendInfo info() const override { return newton_backend_info(); }
  std::string validate(const SolverOptions& options) const override {
    return refusal_of([&] {
      std::vector<std::pair<std::string, std::string>> used;
      parse_options(options, used);
    });
  }

  SolverSummary solve(const SphereProblem& problem, const Points& start, const SolverOptions& options) override {
    SolverSummary sum;
    sum.backend = "newton";
    const auto t0 = Clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    const Options opt = parse_options(options, sum.options_used);
    ThreadScope threads(opt.threads);

    const int n = problem.num_vertices(), m = problem.num_faces();
    if (start.rows() != n) throw std::invalid_argument("newton: start has the wrong number of rows");
    sum.initial_objective = problem.objective(start.data());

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
    const bool distortion = problem.objective_kind() == ObjectiveKind::Distortion;
    const double eps = problem.eps_fraction();
    const double tol = options.tolerance;

    std::vector<double> x(X0.data(), X0.data() + 3 * n), y(3 * n), y2(3 * n), E(6 * n);
    int extrapolations = 0, kkt_extra = 0;
    bool fresh = false;     // derivatives() already done at the current x
    double kkt_res = -1, kkt_scale = 1, kkt_prev = 0;
    bool kkt_ok = false, kkt_stagnated = false;    // max |grad Phi_mu| (the KKT residual) at the last centred point at the final mu
    std::vector<double> gf(2 * n), gb(2 * n), hf(n), hfp(n), hb(model.nnz());
    std::vector<double> c(m), cap(m), z(m), dz(m), dc(m);
    Eigen::VectorXd g(2 * n), p(2 * n), r(2 * n), dp(2 * n);
    SpMat H = model.pattern();

    // Working bound.
    double min_sdet = model.min_scaled_det(x.data());
    double eps_w = eps;
    const double start_min_sdet = min_sdet;
    if (!(min_sdet > eps)) eps_w = std::min(eps, opt.eps_start_fraction * min_sdet);
    const bool lowered = eps_w < eps;

    std::unique_ptr<LinearSolver> ls;
    // auto: Eigen's simplicial LDL^T for small meshes (least overhead), CHOLMOD (METIS ordering,
    // supernodal when it pays) from 20000 vertices on.
    std::string solver_name = opt.linear_solver;
    if (solver_name == "auto") {
#ifdef SM_NEWTON_HAVE_CHOLMOD
      solver_name = n >= 20000 ? "cholmod" : "ldlt";
#else
      solver_name = "ldlt";
#endif
    }
#ifdef SM_NEWTON_HAVE_CHOLMOD
    if (solver_name == "cholmod") ls = std::make_unique<CholmodSolver>(false, opt.ordering);
    if (solver_name == "cholmod_supernodal") ls = std::make_unique<CholmodSolver>(true, opt.ordering);
#endif
    if (!ls) ls = std::make_unique<LdltSolver>();
    ls->analyze(H);

    auto violation = [&](double msd) { return std::max(0.0, eps - msd); };
    auto mu_final = [&](double fv) { return tol * (1 + std::abs(fv)) / m; };

    double t_deriv = 0, t_fact = 0, t_asm = 0, t_ls = 0;
    auto derivatives = [&] {
      const auto td = Clock::now();
      newton::tangent_bases(x.data(), n, E.data());
      model.derivatives(x.data(), E.data(), eps_w, false, gf.data(), gb.data(), hf.data(), nullptr);
      model.slacks(c.data());
      ++sum.hessian_evaluations, ++sum.jacobian_evaluations;
      t_deriv += std::chrono::duration<double>(Clock::now() - td).count();
    };
    derivatives();
    double f = problem.objective(x.data());
    double mu;
    // The duality-gap test m * mu <= tolerance * (1 + |f|): mu has reached its final level.
    auto at_final_mu = [&] { return m * mu <= tol * (1 + std::abs(f)); };
    if (opt.mu_auto && distortion) {
      // The distortion objective keeps every face from collapsing by itself (E -> infinity as a
      // chord triangle degenerates); the barrier only guards det >= eps. Its share of Phi at the
      // start, m mu_0, is 1% of the objective: balancing the gradients (below) put mu_0 at 2.35
      // on frog-9555's multilevel start, 62 steps (most spent at large mu) against 22 with
      // mu_0 = 1e-4 (results/objective/README.md).
      mu = std::max(opt.mu_init_factor * 0.01 * std::abs(f) / m, 0.5 * mu_final(f));
    } else if (opt.mu_auto) {
      // The barrier's gradient with every slack counted as at least eps_fraction: a thin start's
      // few near-degenerate faces (camel-9770: min scaled det 1e-15) would otherwise dominate
      // |grad B| and make mu_0 tiny (5e-8), leaving the objective in charge while those faces
      // must still grow by 12 orders of magnitude (dragon-9994: 3000 steps at mu_0, iteration
      // limit). Regular starts (every scaled det above eps_fraction) are unaffected.
      std::vector<double> gbc(2 * n);
      model.clipped_barrier_gradient(opt.mu_auto_clip ? eps : 0.0, gbc.data());
      double nf = 0, nb = 0;
      for (int k = 0; k < 2 * n; ++k) nf += gf[k] * gf[k], nb += gbc[k] * gbc[k];
      mu = nb > 0 ? opt.mu_init_factor * std::sqrt(nf / nb) : 0;
      mu = std::max(mu, 0.5 * mu_final(f));
    } else {
      mu = opt.mu_init;
    }
    // Multiplier estimates lambda_f = mu / c_f at the last centred point (at first: the start); a
    // face whose mu / c_f exceeds opt.curvature_cap * lambda_f has its negative curvature capped.
    auto set_caps = [&] {
      for (int k = 0; k < m; ++k) cap[k] = opt.curvature_cap * mu / c[k];
    };
    set_caps();
    // Primal-dual multiplier estimates z_f (dual = on): start at mu / c_f; after every step
    // moved along the linearised complementarity, then kept within [1/kappa, kappa] x mu / c_f.
    for (int k = 0; k < m; ++k) z[k] = mu / c[k];
    int z_clamped = 0;
    auto clamp_z = [&] {
      for (int k = 0; k < m; ++k) {
        const double lo = mu / (opt.dual_kappa * c[k]), hi = opt.dual_kappa * mu / c[k];
        if (z[k] < lo || z[k] > hi) z[k] = std::clamp(z[k], lo, hi), ++z_clamped;
      }
    };
    double phi = model.value(x.data(), mu, eps_w);
    ++sum.objective_evaluations, ++sum.constraint_evaluations;
    tracker.offer(x.data());

    double max_delta = 0, mu_prev = 0;
    int predictor_left = 0, mu_boosts = 0, slow_full_steps = 0;
    bool projected_done = false;
    double last_decrease = 0;
    int corrected_steps = 0;
    int ls_fail_streak = 0, outer = 0, refactor = 0, factorizations = 0, stalls = 0;
    std::vector<double> phi_level;  // Phi after every accepted step at the current (mu, eps_w)
    int exact_steps = 0, projected_steps = 0, exact_skip = 0, exact_backoff = 1;
    long long capped_faces = 0;
    bool stalled_at_final = false;
    std::string native = "newton_failed", why;
    SolveStatus status = SolveStatus::Failed;
    bool caller_stop = false;  // the progress callback returned Stop

    auto record = [&](double msd) {
      IterationRecord r;
      r.iteration = sum.iterations;
      r.objective = f;
      r.constraint_violation = violation(msd);
      r.mu = mu;
      r.time_s = elapsed();
      if (options.keep_trace) sum.trace.push_back(r);
      if (options.progress && options.progress(r) == ProgressAction::Stop) caller_stop = true;
    };
    record(min_sdet);

    // Factorizes H = diag(hfv) + hb + delta I with delta chosen like Ipopt's inertia correction:
    // delta = regularization * sigma first (sigma: the objective's mean curvature, the natural
    // unit of the small eigenvalues), or delta_last / correction_decay after a corrected step; on
    // failure delta grows (to 1e-4 sigma or x100 from the minimum, then x8) up to max_rel * sigma;
    // at least floor_rel * sigma. Returns the delta used (in units of sigma), or -1.
    double delta_exact = 0, delta_proj = 0;  // the last corrections, per kind of matrix

    // The matrix values without correction: the barrier blocks hb plus the objective's hfv on
    // the diagonal. Returns sigma, the objective's mean curvature (at least 1e-8).
    auto load_matrix = [&](double* hv, const std::vector<double>& hfv) {
      std::copy(hb.begin(), hb.end(), hv);
      double sigma = 0;
      for (int i = 0; i < n; ++i) {
        const auto& dp = model.diagonal_positions(i);
        hv[dp[0]] += hfv[i], hv[dp[2]] += hfv[i];
        sigma += std::abs(hfv[i]);
      }
      return std::max(sigma / n + model.objective_curvature(), 1e-8);
    };

    auto factor = [&](const std::vector<double>& hfv, double& delta_last, double max_rel, double floor_rel) {
      const auto tf = Clock::now();
      double* hv = H.valuePtr();
      const double sigma = load_matrix(hv, hfv);
      const double delta_min = opt.regularization, delta_max = max_rel;
      double delta = delta_last > 0 ? std::max(delta_min, delta_last / opt.correction_decay) : delta_min;
      delta = std::max(delta, floor_rel);
      double delta_in = 0;  // regularization currently on the diagonal
      double used = -1;
      for (;;) {
        for (int i = 0; i < n; ++i) {
          const auto& dp = model.diagonal_positions(i);
          hv[dp[0]] += (delta - delta_in) * sigma, hv[dp[2]] += (delta - delta_in) * sigma;
        }
        delta_in = delta;
        ++factorizations;
        if (ls->factorize(H)) {
          used = delta;
          break;
        }
        if (delta >= delta_max) break;
        ++refactor;
        delta = delta <= delta_min ? std::max(1e-4, 100 * delta) : opt.correction_increase * delta;
        delta = std::min(delta, delta_max);
      }
      if (used >= 0 || max_rel > delta_min) delta_last = used > delta_min ? used : 0;
      max_delta = std::max(max_delta, used);
      t_fact += std::chrono::duration<double>(Clock::now() - tf).count();
      return used;
    };

    // Reduced solve (exact Hessian only). Once mu is small most faces couple their vertices only
    // weakly (block entries mu / c_f^2 G G^T + mu / c_f K far below the objective's curvature
    // sigma), and only the faces near their bounds couple strongly. The preconditioner keeps the
    // matrix on the strongly coupled vertices S (the vertices of faces whose coupling exceeds
    // reduced_tol * sigma, and those with hf <= 0) and only the 2x2 diagonal blocks elsewhere:
    // M = [H_SS 0; 0 blockdiag(H_ii)], with the same inertia correction delta as the full matrix.
    // Conjugate gradients on the full (shifted) H with M: the dropped couplings are small
    // relative to the diagonal, so few iterations reach pcg_tol; the Cholesky factor is only of
    // H_SS (fill and flops of |S|, not |V|). Any sign of trouble (|S| > reduced_max_fraction |V|,
    // a non-positive curvature d^T H d, no convergence) falls back to the full factorization.
    std::unique_ptr<LinearSolver> ls_red;
    std::vector<double> coupling(m);
    std::vector<int> sidx(n), sidx_prev, hs_map;
    bool hs_ready = false;  // Hs, hs_map and ls_red's analysis are those of sidx_prev
    int reduced_analyses = 0;
    double t_analysis = 0;  // building and analysing H_SS's pattern (part of t_fact)
    double reduced_thr_max = 0;  // the largest threshold a reduced solve used (x sigma)
    std::vector<std::array<double, 3>> winv(n);  // inverse 2x2 blocks of the weak vertices (a, b, c)
    SpMat Hs;
    int reduced_steps = 0, reduced_fallbacks = 0, pcg_iterations = 0;
    long long reduced_vertices = 0;
    // CG's relative residual: pcg_tol (an inexact Newton step) until mu reaches its final level,
    // then pcg_tol_final (the KKT test there needs the exact step: bunny-502 stagnated above it
    // with 1e-6 throughout).
    double pcg_tol_now = opt.pcg_tol;
    // The distortion objective couples every face's vertices strongly (its curvature is the
    // matrix's, not the barrier's), so the reduced solve has nothing to drop: full factorizations.
    const bool reduce = opt.reduced_tol > 0 && !distortion;
    int objective_projected_steps = 0;  // exact-phase steps with the energy's projected blocks
    auto reduced_step = [&](const std::vector<double>& hfv, double& delta_last, Eigen::VectorXd& gvec,
                            double& lam2_out) -> bool {
      const auto tf = Clock::now();
      auto done = [&](bool r) {
        t_fact += std::chrono::duration<double>(Clock::now() - tf).count();
        if (!r) ++reduced_fallbacks;
        return r;
      };
      double* hv = H.valuePtr();
      const double sigma = load_matrix(hv, hfv);
      model.face_coupling(coupling.data());
      const Faces& F = problem.faces();
      // The strong set for the threshold thr x sigma; thr from reduced_tol up by x3 (to
      // reduced_tol_max) while it holds more than reduced_max_fraction of the vertices.
      int ns = 0;
      double thr = opt.reduced_tol;
      for (;;) {
        std::fill(sidx.begin(), sidx.end(), 0);
        for (int i = 0; i < n; ++i)
          if (hfv[i] <= 0) sidx[i] = 1;
        for (int k = 0; k < m; ++k)
          if (coupling[k] > thr * sigma) sidx[F(k, 0)] = sidx[F(k, 1)] = sidx[F(k, 2)] = 1;
        ns = static_cast<int>(std::count(sidx.begin(), sidx.end(), 1));
        if (ns <= opt.reduced_max_fraction * n || !(thr > 0) || 3 * thr > opt.reduced_tol_max) break;
        thr *= 3;
      }
      ns = 0;
      for (int i = 0; i < n; ++i) sidx[i] = sidx[i] ? ns++ : -1;
      if (debug_) std::fprintf(stderr, "reduced: %d strong vertices (threshold %.3g sigma)\n", ns, thr);
      if (ns > opt.reduced_max_fraction * n) return done(false);
      reduced_thr_max = std::max(reduced_thr_max, thr);
      // H_SS pattern: every stored entry of H between two strong vertices; hs_map[k] = position in
      // H. Built and analysed again only when S changed since the last reduced solve.
      if (!(hs_ready && sidx == sidx_prev)) {
        const auto tan = Clock::now();
        const int* outer = H.outerIndexPtr();
        const int* inner = H.innerIndexPtr();
        std::vector<Eigen::Triplet<double>> trip;
        for (int j = 0; j < 2 * n; ++j) {
          const int sj = sidx[j / 2];
          if (sj < 0) continue;
          for (int q = outer[j]; q < outer[j + 1]; ++q) {
            const int si = sidx[inner[q] / 2];
            if (si >= 0) trip.emplace_back(2 * si + inner[q] % 2, 2 * sj + j % 2, static_cast<double>(q));
          }
        }
        Hs.resize(2 * ns, 2 * ns);
        Hs.setFromTriplets(trip.begin(), trip.end());
        Hs.makeCompressed();
        hs_map.resize(Hs.nonZeros());
        for (Eigen::Index k = 0; k < Hs.nonZeros(); ++k) hs_map[k] = static_cast<int>(Hs.valuePtr()[k]);
        if (ns > 0) {
          if (!ls_red) ls_red = std::make_unique<LdltSolver>();
          ls_red->analyze(Hs);
        }
        sidx_prev = sidx, hs_ready = true, ++reduced_analyses;
        t_analysis += std::chrono::duration<double>(Clock::now() - tan).count();
      }
      // Matrix values (loaded above, as in factor()) + delta sigma I, delta loop.
      const double delta_min = opt.regularization;
      double delta = delta_last > 0 ? std::max(delta_min, delta_last / opt.correction_decay) : delta_min;
      double delta_in = 0, used = -1;
      for (;;) {
        for (int i = 0; i < n; ++i) {
          const auto& dp = model.diagonal_positions(i);
          hv[dp[0]] += (delta - delta_in) * sigma, hv[dp[2]] += (delta - delta_in) * sigma;
        }
        delta_in = delta;
        bool pd = true;
        for (int i = 0; i < n && pd; ++i) {
          if (sidx[i] >= 0) continue;
          const auto& dp = model.diagonal_positions(i);
          const double a = hv[dp[0]], b = hv[dp[1]], c2 = hv[dp[2]], det = a * c2 - b * b;
          if (!(a > 0 && det > 0)) pd = false;
          winv[i] = {c2 / det, -b / det, a / det};
        }
        if (pd && ns > 0) {
          double* sv = Hs.valuePtr();
          for (size_t k = 0; k < hs_map.size(); ++k) sv[k] = hv[hs_map[k]];
          ++factorizations;
          pd = ls_red->factorize(Hs);
        }
        if (pd) {
          used = delta;
          break;
        }
        if (delta >= opt.max_correction) break;
        ++refactor;
        delta = delta <= delta_min ? std::max(1e-4, 100 * delta) : opt.correction_increase * delta;
        delta = std::min(delta, opt.max_correction);
      }
      if (used < 0) return done(false);
      // Preconditioned conjugate gradients on H p = -g.
      Eigen::VectorXd rs(2 * ns), zs(2 * ns);
      auto apply_minv = [&](const Eigen::VectorXd& rv, Eigen::VectorXd& z) {
        for (int i = 0; i < n; ++i) {
          const int si = sidx[i];
          if (si >= 0) {
            rs[2 * si] = rv[2 * i], rs[2 * si + 1] = rv[2 * i + 1];
          } else {
            const auto& w = winv[i];
            z[2 * i] = w[0] * rv[2 * i] + w[1] * rv[2 * i + 1];
            z[2 * i + 1] = w[1] * rv[2 * i] + w[2] * rv[2 * i + 1];
          }
        }
        if (ns > 0) {
          ls_red->solve(rs, zs);
          for (int i = 0; i < n; ++i)
            if (sidx[i] >= 0) z[2 * i] = zs[2 * sidx[i]], z[2 * i + 1] = zs[2 * sidx[i] + 1];
        }
      };
      const auto Hsym = H.selfadjointView<Eigen::Lower>();
      Eigen::VectorXd b = -gvec, xk = Eigen::VectorXd::Zero(2 * n), rk = b, zk(2 * n), dk, qk(2 * n);
      apply_minv(rk, zk);
      dk = zk;
      double rz = rk.dot(zk);
      const double bn = b.norm();
      bool conv = bn == 0;
      for (int it = 0; it < opt.pcg_max_iter && !conv; ++it) {
        qk.noalias() = Hsym * dk;
        const double dq = dk.dot(qk);
        ++pcg_iterations;
        if (!(dq > 0)) {
          if (debug_) std::fprintf(stderr, "reduced: negative curvature at CG iteration %d\n", it);
          return done(false);
        }
        const double alpha = rz / dq;
        xk += alpha * dk;
        rk -= alpha * qk;
        if (rk.norm() <= pcg_tol_now * bn) {
          conv = true;
          break;
        }
        apply_minv(rk, zk);
        const double rz2 = rk.dot(zk);
        dk = zk + (rz2 / rz) * dk;
        rz = rz2;
      }
      if (!conv) {
        if (debug_) std::fprintf(stderr, "reduced: CG did not converge, residual %.3e\n", rk.norm() / bn);
        return done(false);
      }
      p = xk;
      lam2_out = -gvec.dot(p);
      if (!(std::isfinite(lam2_out) && (lam2_out > 0 || gvec.squaredNorm() == 0))) return done(false);
      delta_last = used > delta_min ? used : 0;
      max_delta = std::max(max_delta, used);
      reduced_vertices += ns;
      return done(true);
    };

    for (;;) {
      if (caller_stop) {
        native = "newton_stopped_by_caller";
        status = SolveStatus::Stopped;
        break;
      }
      if (sum.iterations >= options.max_iterations) {
        native = "newton_iteration_limit";
        status = SolveStatus::IterationLimit;
        break;
      }
      // Newton system at x for (mu, eps_w): the exact Hessian with the near-boundary faces'
      // negative curvature capped (hessian = capped), or exact, with inertia correction; or every
      // face block PSD-projected (hessian = projected, or when the correction fails).
      for (int k = 0; k < 2 * n; ++k) g[k] = gf[k] + mu * gb[k];
      pcg_tol_now = at_final_mu() ? std::min(opt.pcg_tol, opt.pcg_tol_final) : opt.pcg_tol;
      // Predictor: the first steps after a decrease of mu use the barrier Hessian of the previous
      // mu (the tangent of the central path: faces on their bounds shrink their slack by
      // mu_new / mu_old instead of overshooting into the bound).
      const double mu_h = predictor_left > 0 ? mu_prev : mu;
      if (predictor_left > 0) --predictor_left;
      bool ok = false, used_exact = false;
      double lam2 = 0;
      // Solves H p = -g with one step of iterative refinement (the matrices are badly scaled near
      // the bounds); the step is usable when it is a descent direction.
      auto solve_step = [&]() {
        const auto ts = Clock::now();
        ls->solve(-g, p);
        r.noalias() = -g - H.selfadjointView<Eigen::Lower>() * p;
        ls->solve(r, dp);
        if (dp.allFinite()) p += dp;
        lam2 = -g.dot(p);
        t_fact += std::chrono::duration<double>(Clock::now() - ts).count();
        return std::isfinite(lam2) && (lam2 > 0 || g.squaredNorm() == 0);
      };
      if (opt.hessian != "projected" && exact_skip == 0 && (outer >= opt.projected_levels || projected_done)) {
        const auto mode = opt.hessian == "capped" ? newton::HessianMode::Capped : newton::HessianMode::Exact;
        auto assemble_exact = [&] {
          const auto ta = Clock::now();
          if (opt.dual)
            model.assemble(newton::HessianMode::Exact, mu, nullptr, hb.data(), z.data());
          else
            capped_faces += model.assemble(mode, mu_h, cap.data(), hb.data());
          t_asm += std::chrono::duration<double>(Clock::now() - ta).count();
        };
        assemble_exact();
        if (inertia_) {  // diagnostic: the inertia of the uncorrected matrix (one more factorization)
          SpMat Hd = H;
          load_matrix(Hd.valuePtr(), hf);
          Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> ld;
          ld.compute(Hd);
          int neg = 0;
          double dmin = 0;
          for (int k = 0; k < ld.vectorD().size(); ++k) neg += ld.vectorD()[k] < 0, dmin = std::min(dmin, ld.vectorD()[k]);
          std::fprintf(stderr, "inertia: %d negative pivots of %d (most negative pivot %.3e)\n", neg, 2 * n, dmin);
        }
        if (distortion) {
          // The energy's exact blocks when their sum with the barrier is positive definite (no
          // inertia correction: quadratic convergence at the end); otherwise the energy's
          // per-face projected blocks with the exact barrier (camel-9770: exact blocks with a
          // correction of 1-10 x sigma at every step, hundreds of gradient-like steps).
          double no_correction = 0;
          ok = factor(hf, no_correction, opt.regularization, 0) >= 0 && solve_step();
          if (!ok) {
            model.set_projected_objective(true);
            assemble_exact();
            model.set_projected_objective(false);
            for (int i = 0; i < n; ++i) hfp[i] = std::max(hf[i], 0.0);
            ok = factor(hfp, delta_exact, opt.max_correction, 0) >= 0 && solve_step();
            ++objective_projected_steps;
          } else {
            delta_exact = 0;
          }
        } else if (reduce && reduced_step(hf, delta_exact, g, lam2)) {
          ok = true, ++reduced_steps;
        } else {
          ok = factor(hf, delta_exact, opt.max_correction, 0) >= 0 && solve_step();
        }
        if (ok) {
          ++exact_steps, used_exact = true, exact_backoff = 1;
          if (delta_exact > 0) ++corrected_steps;
        } else {
          exact_skip = exact_backoff;
          exact_backoff = std::min(2 * exact_backoff, 8);
          delta_exact = 0;
        }
      }
      if (exact_skip > 0 && !ok) --exact_skip;
      if (!ok) {
        const auto ta = Clock::now();
        model.assemble(opt.projection == "abs" ? newton::HessianMode::Absolute : newton::HessianMode::Projected, mu_h,
                       nullptr, hb.data(), opt.dual && opt.dual_projected ? z.data() : nullptr);
        for (int i = 0; i < n; ++i) hfp[i] = std::max(hf[i], 0.0);
        t_asm += std::chrono::duration<double>(Clock::now() - ta).count();
        // reduced solve first (reduced_projected), as for the exact Hessian: the projected matrix
        // is positive semidefinite face by face, so CG meets no negative curvature
        if (reduce && opt.reduced_projected && reduced_step(hfp, delta_proj, g, lam2))
          ok = true, ++reduced_steps;
        // not a descent direction though positive definite: numerically singular; more delta
        for (double floor = 0; !ok && floor <= 1e6; floor = floor == 0 ? 1e-6 : 100 * floor)
          ok = factor(hfp, delta_proj, 1e10, floor) >= 0 && solve_step();
        if (ok) ++projected_steps;
      }
      if (!ok) {
        native = "newton_factorization_failed";
        why = "no descent direction: the Newton matrix could not be factorized accurately even with the largest "
              "regularization";
        status = SolveStatus::Failed;
        break;
      }
      if (opt.dual) model.slack_derivative(p.data(), dc.data());
      const bool at_rounding = lam2 / 2 <= 1e-15 * (1 + std::abs(phi)) || lam2 <= 0;
      const bool centred = lam2 / 2 <= opt.centering_tol * mu || at_rounding;

      // Feasible line search.
      bool accepted = false;
      double f_new = f, msd_new = min_sdet, phi_new = phi, tmax = 0, t = 0;
      int blocking = -1;
      const auto tl = Clock::now();
      if (lam2 > 0) {
        tmax = model.max_step(x.data(), E.data(), p.data(), eps_w, opt.extrapolate / opt.boundary_fraction, &blocking);
        t = std::min(1.0, opt.boundary_fraction * tmax);
        for (int bt = 0; bt < opt.max_backtracks && t > 0; ++bt) {
          newton::retract(x.data(), E.data(), p.data(), t, n, y.data());
          phi_new = model.value(y.data(), mu, eps_w, &f_new, &msd_new);
          ++sum.objective_evaluations, ++sum.constraint_evaluations;
          if (phi_new <= phi - opt.armijo * t * lam2 + 1e-14 * std::abs(phi)) {
            accepted = true;
            break;
          }
          t *= opt.backtrack;
        }
        // Extrapolation: a full step that the bounds do not limit may be too short (a shifted
        // Newton step, delta >> 0, is a scaled gradient step); double t while Phi keeps falling.
        const double t_hi = std::min(opt.extrapolate, opt.boundary_fraction * tmax);
        if (accepted && t == 1.0 && t_hi > 1) {
          for (;;) {
            const double t2 = std::min(2 * t, t_hi);
            if (!(t2 > t)) break;
            newton::retract(x.data(), E.data(), p.data(), t2, n, y2.data());
            double f2 = 0, m2 = 0;
            const double phi2 = model.value(y2.data(), mu, eps_w, &f2, &m2);
            ++sum.objective_evaluations, ++sum.constraint_evaluations, ++extrapolations;
            if (!(phi2 < phi_new)) break;
            y.swap(y2), t = t2, phi_new = phi2, f_new = f2, msd_new = m2;
          }
        }
      }
      t_ls += std::chrono::duration<double>(Clock::now() - tl).count();
      if (debug_) {
        std::fprintf(stderr, "it %d mu %.3e exact %d delta %.2e lam2 %.3e tmax %.3e t %.3e acc %d f %.10f msd %.3e",
                     sum.iterations, mu, (int)used_exact, used_exact ? delta_exact : delta_proj, lam2, tmax, t, (int)accepted, f_new, msd_new);
        int nneg = 0;
        double hmin = 1;
        for (int i = 0; i < n; ++i) nneg += hf[i] < 0, hmin = std::min(hmin, hf[i]);
        std::fprintf(stderr, " | hf<0 %d min %.3f |g| %.3e", nneg, hmin, g.cwiseAbs().maxCoeff());
        if (blocking >= 0)
          std::fprintf(stderr, " | face %d c %.3e mu/c %.3e cap %.3e", blocking, c[blocking], mu / c[blocking],
                       cap[blocking]);
        std::fprintf(stderr, "\n");
      }
      if (accepted) {
        // The projected Hessian travels well far from the solution but converges only linearly;
        // once its steps are full (t = 1, not limited by a bound) and the decrease of Phi shrinks
        // slowly (ratio >= projected_switch) for 3 steps in a row, switch to the exact Hessian.
        const double decrease = phi - phi_new;
        if (!used_exact && opt.projected_switch > 0) {
          slow_full_steps = (t >= 1.0 && last_decrease > 0 && decrease >= opt.projected_switch * last_decrease)
                                ? slow_full_steps + 1
                                : 0;
          if (slow_full_steps >= 3 || (opt.projected_max_steps > 0 && projected_steps >= opt.projected_max_steps))
            projected_done = true;
        }
        last_decrease = decrease;
        x.swap(y);
        phi = phi_new, f = f_new, min_sdet = msd_new;
        if (opt.dual) {
          // dz = mu / c - z - (z / c) dc (Newton step of z c = mu), fraction to the boundary.
          double az = 1;
          for (int k = 0; k < m; ++k) {
            dz[k] = mu / c[k] - z[k] - z[k] / c[k] * (t * dc[k]);
            if (dz[k] < 0) az = std::min(az, -opt.dual_tau * z[k] / dz[k]);
          }
          for (int k = 0; k < m; ++k) z[k] += az * dz[k];
        }
        ++sum.iterations;
        ls_fail_streak = 0;
        phi_level.push_back(phi);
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
      // Stalled at the final mu: over the last stall_steps steps Phi fell by less than
      // stall_fraction x m mu, the gap bound (camel-9770 from its auto start with mu_auto_clip=off:
      // 1429 steps at the final mu, each blocked near an active face, lowering f by 1e-10 per step
      // against m mu = 1.8e-5). Only at the final mu, where it is a stopping rule: ending earlier
      // levels this way changed the path and cost steps more often than it saved them
      // (triceratops-2832 252 -> 374, dragon-9994 658 -> 744; homer-4930 242 -> 154).
      const int nl = static_cast<int>(phi_level.size());
      const bool stalled = opt.stall_steps > 0 && eps_w >= eps && at_final_mu() &&
                           nl > opt.stall_steps &&
                           phi_level[nl - 1 - opt.stall_steps] - phi_level.back() <= opt.stall_fraction * m * mu;
      if (stalled && !centred) ++stalls;
      const bool done_mu = centred || (!accepted && lam2 > 0) || stalled;
      if (done_mu) {
        const bool gap_ok = at_final_mu();
        bool hold = false;  // centred at the final mu, but the KKT residual is above kkt_tol * tol
        if (gap_ok && eps_w >= eps && centred && opt.kkt_tol > 0) {
          if (accepted) derivatives(), fresh = true;
          // relative to the larger of 1 and the largest objective and barrier forces (as Ipopt scales
          // its dual infeasibility by the size of the multipliers)
          kkt_res = 0, kkt_scale = 1;
          for (int k = 0; k < 2 * n; ++k) {
            kkt_res = std::max(kkt_res, std::abs(gf[k] + mu * gb[k]));
            kkt_scale = std::max({kkt_scale, std::abs(gf[k]), std::abs(mu * gb[k])});
          }
          // Or stagnated: a Newton decrement at rounding level and an extra step that did not halve
          // the residual; it then lies in directions of huge barrier curvature (a slack near
          // rounding level), where no step reduces it. (The decrement alone is no test: with
          // that curvature lambda^2 = 1e-16 still leaves |grad| = 1e-4, bunny-1839.)
          const bool stagnated = kkt_extra > 0 && at_rounding && kkt_res > 0.5 * kkt_prev;
          kkt_ok = kkt_res <= opt.kkt_tol * tol * kkt_scale || stagnated;
          kkt_stagnated = stagnated && kkt_res > opt.kkt_tol * tol * kkt_scale;
          kkt_prev = kkt_res;
          if (!kkt_ok && kkt_extra < opt.kkt_max_steps) hold = true, ++kkt_extra;
        }
        if (hold) {
          // another Newton step at this mu
        } else if (gap_ok && eps_w >= eps) {
          if (centred && (opt.kkt_tol == 0 || kkt_ok)) {
            native = "newton_converged";
            status = SolveStatus::Converged;
          } else if (centred) {
            native = "newton_kkt_residual_above_tol";
            status = SolveStatus::Acceptable;
          } else {
            native = "newton_stalled_at_final_mu";
            status = SolveStatus::Acceptable;
            stalled_at_final = true;
          }
          break;
        } else if (gap_ok && !fn_changed) {  // eps_w < eps and it can no longer be raised
          // Acceptable only when the bound that was reached is positive; a working bound <= 0 (a
          // start with floating-point dets <= 0, e.g. dino-3916's barycentric start) means that
          // the orientation rows det >= eps are not met at all: a failure, whatever the map's
          // certificate says.
          native = eps_w > 0 ? "newton_converged_lowered_eps" : "newton_bound_not_positive";
          status = eps_w > 0 ? SolveStatus::Acceptable : SolveStatus::Failed;
          break;
        }
        if (!hold && eps_w < eps && mu_boosts < opt.eps_mu_boosts) {
          // Centred with the working bound still below eps_fraction: a stronger barrier pushes the
          // smallest faces up, so that the bound can follow.
          mu *= 10, ++mu_boosts, fn_changed = true;
          set_caps();
        }
        const double mu_new = hold || (fn_changed && eps_w < eps)
                                  ? mu
                                  : std::max(0.5 * mu_final(f), std::min(opt.mu_factor * mu, std::pow(mu, opt.mu_power)));
        if (mu_new < mu) {
          set_caps();  // multipliers of the centred point, before mu changes
          predictor_left = opt.dual ? 0 : opt.predictor_steps, mu_prev = mu;
          mu = mu_new, fn_changed = true, ++outer;
        }
      }
      if (fn_changed) {
        phi_level.clear();
        phi = model.value(x.data(), mu, eps_w);
        ++sum.objective_evaluations, ++sum.constraint_evaluations;
      }
      if (caller_stop && status != SolveStatus::Converged && status != SolveStatus::Acceptable) {
        native = "newton_stopped_by_caller";
        status = SolveStatus::Stopped;
        break;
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
      if ((accepted || fn_changed) && !fresh) derivatives();
      if ((accepted || fn_changed) && opt.dual) clamp_z();
      fresh = false;
    }

    if (status == SolveStatus::Converged && lowered && eps_w < eps) status = SolveStatus::Acceptable;
    // A KKT residual that stagnated above its tolerance: a point as good as rounding allows, not a
    // verified KKT point, so say acceptable (as Ipopt's acceptable level) rather than converged.
    if (status == SolveStatus::Converged && kkt_stagnated) status = SolveStatus::Acceptable;
    sum.status = status;
    sum.native_status = native;
    if (status == SolveStatus::IterationLimit) sum.limit = SolveLimit::Iterations, sum.limit_value = options.max_iterations;
    if (status == SolveStatus::TimeLimit) sum.limit = SolveLimit::Time, sum.limit_value = options.time_limit_s;
    // Typed figures per phase (what the message used to spell out).
    sum.phases = {
        {"barrier", outer, -1,
         {{"final_mu", mu}, {"gap_bound", m * mu}, {"kkt_residual", kkt_res}, {"kkt_scale", kkt_scale},
          {"kkt_extra_steps", double(kkt_extra)}, {"stalls", double(stalls)}, {"multiplier_clamps", double(z_clamped)},
          {"extrapolation_trials", double(extrapolations)}}},
        {"derivatives", sum.hessian_evaluations, t_deriv, {}},
        {"assembly", exact_steps + projected_steps, t_asm,
         {{"exact_hessian_steps", double(exact_steps)}, {"projected_hessian_steps", double(projected_steps)},
          {"capped_face_blocks", double(capped_faces)},
          // distortion objective: exact-phase steps that took the energy's projected face blocks
          // (its exact ones were indefinite)
          {"objective_projected_steps", double(objective_projected_steps)}}},
        {"factorization", factorizations, t_fact,
         {{"retries", double(refactor)}, {"corrected_steps", double(corrected_steps)},
          {"largest_delta", max_delta}, {"analyses", double(reduced_analyses)}, {"analysis_time_s", t_analysis}}},
        {"reduced_solve", reduced_steps, -1,
         {{"mean_strong_vertices", reduced_steps ? double(reduced_vertices) / reduced_steps : 0.0},
          {"largest_threshold", reduced_thr_max}, {"cg_iterations", double(pcg_iterations)},
          {"fallbacks", double(reduced_fallbacks)}}},
        {"line_search", sum.iterations, t_ls, {}},
    };
    std::ostringstream msg;
    msg << native << ": " << sum.iterations << " Newton steps, linear solver " << solver_name << ", "
        << (opt.dual ? "primal-dual Hessian" : "Hessian " + opt.hessian);
    if (!why.empty()) msg << "; " << why;
    if (distortion) msg << "; distortion objective";
    if (caller_stop) msg << "; stopped by the caller";
    if (stalls > 0) msg << "; stopped as stalled at the final mu (Phi fell by <= " << fmt(opt.stall_fraction)
                        << " x m mu over " << opt.stall_steps << " steps)";
    if (kkt_stagnated) msg << "; KKT residual stagnated above kkt_tol x tolerance";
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
