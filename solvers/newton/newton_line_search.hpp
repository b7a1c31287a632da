#pragma once
// The line search of the newton back-end, which never leaves the feasible set. Along v_i + t p_i
// (straight tangent steps) the det of a face is a cubic in t; t_max = min over faces of its first
// root of s det(t) = eps_w (BarrierModel::max_step: normalisation divides det by >= 1, so t_max
// bounds the feasible step from above and keeps every det > 0 up to it: the map stays a degree-1
// cover along the whole step). It starts at min(1, boundary_fraction x t_max), then Armijo
// backtracking (armijo, backtrack, at most max_backtracks trials) on Phi_mu at the retracted
// points; a trial point with some s det <= eps_w has Phi = +inf and is rejected.
// Extrapolation (extrapolate > 1, default off): after an accepted full step t is doubled while
// Phi_mu falls, up to extrapolate (and the feasible bound).
#include "newton_barrier.hpp"
#include "newton_options.hpp"
#include "newton_state.hpp"

namespace sm::newton {

struct LineSearchResult {
  bool accepted = false;
  double t = 0, tmax = 0;               // the step length (accepted or last tried), the feasible bound
  double f = 0, phi = 0, min_sdet = 0;  // at the accepted point s.y (else the current point's)
  int blocking = -1;                    // the face that bounds the step, or -1
};

/// Along s.p from s.x for (s.mu, s.eps_w) with the decrement s.lam2 (nothing when s.lam2 <= 0):
/// the accepted point in s.y (counted in s.value_evaluations, timed in s.fig.t_ls).
LineSearchResult line_search(const BarrierModel& model, const Options& opt, NewtonState& s);

}  // namespace sm::newton
