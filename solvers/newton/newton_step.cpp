#include "newton_step.hpp"

#include <algorithm>
#include <chrono>

#include "timing.hpp"

namespace sm::newton {

using Clock = std::chrono::steady_clock;

NewtonStep::NewtonStep(const BarrierModel& model, const Options& opt, LinearSolve& linear, bool inertia)
    : model_(model),
      opt_(opt),
      linear_(linear),
      inertia_(inertia),
      distortion_(model.problem().objective_kind() == ObjectiveKind::Distortion),
      reduce_(opt.reduced_tol > 0 && !distortion_) {}

void NewtonStep::assemble_exact(NewtonState& s, double mu_h) {
  const auto t0 = Clock::now();
  if (opt_.dual) model_.assemble(HessianMode::Exact, s.mu, nullptr, s.hb.data(), s.z.data());
  else
    s.fig.capped_faces += model_.assemble(opt_.hessian == "capped" ? HessianMode::Capped : HessianMode::Exact, mu_h,
                                          s.cap.data(), s.hb.data());
  s.fig.t_asm += seconds_since(t0);
}

bool NewtonStep::exact_step(NewtonState& s, double mu_h, double cg_tol) {
  // distortion: the step after one with the energy's projected blocks takes them at once (below),
  // so the exact matrix is not assembled for it
  const bool try_exact = !(distortion_ && s.energy_skip);
  if (try_exact) {
    assemble_exact(s, mu_h);
    if (inertia_) linear_.print_inertia(s);  // diagnostic: one more factorization
  }
  bool ok = false;
  if (distortion_) {
    // The energy's exact blocks when their sum with the barrier is positive definite (no inertia
    // correction: quadratic convergence at the end); else the exact blocks with the smallest
    // inertia correction delta * sigma * I found up to energy_correction_max (Ipopt's search: after
    // a corrected step from its delta / correction_decay, without the uncorrected attempt);
    // otherwise the energy's per-face projected blocks with the exact barrier. Near the optimum of
    // a long-limbed mesh the exact matrix has a few small negative eigenvalues at most steps: the
    // projected blocks there gave hundreds of linearly converging steps (camel-9770: 602), a
    // correction of 1-10 x sigma gradient-like ones, a small one near-Newton steps
    // (solvers/newton/README.md). The step after one with the projected blocks takes them at once
    // (the search up to the cap costs up to five factorizations; skipping more steps, doubling
    // while it repeats, cost dragon-9994 67 more steps: 292 against 225).
    s.energy_skip = false;
    if (try_exact && s.delta_energy == 0) {
      double no_correction = 0;
      ok = linear_.factor(s, s.hf, no_correction, opt_.regularization, 0) >= 0 && linear_.solve(s);
    }
    if (try_exact && !ok && opt_.energy_correction_max > 0) {
      ok = linear_.factor(s, s.hf, s.delta_energy, opt_.energy_correction_max, 0) >= 0 && linear_.solve(s);
      if (ok) ++s.fig.energy_corrected_steps;
    }
    if (!ok) {
      s.delta_energy = 0;
      s.energy_skip = try_exact;
      model_.set_projected_objective(true);
      assemble_exact(s, mu_h);
      model_.set_projected_objective(false);
      for (int i = 0; i < s.n; ++i) s.hfp[i] = std::max(s.hf[i], 0.0);
      ok = linear_.factor(s, s.hfp, s.delta_exact, opt_.max_correction, 0) >= 0 && linear_.solve(s);
      ++s.fig.objective_projected_steps;
    } else {
      s.delta_exact = 0;
    }
  } else if (reduce_ && linear_.reduced_solve(s, s.hf, s.delta_exact, cg_tol)) {
    ok = true;
  } else {
    ok = linear_.factor(s, s.hf, s.delta_exact, opt_.max_correction, 0) >= 0 && linear_.solve(s);
  }
  if (ok) {
    ++s.fig.exact_steps, s.used_exact = true, s.exact_backoff = 1;
    if (s.delta_exact > 0) ++s.fig.corrected_steps;
  } else {
    s.exact_skip = s.exact_backoff;
    s.exact_backoff = std::min(2 * s.exact_backoff, 8);
    s.delta_exact = 0;
  }
  return ok;
}

bool NewtonStep::projected_step(NewtonState& s, double mu_h, double cg_tol) {
  const auto t0 = Clock::now();
  model_.assemble(opt_.projection == "abs" ? HessianMode::Absolute : HessianMode::Projected, mu_h, nullptr, s.hb.data(),
                  opt_.dual && opt_.dual_projected ? s.z.data() : nullptr);
  for (int i = 0; i < s.n; ++i) s.hfp[i] = std::max(s.hf[i], 0.0);
  s.fig.t_asm += seconds_since(t0);
  // the reduced solve first (reduced_projected), as for the exact Hessian: the projected matrix is
  // positive semidefinite face by face, so CG meets no negative curvature
  bool ok = reduce_ && opt_.reduced_projected && linear_.reduced_solve(s, s.hfp, s.delta_proj, cg_tol);
  // not a descent direction though positive definite: numerically singular; more delta
  for (double floor = 0; !ok && floor <= 1e6; floor = floor == 0 ? 1e-6 : 100 * floor)
    ok = linear_.factor(s, s.hfp, s.delta_proj, 1e10, floor) >= 0 && linear_.solve(s);
  if (ok) ++s.fig.projected_steps;
  return ok;
}

bool NewtonStep::compute(NewtonState& s, double cg_tol) {
  for (int k = 0; k < 2 * s.n; ++k) s.g[k] = s.gf[k] + s.mu * s.gb[k];
  // Predictor (dual = off): the first steps after a decrease of mu use the barrier Hessian of the
  // previous mu.
  const double mu_h = s.predictor_left > 0 ? s.mu_prev : s.mu;
  if (s.predictor_left > 0) --s.predictor_left;
  s.used_exact = false;
  s.lam2 = 0;
  bool ok = false;
  if (opt_.hessian != "projected" && s.exact_skip == 0 && (s.outer >= opt_.projected_levels || s.projected_done))
    ok = exact_step(s, mu_h, cg_tol);
  if (s.exact_skip > 0 && !ok) --s.exact_skip;
  if (!ok) ok = projected_step(s, mu_h, cg_tol);
  if (ok && opt_.dual) model_.slack_derivative(s.p.data(), s.dc.data());
  return ok;
}

void NewtonStep::accepted(NewtonState& s, double t, double decrease) const {
  // The projected Hessian travels well far from the solution but converges only linearly; once its
  // steps are full (t = 1, not limited by a bound) and the decrease of Phi shrinks slowly (ratio >=
  // projected_switch) for 3 steps in a row, switch to the exact Hessian.
  if (!s.used_exact && opt_.projected_switch > 0) {
    s.slow_full_steps = (t >= 1.0 && s.last_decrease > 0 && decrease >= opt_.projected_switch * s.last_decrease)
                            ? s.slow_full_steps + 1
                            : 0;
    if (s.slow_full_steps >= 3 || (opt_.projected_max_steps > 0 && s.fig.projected_steps >= opt_.projected_max_steps))
      s.projected_done = true;
  }
  s.last_decrease = decrease;
}

}  // namespace sm::newton
