#include "newton_options.hpp"

#include <cmath>
#include <limits>
#include <optional>

#include "backend_options.hpp"

namespace sm::newton {
namespace {

// Smallest double above lo / largest below hi: the open ends of option ranges.
double above(double lo) { return std::nextafter(lo, std::numeric_limits<double>::infinity()); }
double below(double hi) { return std::nextafter(hi, -std::numeric_limits<double>::infinity()); }

bool on_off(BackendOptionReader& r, const std::string& key, bool dflt) {
  return r.choice(key, dflt ? "on" : "off", {"on", "off"}) == "on";
}

}  // namespace

Options parse_options(const SolverOptions& so, std::vector<std::pair<std::string, std::string>>& used) {
  BackendOptionReader r("newton", so.backend_options);
  Options o;  // the defaults; every key below is read with its field's value as default
#ifdef SM_NEWTON_HAVE_CHOLMOD
  o.linear_solver = r.choice("linear_solver", o.linear_solver, {"auto", "ldlt", "cholmod", "cholmod_supernodal"});
#else
  o.linear_solver = r.choice("linear_solver", o.linear_solver, {"auto", "ldlt"});
#endif
  o.ordering = r.choice("ordering", o.ordering, {"auto", "amd", "metis", "nesdis"});
  o.hessian = r.choice("hessian", o.hessian, {"capped", "exact", "projected"});
  o.dual = on_off(r, "dual", o.dual);
  o.dual_projected = on_off(r, "dual_projected", o.dual_projected);
  o.reduced_projected = on_off(r, "reduced_projected", o.reduced_projected);
  o.dual_kappa = r.number("dual_kappa", o.dual_kappa, 1, 1e30);
  o.dual_tau = r.number("dual_tau", o.dual_tau, above(0), 1);
  o.projection = r.choice("projection", o.projection, {"clamp", "abs"});
  o.curvature_cap = r.number("curvature_cap", o.curvature_cap, 1, 1e30);
  o.max_correction = r.number("max_correction", o.max_correction, 0, 1e30);
  o.correction_decay = r.number("correction_decay", o.correction_decay, 1, 1e30);
  o.correction_increase = r.number("correction_increase", o.correction_increase, above(1), 1e30);
  o.extrapolate = r.number("extrapolate", o.extrapolate, 1, 1e30);
  o.projected_switch = r.number("projected_switch", o.projected_switch, 0, 1);
  const std::optional<double> mu_init = r.number_or_auto("mu_init", above(0), 1e12);
  if (mu_init) o.mu_auto = false, o.mu_init = *mu_init;
  r.record("mu_init", o.mu_auto ? "auto" : BackendOptionReader::format(o.mu_init));
  o.mu_init_factor = r.number("mu_init_factor", o.mu_init_factor, above(0), 1e12);
  o.mu_auto_clip = on_off(r, "mu_auto_clip", o.mu_auto_clip);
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
  o.energy_correction_max = r.number("energy_correction_max", o.energy_correction_max, 0, 1e30);
  r.finish();
  used.insert(used.end(), r.used().begin(), r.used().end());
  return o;
}

}  // namespace sm::newton
