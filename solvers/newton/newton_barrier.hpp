#pragma once
// The barrier model of the native Newton back-end (newton_backend.cpp), on the product of unit
// spheres, in tangent coordinates. Kept apart from the algorithm so that its derivatives can be
// checked against finite differences (tests/test_newton.cpp).
//
// Coordinates. At a point x (every v_i on the unit sphere) each vertex has an orthonormal tangent
// basis (e1_i, e2_i), e1_i x e2_i = v_i. A tangent step is p in R^{2n}; the retraction is
//   R_x(p)_i = (v_i + p_2i e1_i + p_2i+1 e2_i) / |...|   (normalisation).
// Normalisation is a second-order retraction, so the gradient and Hessian of p -> Phi(R_x(p)) at
// p = 0 are the Riemannian gradient and Hessian of Phi.
//
// Barrier objective  Phi(x) = f(x) + mu * B(x),  B(x) = - sum_f log(s det_f(x) - eps_w)
// with f the problem's objective (eq. 8), s = problem.orientation_scale() and eps_w the working
// bound (eps_fraction, or lower for a start that does not meet it), in the problem's scaled units.
// One barrier term per face in both ConstraintModes (the Paper mode's three rows per face are one
// number, so the feasible set is the same).
//
// Riemannian derivatives, for a function h with ambient gradient dh and Hessian d2h:
//   grad_i = E_i^T dh_i,   Hess_ij = E_i^T d2h_ij E_j - delta_ij (v_i . dh_i) I_2.
//  - objective: d2f = I (quadratic form) or 0 (linear); either way Hess_ii = (v_i . v0_i) I_2 on
//    the sphere. It is indefinite for a vertex more than 90 degrees from its target; the
//    PSD-projected Hessian clamps it at 0.
//  - face term h = -log D, D = s det - eps_w:
//      grad = -G / D,  G = s E^T d(det)  (6-vector over the face's three vertices);
//      Hess = G G^T / D^2 - s T / D + (s det / D) I_6,
//    T = E^T d2(det) E: zero diagonal blocks; block (a, b) entry (alpha, beta) is
//    det(e_alpha^a, e_beta^b, v_c) (the mixed second derivative of det replaces two slots), and
//    cyclically. The last term is the curvature term -(v_a . dh_a) I, since v_a . d_a det = det.
//    The PSD-projected Hessian replaces every face's 6x6 block by its projection onto the PSD
//    cone (eigen-decomposition, negative eigenvalues clamped to 0).
#include <Eigen/Sparse>
#include <array>
#include <vector>

#include "problem.hpp"

namespace sm::newton {

/// Orthonormal tangent bases at x (n points on the unit sphere): E[6i .. 6i+2] = e1_i,
/// E[6i+3 .. 6i+5] = e2_i, with e1 x e2 = v_i. Deterministic.
void tangent_bases(const double* x, int n, double* E);

/// y = R_x(t p) (see above), y and x may not alias.
void retract(const double* x, const double* E, const double* p, double t, int n, double* y);

enum class HessianMode { Exact, Capped, Projected, Absolute };

class BarrierModel {
 public:
  explicit BarrierModel(const SphereProblem& problem);

  const SphereProblem& problem() const { return p_; }
  int num_vertices() const { return n_; }
  int num_faces() const { return m_; }

  /// Phi at y (points on the unit sphere): f(y) + mu * B(y); +infinity when some face has
  /// s det <= eps_w. f_out (optional): the objective; min_sdet_out (optional): min_f s det_f(y).
  double value(const double* y, double mu, double eps_w, double* f_out = nullptr,
               double* min_sdet_out = nullptr) const;

  /// The distortion objective (ObjectiveKind::Distortion): derivatives() also computes every
  /// face's energy term in tangent coordinates, gradient E^T dh and Riemannian Hessian
  /// E^T d2h E - diag(v_k . dh_k I_2), the latter always PSD-projected per face (6x6
  /// eigen-decomposition, negative eigenvalues clamped; projected Newton on the energy) and kept
  /// exact as well; gf holds the faces' gradients plus the paper's term's, hf the paper's term's
  /// curvature only, and assemble() adds the energy's blocks to hb in every mode (they do not
  /// scale with mu): the projected ones with the projected barrier (Projected, Absolute), the
  /// exact ones otherwise (the exact phase then converges quadratically; its inertia correction
  /// covers both).
  /// objective_curvature(): the mean of those blocks' diagonal entries (0 for the paper's
  /// objective), the unit of the inertia correction with hf.
  double objective_curvature() const { return obj_curv_; }
  /// While set, assemble() adds the energy's projected blocks in every mode.
  void set_projected_objective(bool on) const { obj_projected_ = on; }

  /// min over faces of s det_f(y).
  double min_scaled_det(const double* y) const;

  /// Derivatives at x (on the sphere) in the tangent bases E, split into the objective part and
  /// the barrier part at mu = 1: grad Phi = gf + mu gb, Hess Phi = Hf + mu Hb. gf and gb have
  /// 2n entries; Hf = diag(hf_i I_2) (n entries); hb: values of Hb on the fixed pattern
  /// (pattern()), or nullptr to skip the assembly (assemble() later builds the matrix the step
  /// uses). project: PSD-project every face block and clamp hf at 0 (else: exact).
  /// The per-face data are kept (until the next call) for assemble(), slacks() and projected().
  void derivatives(const double* x, const double* E, double eps_w, bool project, double* gf, double* gb,
                   double* hf, double* hb) const;

  /// hb = the barrier Hessian mu * sum_f (G G^T / D^2 + K / D) from the kept face data
  /// (K = s (det I - T)), with per-face modifications:
  ///  - Exact: none;
  ///  - Capped: for a face with mu / D > cap[f] (the multiplier estimate mu / D far above cap, i.e.
  ///    the face much nearer its bound than the central path puts it) the negative eigenvalues of
  ///    K are weighted by cap[f] instead of mu / D, which bounds the barrier's negative curvature
  ///    at the multiplier level;
  ///  - Projected: every face block projected onto the PSD cone;
  ///  - Absolute: every face block's negative eigenvalues replaced by their absolute values (a
  ///    positive definite model that keeps the size of the negative curvature as a step bound).
  /// Returns the number of faces modified.
  /// z (optional, m entries): primal-dual weights; face f's block is then z_f / D G G^T + z_f K
  /// (its multiplier estimate z_f in place of mu / D; z_f = mu / D gives the barrier Hessian).
  int assemble(HessianMode mode, double mu, const double* cap, double* hb, const double* z = nullptr) const;

  /// dc[f] = G_f . p: the linearised change of face f's slack along the tangent step p, from the
  /// kept face data.
  void slack_derivative(const double* p, double* dc) const;

  /// After derivatives(..., project = false): hf = max(hf_exact, 0) (may alias hf_exact) and hb =
  /// the projected barrier Hessian at mu = 1. Returns the number of face blocks that were not PSD.
  int projected(const double* hf_exact, double* hf, double* hb) const;

  /// After assemble(): out[f] = the largest |entry| of face f's block that couples two different
  /// vertices (what dropping the face's off-diagonal coupling from the matrix would drop).
  void face_coupling(double* out) const;

  /// gb = sum_f -G_f / max(c_f, c_min) (2n entries) from the kept face data: the barrier's tangent
  /// gradient at mu = 1 with every slack counted as at least c_min.
  void clipped_barrier_gradient(double c_min, double* gb) const;

  /// Slacks c_f = s det_f - eps_w (m entries) of the kept face data.
  void slacks(double* c) const;

  /// The lower triangle (row >= column) of the 2n x 2n pattern (all 2x2 vertex and edge blocks),
  /// compressed column; values() of a matrix built from it line up with the hb of derivatives().
  const Eigen::SparseMatrix<double>& pattern() const { return pattern_; }
  /// Value positions of the 2x2 diagonal block of vertex i: (2i,2i), (2i+1,2i), (2i+1,2i+1).
  const std::array<int, 3>& diagonal_positions(int i) const { return diag_pos_[i]; }
  int nnz() const { return static_cast<int>(pattern_.nonZeros()); }

  /// Largest t in (0, t_cap] such that s det(v_a + t p_a, v_b + t p_b, v_c + t p_c) > eps_w on
  /// all of [0, t] for every face (the unnormalised points along the straight tangent steps; the
  /// det is a cubic in t); t_cap when no face reaches the bound before t_cap. Since
  /// normalisation divides det by |v_a(t)||v_b(t)||v_c(t)| >= 1, this is an upper bound of the
  /// feasible step for eps_w > 0, and exact for the sign (every det stays > 0 up to it).
  /// argmin (optional): the face that bounds the step, or -1.
  double max_step(const double* x, const double* E, const double* p, double eps_w, double t_cap,
                  int* argmin = nullptr) const;

 private:
  const SphereProblem& p_;
  int n_, m_;
  double s_;
  Eigen::SparseMatrix<double> pattern_;
  std::vector<std::array<int, 3>> diag_pos_;
  // Entry q of the pattern is the sum of blocks_[gather_src_[k]], k in [gather_ptr_[q],
  // gather_ptr_[q + 1]) (face f's local entry (K, L), K = 2k + alpha over its corners k, at
  // f * 36 + 6 K + L).
  std::vector<int> gather_ptr_, gather_src_;
  mutable std::vector<double> scratch_;  // per-face data (slack, gradient, K), filled in parallel
  mutable std::vector<double> blocks_;   // per-face Hessian blocks of assemble()
  mutable std::vector<double> obj_;      // distortion: per face the projected and exact 6x6 blocks, gradient
  mutable double obj_curv_ = 0;
  mutable bool obj_projected_ = false;
  void objective_faces(const double* x, const double* E, double* gf) const;
};

/// Smallest root in (0, t_cap] of q(t) = c0 + c1 t + c2 t^2 + c3 t^3 with c0 > 0, or t_cap when
/// none: a point below the root (q > 0 there, as evaluated) within ~1e-12 relative.
double first_positive_root(double c0, double c1, double c2, double c3, double t_cap);

}  // namespace sm::newton
