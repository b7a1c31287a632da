#pragma once
// The state of one newton solve (newton_backend.cpp), the one struct that every part of the method
// reads and updates: the linear solve (newton_linear.hpp), the Newton direction (newton_step.hpp),
// the line search (newton_line_search.hpp) and the barrier schedule (newton_schedule.hpp).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "newton_barrier.hpp"
#include "solver.hpp"

namespace sm::newton {

/// Counts and times per phase of the method (SolverSummary::phases).
struct Figures {
  double t_deriv = 0;  // derivatives
  double t_asm = 0;    // assembly of the Newton matrix
  int exact_steps = 0, projected_steps = 0;
  int objective_projected_steps = 0;  // distortion: exact-phase steps with the energy's projected blocks
  int energy_corrected_steps = 0;     // distortion: exact-phase steps with the exact blocks + a correction
  long long capped_faces = 0;
  double t_fact = 0, t_analysis = 0;  // factorization and solves; the reduced pattern's analyses (part of t_fact)
  int factorizations = 0, refactor = 0, corrected_steps = 0, reduced_analyses = 0;
  double max_delta = 0;  // the largest inertia correction (x sigma)
  int reduced_steps = 0, reduced_fallbacks = 0, pcg_iterations = 0;
  long long reduced_vertices = 0;  // strong vertices summed over the reduced steps
  double reduced_thr_max = 0;      // the largest threshold a reduced solve used (x sigma)
  double t_ls = 0;                 // line search
  int extrapolations = 0;
};

struct NewtonState {
  /// Sized for model's mesh; x = the rows of X (points on the unit sphere).
  NewtonState(const BarrierModel& model, const Points& X);

  int n, m;  // vertices, faces

  // The iterate: x (3n, the points), E (6n, its tangent bases), f, Phi_mu and min_f s det_f at x.
  std::vector<double> x, E;
  double f = 0, phi = 0, min_sdet = 0;

  // The barrier: mu, the working bound eps_w (eps_fraction, or lower for a start below it).
  double mu = 0, eps_w = 0;
  double start_min_sdet = 0;
  bool lowered = false;  // the start had some s det <= eps_fraction: eps_w started below it

  // Derivatives at x for eps_w (BarrierModel::derivatives): grad Phi_mu = gf + mu gb (2n each), the
  // objective's curvature hf (n) and hfp = max(hf, 0), the slacks c (m); hb the barrier Hessian
  // values on the model's pattern, as the last assembly left them.
  std::vector<double> gf, gb, hf, hfp, hb, c;
  bool fresh = false;  // the derivatives are already those of the current x (the KKT test took them)

  // Multipliers: z (primal-dual, dual = on), the step dz and the slacks' linearised change dc along
  // the step; cap: curvature caps of the faces (dual = off) from the last centred point.
  std::vector<double> z, dz, dc, cap;
  int z_clamped = 0;

  // The step: g = grad Phi_mu, the direction p, the Newton decrement lam2 = -g . p.
  Eigen::VectorXd g, p;
  double lam2 = 0;
  std::vector<double> y, y2;  // trial points of the line search

  // Hessian phase (newton_step.hpp).
  bool used_exact = false;      // this step's matrix was the exact (or primal-dual) one
  bool projected_done = false;  // the projected phase has ended
  int slow_full_steps = 0;
  double last_decrease = 0;
  int exact_skip = 0, exact_backoff = 1;   // after a failed exact step: projected steps before the next try
  double delta_exact = 0, delta_proj = 0;  // the last inertia corrections, per kind of matrix
  double delta_energy = 0;                 // distortion: the last correction of the exact energy blocks
  bool energy_skip = false;                // distortion: the last step took the projected energy blocks
  int predictor_left = 0;                  // dual = off: steps left with the previous mu's Hessian
  double mu_prev = 0;

  // Barrier schedule (newton_schedule.hpp).
  int outer = 0;                  // decreases of mu
  int mu_boosts = 0;              // mu x 10 with eps_w still low
  std::vector<double> phi_level;  // Phi after every accepted step at the current (mu, eps_w)
  bool level_changed = false;     // mu or eps_w changed after the last step
  int stalls = 0;
  bool stalled_at_final = false;
  // KKT test at the final mu: max |grad Phi_mu| at the last centred point, its scale, the previous
  // residual, extra steps taken for it.
  double kkt_res = -1, kkt_scale = 1, kkt_prev = 0;
  bool kkt_ok = false, kkt_stagnated = false;
  int kkt_extra = 0;

  // Counters.
  int iterations = 0;              // accepted Newton steps
  int value_evaluations = 0;       // Phi_mu (objective and constraints)
  int derivative_evaluations = 0;  // gradients and Hessians
  int ls_fail_streak = 0;
  Figures fig;

  // Outcome.
  SolveStatus status = SolveStatus::Failed;
  std::string native = "newton_failed", why;
  bool caller_stop = false;  // the progress callback returned Stop
};

/// The derivatives at s.x for s.eps_w: tangent bases s.E, s.gf, s.gb, s.hf, slacks s.c (counted, timed).
void evaluate_derivatives(const BarrierModel& model, NewtonState& s);

/// s.phi = Phi_mu at s.x for (s.mu, s.eps_w) (counted).
void evaluate_phi(const BarrierModel& model, NewtonState& s);

}  // namespace sm::newton
