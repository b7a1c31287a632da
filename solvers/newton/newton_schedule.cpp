#include "newton_schedule.hpp"

#include <algorithm>
#include <cmath>

namespace sm::newton {

BarrierSchedule::BarrierSchedule(const BarrierModel& model, const Options& opt, double tolerance)
    : model_(model),
      opt_(opt),
      tol_(tolerance),
      eps_(model.problem().eps_fraction()),
      m_(model.num_faces()),
      distortion_(model.problem().objective_kind() == ObjectiveKind::Distortion) {}

void BarrierSchedule::start_bound(NewtonState& s) const {
  s.min_sdet = model_.min_scaled_det(s.x.data());
  s.eps_w = eps_;
  s.start_min_sdet = s.min_sdet;
  if (!(s.min_sdet > eps_)) s.eps_w = std::min(eps_, opt_.eps_start_fraction * s.min_sdet);
  s.lowered = s.eps_w < eps_;
}

void BarrierSchedule::start_mu(NewtonState& s) const {
  const int n = s.n, m = s.m;
  if (opt_.mu_auto && distortion_) {
    // The distortion objective keeps every face from collapsing by itself (E -> infinity as a
    // chord triangle degenerates); the barrier only guards det >= eps. Its share of Phi at the
    // start, m mu_0, is 1% of the objective: balancing the gradients (below) put mu_0 at 2.35 on
    // frog-9555's multilevel start, 62 steps (most spent at large mu) against 22 with mu_0 = 1e-4
    // (results/objective/README.md).
    s.mu = std::max(opt_.mu_init_factor * 0.01 * std::abs(s.f) / m, 0.5 * mu_final(s.f));
  } else if (opt_.mu_auto) {
    // The barrier's gradient with every slack counted as at least eps_fraction: a thin start's few
    // near-degenerate faces (camel-9770: min scaled det 1e-15) would otherwise dominate |grad B|
    // and make mu_0 tiny (5e-8), leaving the objective in charge while those faces must still grow
    // by 12 orders of magnitude (dragon-9994: 3000 steps at mu_0, iteration limit). Regular starts
    // (every scaled det above eps_fraction) are unaffected.
    std::vector<double> gbc(2 * n);
    model_.clipped_barrier_gradient(opt_.mu_auto_clip ? eps_ : 0.0, gbc.data());
    double nf = 0, nb = 0;
    for (int k = 0; k < 2 * n; ++k) nf += s.gf[k] * s.gf[k], nb += gbc[k] * gbc[k];
    s.mu = nb > 0 ? opt_.mu_init_factor * std::sqrt(nf / nb) : 0;
    s.mu = std::max(s.mu, 0.5 * mu_final(s.f));
  } else {
    s.mu = opt_.mu_init;
  }
  set_caps(s);
  for (int k = 0; k < m; ++k) s.z[k] = s.mu / s.c[k];
}

// Multiplier estimates lambda_f = mu / c_f at the last centred point (at first: the start); a face
// whose mu / c_f exceeds curvature_cap x lambda_f has its negative curvature capped (dual = off).
void BarrierSchedule::set_caps(NewtonState& s) const {
  for (int k = 0; k < s.m; ++k) s.cap[k] = opt_.curvature_cap * s.mu / s.c[k];
}

double BarrierSchedule::cg_tolerance(const NewtonState& s) const {
  return at_final_mu(s) ? std::min(opt_.pcg_tol, opt_.pcg_tol_final) : opt_.pcg_tol;
}

Centring BarrierSchedule::centring(const NewtonState& s) const {
  Centring c;
  c.at_rounding = s.lam2 / 2 <= 1e-15 * (1 + std::abs(s.phi)) || s.lam2 <= 0;
  c.centred = s.lam2 / 2 <= opt_.centering_tol * s.mu || c.at_rounding;
  return c;
}

void BarrierSchedule::accepted(NewtonState& s, double t) const {
  if (opt_.dual) {
    // dz = mu / c - z - (z / c) dc (Newton step of z c = mu), fraction to the boundary.
    double az = 1;
    for (int k = 0; k < s.m; ++k) {
      s.dz[k] = s.mu / s.c[k] - s.z[k] - s.z[k] / s.c[k] * (t * s.dc[k]);
      if (s.dz[k] < 0) az = std::min(az, -opt_.dual_tau * s.z[k] / s.dz[k]);
    }
    for (int k = 0; k < s.m; ++k) s.z[k] += az * s.dz[k];
  }
  s.phi_level.push_back(s.phi);
}

void BarrierSchedule::clamp_multipliers(NewtonState& s) const {
  for (int k = 0; k < s.m; ++k) {
    const double lo = s.mu / (opt_.dual_kappa * s.c[k]), hi = opt_.dual_kappa * s.mu / s.c[k];
    if (s.z[k] < lo || s.z[k] > hi) s.z[k] = std::clamp(s.z[k], lo, hi), ++s.z_clamped;
  }
}

bool BarrierSchedule::kkt_hold(NewtonState& s, bool accepted, bool at_rounding) const {
  if (accepted) evaluate_derivatives(model_, s), s.fresh = true;
  // relative to the larger of 1 and the largest objective and barrier forces (as Ipopt scales its
  // dual infeasibility by the size of the multipliers)
  s.kkt_res = 0, s.kkt_scale = 1;
  for (int k = 0; k < 2 * s.n; ++k) {
    s.kkt_res = std::max(s.kkt_res, std::abs(s.gf[k] + s.mu * s.gb[k]));
    s.kkt_scale = std::max({s.kkt_scale, std::abs(s.gf[k]), std::abs(s.mu * s.gb[k])});
  }
  // Or stagnated: a Newton decrement at rounding level and an extra step that did not halve the
  // residual; it then lies in directions of huge barrier curvature (a slack near rounding level),
  // where no step reduces it. (The decrement alone is no test: with that curvature lambda^2 = 1e-16
  // still leaves |grad| = 1e-4, bunny-1839.)
  const bool stagnated = s.kkt_extra > 0 && at_rounding && s.kkt_res > 0.5 * s.kkt_prev;
  s.kkt_ok = s.kkt_res <= opt_.kkt_tol * tol_ * s.kkt_scale || stagnated;
  s.kkt_stagnated = stagnated && s.kkt_res > opt_.kkt_tol * tol_ * s.kkt_scale;
  s.kkt_prev = s.kkt_res;
  if (!s.kkt_ok && s.kkt_extra < opt_.kkt_max_steps) {
    ++s.kkt_extra;
    return true;
  }
  return false;
}

bool BarrierSchedule::after_step(NewtonState& s, bool accepted, const Centring& centring) const {
  const bool centred = centring.centred;
  // Raise the working bound towards eps_fraction.
  bool changed = false;
  if (s.eps_w < eps_) {
    const double e2 = std::min(eps_, opt_.eps_start_fraction * s.min_sdet);
    if (e2 > s.eps_w) s.eps_w = e2, changed = true;
  }
  // Stalled at the final mu: over the last stall_steps steps Phi fell by less than stall_fraction x
  // m mu, the gap bound (camel-9770 from its auto start with mu_auto_clip=off: 1429 steps at the
  // final mu, each blocked near an active face, lowering f by 1e-10 per step against m mu =
  // 1.8e-5). Only at the final mu, where it is a stopping rule: ending earlier levels this way
  // changed the path and cost steps more often than it saved them (triceratops-2832 252 -> 374,
  // dragon-9994 658 -> 744; homer-4930 242 -> 154).
  const int nl = static_cast<int>(s.phi_level.size());
  const bool stalled = opt_.stall_steps > 0 && s.eps_w >= eps_ && at_final_mu(s) && nl > opt_.stall_steps &&
                       s.phi_level[nl - 1 - opt_.stall_steps] - s.phi_level.back() <= opt_.stall_fraction * m_ * s.mu;
  if (stalled && !centred) ++s.stalls;
  // Centred (or no progress possible): stop or decrease mu.
  if (centred || (!accepted && s.lam2 > 0) || stalled) {
    const bool gap_ok = at_final_mu(s);
    // centred at the final mu, but the KKT residual is above kkt_tol x tolerance: another step at this mu
    const bool hold =
        gap_ok && s.eps_w >= eps_ && centred && opt_.kkt_tol > 0 && kkt_hold(s, accepted, centring.at_rounding);
    if (hold) {
      // another Newton step at this mu
    } else if (gap_ok && s.eps_w >= eps_) {
      if (centred && (opt_.kkt_tol == 0 || s.kkt_ok)) {
        s.native = "newton_converged";
        s.status = SolveStatus::Converged;
      } else if (centred) {
        s.native = "newton_kkt_residual_above_tol";
        s.status = SolveStatus::Acceptable;
      } else {
        s.native = "newton_stalled_at_final_mu";
        s.status = SolveStatus::Acceptable;
        s.stalled_at_final = true;
      }
      return true;
    } else if (gap_ok && !changed) {  // eps_w < eps and it can no longer be raised
      // Acceptable only when the bound that was reached is positive; a working bound <= 0 (a start
      // with floating-point dets <= 0, e.g. dino-3916's barycentric start) means that the
      // orientation rows det >= eps are not met at all: a failure, whatever the map's certificate
      // says.
      s.native = s.eps_w > 0 ? "newton_converged_lowered_eps" : "newton_bound_not_positive";
      s.status = s.eps_w > 0 ? SolveStatus::Acceptable : SolveStatus::Failed;
      return true;
    }
    if (!hold && s.eps_w < eps_ && s.mu_boosts < opt_.eps_mu_boosts) {
      // Centred with the working bound still below eps_fraction: a stronger barrier pushes the
      // smallest faces up, so that the bound can follow.
      s.mu *= 10, ++s.mu_boosts, changed = true;
      set_caps(s);
    }
    const double mu_new =
        hold || (changed && s.eps_w < eps_)
            ? s.mu
            : std::max(0.5 * mu_final(s.f), std::min(opt_.mu_factor * s.mu, std::pow(s.mu, opt_.mu_power)));
    if (mu_new < s.mu) {
      set_caps(s);  // multipliers of the centred point, before mu changes
      s.predictor_left = opt_.dual ? 0 : opt_.predictor_steps, s.mu_prev = s.mu;
      s.mu = mu_new, changed = true, ++s.outer;
    }
  }
  s.level_changed = changed;
  if (changed) {
    s.phi_level.clear();
    evaluate_phi(model_, s);
  }
  return false;
}

void BarrierSchedule::final_status(NewtonState& s) const {
  if (s.status == SolveStatus::Converged && s.lowered && s.eps_w < eps_) s.status = SolveStatus::Acceptable;
  // A KKT residual that stagnated above its tolerance: a point as good as rounding allows, not a
  // verified KKT point, so say acceptable (as Ipopt's acceptable level) rather than converged.
  if (s.status == SolveStatus::Converged && s.kkt_stagnated) s.status = SolveStatus::Acceptable;
}

}  // namespace sm::newton
