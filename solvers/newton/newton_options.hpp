#pragma once
// The options of the newton back-end (SolverOptions::backend_options, KEY=VALUE): every default
// once, as the field's initialiser below; parse_options reads each key with that default, checks
// its range and records it (SolverSummary::options_used). What each option does: the comment of
// newton_linear.hpp, newton_step.hpp, newton_line_search.hpp and newton_schedule.hpp, and
// docs/backends.md. Included only by the back-end's own sources: the ordering default depends on
// SM_NEWTON_HAVE_CHOLMOD, a compile definition of the target sm_solver_newton.
#include <string>
#include <utility>
#include <vector>

#include "solver.hpp"

namespace sm::newton {

struct Options {
  // Linear algebra (newton_linear.hpp).
  std::string linear_solver = "auto";  // auto | ldlt | cholmod | cholmod_supernodal (the last two with CHOLMOD)
#ifdef SM_NEWTON_HAVE_CHOLMOD
  std::string ordering = "metis";  // CHOLMOD's ordering: auto | amd | metis | nesdis
#else
  std::string ordering = "amd";
#endif
  double regularization = 1e-12, max_correction = 1e10, correction_decay = 3, correction_increase = 8;
  bool reduced_projected = true;
  double reduced_tol = 1, reduced_tol_max = 100, reduced_max_fraction = 0.7, pcg_tol = 1e-6, pcg_tol_final = 1e-10;
  int pcg_max_iter = 100;
  int threads = 0;  // OpenMP threads, 0 = all
  // The Newton matrix (newton_step.hpp).
  std::string hessian = "capped";    // capped | exact | projected (with dual = off)
  std::string projection = "clamp";  // clamp | abs
  bool dual = true, dual_projected = false;
  double dual_kappa = 10, dual_tau = 0.99;
  double curvature_cap = 10, projected_switch = 0.5;
  int projected_levels = 1, projected_max_steps = 40, predictor_steps = 1;
  // Distortion objective: the largest inertia correction (x sigma) of the exact energy blocks before
  // the projected ones are taken (0: projected at once when the exact matrix is indefinite).
  double energy_correction_max = 0.03;
  // Line search (newton_line_search.hpp).
  double extrapolate = 1, armijo = 1e-4, backtrack = 0.5, boundary_fraction = 0.9;
  int max_backtracks = 60;
  // Barrier schedule and stopping rule (newton_schedule.hpp).
  bool mu_auto = true, mu_auto_clip = true;  // mu_init = auto | a number (mu_auto = false, mu_init)
  double mu_init = 0, mu_init_factor = 1, mu_factor = 0.1, mu_power = 1, centering_tol = 1;
  double eps_start_fraction = 0.5;
  int eps_mu_boosts = 6;
  double kkt_tol = 1, stall_fraction = 0.01;
  int kkt_max_steps = 20, stall_steps = 20;
};

/// The options in so.backend_options over the defaults above; every option in effect is appended to
/// used (in the order read). Throws std::invalid_argument naming the key for an unknown key or a
/// value out of range.
Options parse_options(const SolverOptions& so, std::vector<std::pair<std::string, std::string>>& used);

}  // namespace sm::newton
