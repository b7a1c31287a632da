#include "newton_line_search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "timing.hpp"

namespace sm::newton {

LineSearchResult line_search(const BarrierModel& model, const Options& opt, NewtonState& s) {
  LineSearchResult r;
  r.f = s.f, r.min_sdet = s.min_sdet, r.phi = s.phi;
  if (!(s.lam2 > 0)) return r;
  const auto t0 = std::chrono::steady_clock::now();
  r.tmax =
      model.max_step(s.x.data(), s.E.data(), s.p.data(), s.eps_w, opt.extrapolate / opt.boundary_fraction, &r.blocking);
  double t = std::min(1.0, opt.boundary_fraction * r.tmax);
  for (int bt = 0; bt < opt.max_backtracks && t > 0; ++bt) {
    retract(s.x.data(), s.E.data(), s.p.data(), t, s.n, s.y.data());
    r.phi = model.value(s.y.data(), s.mu, s.eps_w, &r.f, &r.min_sdet);
    ++s.value_evaluations;
    if (r.phi <= s.phi - opt.armijo * t * s.lam2 + 1e-14 * std::abs(s.phi)) {
      r.accepted = true;
      break;
    }
    t *= opt.backtrack;
  }
  // Extrapolation: a full step that the bounds do not limit may be too short (a shifted Newton
  // step, delta >> 0, is a scaled gradient step); double t while Phi keeps falling.
  const double t_hi = std::min(opt.extrapolate, opt.boundary_fraction * r.tmax);
  if (r.accepted && t == 1.0 && t_hi > 1) {
    for (;;) {
      const double t2 = std::min(2 * t, t_hi);
      if (!(t2 > t)) break;
      retract(s.x.data(), s.E.data(), s.p.data(), t2, s.n, s.y2.data());
      double f2 = 0, m2 = 0;
      const double phi2 = model.value(s.y2.data(), s.mu, s.eps_w, &f2, &m2);
      ++s.value_evaluations, ++s.fig.extrapolations;
      if (!(phi2 < r.phi)) break;
      s.y.swap(s.y2), t = t2, r.phi = phi2, r.f = f2, r.min_sdet = m2;
    }
  }
  r.t = t;
  s.fig.t_ls += seconds_since(t0);
  return r;
}

}  // namespace sm::newton
