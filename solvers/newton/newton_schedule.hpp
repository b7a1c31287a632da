#pragma once
// The barrier schedule and the stopping rule of the newton back-end.
//
// mu: mu_0 = mu_init, or "auto": mu_init_factor x |grad f| / |grad B| (balances the objective's and
// the barrier's tangent gradients at the start; with mu_auto_clip = on, B's gradient with every
// slack counted as at least eps_fraction); for the distortion objective mu_0 = mu_init_factor x
// 0.01 |f| / m (the barrier's share of Phi at the start is 1% of the objective); at least half the
// final mu. The iterate is centred for mu when the Newton decrement lambda^2 = -grad Phi . p has
// lambda^2 / 2 <= centering_tol x mu (the decrement of Phi / mu, the self-concordant scaling) or
// is at rounding level; the step is still taken, then mu <- max(mu_final / 2, min(mu_factor x mu,
// mu^mu_power)).
//
// Multipliers (dual = on): z_f starts at mu / c_f; after a primal step t p,
//   dz_f = mu / c_f - z_f - (z_f / c_f) t G_f . p,  z <- z + a_z dz
// (a_z: fraction to the boundary dual_tau), and after every change of x or mu z_f is clamped to
// [1 / dual_kappa, dual_kappa] x mu / c_f (Ipopt's kappa_Sigma safeguard). With dual = off, the
// curvature caps curvature_cap x mu / c_f are set at the start and at every centred point.
//
// Start below eps: if some face of the start has s det <= eps_fraction (but > 0) the barrier is
// undefined there, so the working bound starts at eps_w = eps_start_fraction x min_f s det_f and
// after every step is raised to min(eps_fraction, eps_start_fraction x min_f s det_f) when that is
// larger; mu is not decreased in a step where eps_w rose, and when the iterate is centred with eps_w
// still low, mu is raised x10 (up to eps_mu_boosts times) to push the small faces up. If eps_w has
// not reached eps_fraction at the end, the status is Acceptable (the map is valid, but not every
// det >= eps), or Failed when the bound reached is not positive.
//
// Stopping rule. Converged when, with eps_w = eps_fraction, the iterate is centred for mu,
//      m mu <= tolerance x (1 + |f|)        (m = number of faces, tolerance = SolverOptions::tolerance)
// and (kkt_tol > 0) the KKT residual after the final step, max_k |grad Phi_mu|_k (the tangential
// gradient of the Lagrangian with the barrier multipliers mu / c_f), is <= kkt_tol x tolerance x
// max(1, the largest objective or barrier force component), or the Newton decrement is at rounding
// level and an extra step did not halve the residual (it then lies in directions of huge barrier
// curvature, where the rounding of the slacks limits it; the status is then Acceptable). Otherwise
// up to kkt_max_steps more Newton steps at the final mu; if they do not reach it the status is
// Acceptable (newton_kkt_residual_above_tol). At the final mu, a level whose Phi_mu fell by at most
// stall_fraction x m mu over the last stall_steps steps ends as Acceptable too
// (newton_stalled_at_final_mu); so does a line search that makes no progress there (no progress
// ends a level as centring does). m mu is the duality gap of the barrier problem's central point (lambda_f = mu /
// (s det_f - eps) are the multipliers of the orientation rows, each with complementarity lambda_f x
// slack_f = mu): for a convex problem it bounds f - f*, here it bounds the complementarity of the
// approximate KKT point.
#include <cmath>

#include "newton_barrier.hpp"
#include "newton_options.hpp"
#include "newton_state.hpp"

namespace sm::newton {

/// Whether the iterate is centred for mu, from the Newton decrement s.lam2 of its step.
struct Centring {
  bool centred = false;      // lambda^2 / 2 <= centering_tol x mu, or at_rounding
  bool at_rounding = false;  // the decrement is at rounding level (or not positive)
};

class BarrierSchedule {
 public:
  /// tolerance: SolverOptions::tolerance.
  BarrierSchedule(const BarrierModel& model, const Options& opt, double tolerance);

  /// At the start (s.x): s.min_sdet, the working bound s.eps_w (s.start_min_sdet, s.lowered).
  void start_bound(NewtonState& s) const;
  /// After the derivatives and s.f at the start: mu_0, the caps and the multipliers z = mu / c.
  void start_mu(NewtonState& s) const;

  /// The duality-gap test m mu <= tolerance (1 + |f|): mu has reached its final level.
  bool at_final_mu(const NewtonState& s) const { return s.m * s.mu <= tol_ * (1 + std::abs(s.f)); }
  /// CG's relative residual in a reduced solve: pcg_tol (an inexact Newton step) until mu reaches
  /// its final level, then pcg_tol_final (the KKT test there needs the exact step).
  double cg_tolerance(const NewtonState& s) const;
  /// The centring test for the step s.p just computed (s.lam2, s.phi of the current point).
  Centring centring(const NewtonState& s) const;

  /// After an accepted step of length t (s.x, s.phi already the new point's): the multiplier step
  /// (dual = on) and the level's record of Phi.
  void accepted(NewtonState& s, double t) const;
  /// After x or mu changed (dual = on): z_f within [1 / dual_kappa, dual_kappa] x mu / c_f.
  void clamp_multipliers(NewtonState& s) const;

  /// After a step (accepted or not): raises eps_w, then when the level is done (centred, no
  /// progress, or stalled) applies the stopping rule, or decreases mu (or raises it, eps_w still
  /// low); s.level_changed when mu or eps_w changed (s.phi is then re-evaluated). True when the
  /// solve ends here, with s.status and s.native set.
  bool after_step(NewtonState& s, bool accepted, const Centring& centring) const;

  /// The status at the end: Converged becomes Acceptable when eps_w is still below eps_fraction or
  /// the KKT residual stagnated above its tolerance.
  void final_status(NewtonState& s) const;

  double eps() const { return eps_; }

 private:
  double mu_final(double f) const { return tol_ * (1 + std::abs(f)) / m_; }
  void set_caps(NewtonState& s) const;
  // The KKT test at the final mu (derivatives at the new point when it moved); true to hold mu for
  // another step.
  bool kkt_hold(NewtonState& s, bool accepted, bool at_rounding) const;

  const BarrierModel& model_;
  const Options& opt_;
  const double tol_, eps_;
  const int m_;
  const bool distortion_;
};

}  // namespace sm::newton
