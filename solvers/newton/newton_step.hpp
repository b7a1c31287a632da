#pragma once
// The Newton direction of the newton back-end: which matrix H the step H p = -grad Phi_mu uses, by
// phase, solved by the linear solve (newton_linear.hpp).
//  - First mu level (projected_levels = 1): every face's 6x6 barrier block projected onto the PSD
//    cone and the objective part (v_i . v0_i) I_2 clamped at 0 (projection = clamp; abs: negative
//    eigenvalues by their absolute values): robust far from the solution, where the barrier's det
//    Hessians are strongly indefinite. The phase ends when its steps are full (t = 1) and the
//    decrease of Phi shrinks slowly (ratio >= projected_switch) for 3 steps in a row, or after
//    projected_max_steps steps (it converges only linearly).
//  - Afterwards, with dual = on (the default): the primal-dual Hessian
//      Hf + sum_f (z_f K_f + z_f / c_f G_f G_f^T)
//    (the Newton step of the perturbed KKT system grad f - sum z_f grad c_f = 0, z_f c_f = mu with
//    dz eliminated; the same right-hand side, so p is a descent direction of Phi_mu whenever H is
//    positive definite; the multipliers: newton_schedule.hpp). With dual = off: the exact Hessian
//    (hessian = exact), or with the negative curvature of a face much nearer its bound than the
//    central path puts it (mu / c_f > curvature_cap x its multiplier mu / c_f at the last centred
//    point) weighted by that cap (hessian = capped); after a decrease of mu the first
//    predictor_steps steps use the previous mu's barrier Hessian with the new mu's gradient (the
//    tangent of the central path: a face on its bound shrinks its slack by mu_new / mu_old instead
//    of overshooting into it). With dual = on neither the cap nor the predictor is used (z carries
//    the previous level's multipliers into the new one, which is what the predictor did).
//    The exact Hessian converges quadratically at the end, the projected one only linearly; the
//    per-face projection keeps the negative curvature of distant faces from forcing a global
//    shift early on.
//    Positive definite through the inertia correction; the reduced solve first (reduced_tol > 0).
//    If that fails, or the step is not a descent direction: the projected matrix for this step;
//    after the k-th failure in a row also for the next 0, 1, 3, 7 (then 7) steps.
//  - The distortion objective: the energy's exact face blocks when their sum with the barrier is
//    positive definite without correction (quadratic convergence at the end), else its per-face
//    projected blocks with the exact barrier and the usual correction; no reduced solve (the energy
//    couples every face strongly, there is nothing to drop).
//  - The projected matrix with reduced_projected = on tries the reduced solve first too; when a
//    factorization gives no descent direction, more regularization (1e-6 x100 up to 1e6).
#include "newton_barrier.hpp"
#include "newton_linear.hpp"
#include "newton_options.hpp"
#include "newton_state.hpp"

namespace sm::newton {

class NewtonStep {
 public:
  /// inertia: SM_NEWTON_INERTIA, print the negative pivots of every uncorrected exact matrix.
  NewtonStep(const BarrierModel& model, const Options& opt, LinearSolve& linear, bool inertia);

  /// s.g = grad Phi_mu at s.x; the direction s.p, its decrement s.lam2, s.used_exact and (dual = on)
  /// the slacks' linearised change s.dc along it; CG to the relative residual cg_tol in a reduced
  /// solve. False when no descent direction could be computed.
  bool compute(NewtonState& s, double cg_tol);

  /// After an accepted step of length t that lowered Phi by decrease: the end of the projected phase.
  void accepted(NewtonState& s, double t, double decrease) const;

 private:
  bool exact_step(NewtonState& s, double mu_h, double cg_tol);
  bool projected_step(NewtonState& s, double mu_h, double cg_tol);
  void assemble_exact(NewtonState& s, double mu_h);

  const BarrierModel& model_;
  const Options& opt_;
  LinearSolve& linear_;
  const bool inertia_;
  const bool distortion_;  // the distortion objective
  const bool reduce_;      // reduced solves (reduced_tol > 0, not the distortion objective)
};

}  // namespace sm::newton
