#include "newton_state.hpp"

#include <chrono>

#include "timing.hpp"

namespace sm::newton {

NewtonState::NewtonState(const BarrierModel& model, const Points& X)
    : n(model.num_vertices()),
      m(model.num_faces()),
      x(X.data(), X.data() + 3 * n),
      E(6 * n),
      gf(2 * n),
      gb(2 * n),
      hf(n),
      hfp(n),
      hb(model.nnz()),
      c(m),
      z(m),
      dz(m),
      dc(m),
      cap(m),
      g(2 * n),
      p(2 * n),
      y(3 * n),
      y2(3 * n) {}

void evaluate_derivatives(const BarrierModel& model, NewtonState& s) {
  const auto t0 = std::chrono::steady_clock::now();
  tangent_bases(s.x.data(), s.n, s.E.data());
  model.derivatives(s.x.data(), s.E.data(), s.eps_w, false, s.gf.data(), s.gb.data(), s.hf.data(), nullptr);
  model.slacks(s.c.data());
  ++s.derivative_evaluations;
  s.fig.t_deriv += seconds_since(t0);
}

void evaluate_phi(const BarrierModel& model, NewtonState& s) {
  s.phi = model.value(s.x.data(), s.mu, s.eps_w);
  ++s.value_evaluations;
}

}  // namespace sm::newton
