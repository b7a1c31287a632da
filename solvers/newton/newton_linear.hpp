#pragma once
// The linear solve of the newton back-end: the Newton system H p = -g on the 2|V| x 2|V| matrix
// H = diag(hf_i I_2) + Hb (the objective's curvature and the assembled barrier blocks of
// NewtonState::hb, lower triangle on the model's fixed pattern), positive definite through an
// inertia correction delta sigma I.
//
//  - Full factorization (factor + solve): Eigen's SimplicialLDLT (AMD ordering; linear_solver auto
//    below 20000 vertices) or CHOLMOD (ordering metis by default, supernodal when it pays; auto
//    from 20000 vertices on), symbolic analysis once. The correction as Ipopt's: delta =
//    regularization first, after a corrected step delta_last / correction_decay; on failure raised
//    to 1e-4 or x100 from the minimum, then x correction_increase, up to a maximum; sigma = the
//    objective's mean curvature (the natural unit of the small eigenvalues). The solve takes one
//    step of iterative refinement (the matrices are badly scaled near the bounds); the step is
//    usable when it is a descent direction.
//  - Reduced solve (reduced_solve). Once mu has dropped, a face far from its bound couples its
//    vertices weakly: its block entries mu / c^2 G G^T + mu / c K are far below sigma, and only
//    the faces near their bounds couple strongly. Strong vertices S: those of faces with a coupling
//    entry > reduced_tol x sigma, and those with hf <= 0; when S holds more than
//    reduced_max_fraction |V|, the threshold rises x3 at a time up to reduced_tol_max x sigma.
//    Preconditioner M = [H_SS 0; 0 blockdiag(H_ii)] with the same inertia correction as the full
//    matrix (the factor, always Eigen's simplicial LDL^T, is of H_SS only, analysed again whenever
//    S changed since the last reduced solve); conjugate gradients on the full shifted H to the
//    relative residual cg_tol (an inexact Newton step). Returns false (the caller factorizes the
//    full matrix) when S is still too large, on a non-positive curvature d^T H d in CG, or when CG
//    does not converge in pcg_max_iter iterations.
#include <Eigen/Sparse>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "newton_barrier.hpp"
#include "newton_options.hpp"
#include "newton_state.hpp"

namespace sm::newton {

/// A sparse SPD solver with the symbolic analysis done once (LDL^T or CHOLMOD).
class SparseFactor {
 public:
  virtual ~SparseFactor() = default;
  virtual void analyze(const Eigen::SparseMatrix<double>& lower) = 0;
  /// True when the matrix is positive definite (numerically) and factorized.
  virtual bool factorize(const Eigen::SparseMatrix<double>& lower) = 0;
  virtual void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
};

class LinearSolve {
 public:
  /// debug: a line on stderr per reduced solve (SM_NEWTON_DEBUG).
  LinearSolve(const BarrierModel& model, const Options& opt, bool debug);

  /// The full matrix's solver in use: ldlt, cholmod or cholmod_supernodal.
  const std::string& solver_name() const { return name_; }

  /// Factorizes H (with s.hb and the diagonal hfv: s.hf or s.hfp) + delta sigma I, delta from
  /// delta_last as above, at least floor_rel, at most max_rel; updates delta_last (0 when no
  /// correction beyond regularization was needed; unchanged when every try failed and max_rel is
  /// the regularization). Returns the delta used (in units of sigma), or -1.
  double factor(NewtonState& s, const std::vector<double>& hfv, double& delta_last, double max_rel, double floor_rel);

  /// After factor(): s.p = -H^{-1} s.g with one step of iterative refinement, s.lam2 = -g . p.
  /// True when p is a descent direction (or g = 0).
  bool solve(NewtonState& s);

  /// The reduced strong-set solve (above) for the matrix with diagonal hfv: s.p and s.lam2, true
  /// when it gave a descent direction; false to fall back to factor() + solve().
  bool reduced_solve(NewtonState& s, const std::vector<double>& hfv, double& delta_last, double cg_tol);

  /// Diagnostic (SM_NEWTON_INERTIA): factorizes the uncorrected matrix with s.hf and prints its
  /// number of negative pivots (= negative eigenvalues) on stderr.
  void print_inertia(const NewtonState& s) const;

 private:
  // The matrix values without correction into hv: s.hb plus hfv on the diagonal. Returns sigma,
  // the objective's mean curvature (at least 1e-8).
  double load(double* hv, const NewtonState& s, const std::vector<double>& hfv) const;
  // The strong set for the reduced solve (sidx_: its index of a strong vertex, else -1).
  int strong_set(const std::vector<double>& hfv, double sigma, double& thr);
  // H_SS's pattern (hs_map_: positions in H) and its analysis, when S changed.
  void analyse_strong(NewtonState& s, int ns);
  // z = M^{-1} r for the block preconditioner.
  void apply_preconditioner(const Eigen::VectorXd& r, Eigen::VectorXd& z);

  const BarrierModel& model_;
  const Options& opt_;
  const bool debug_;
  const int n_;
  std::string name_;
  Eigen::SparseMatrix<double> H_;
  std::unique_ptr<SparseFactor> full_, strong_;
  Eigen::VectorXd r_, dp_;  // refinement residual and correction
  // Reduced solve.
  std::vector<double> coupling_;
  std::vector<int> sidx_, sidx_prev_, hs_map_;
  bool hs_ready_ = false;  // Hs_, hs_map_ and strong_'s analysis are those of sidx_prev_
  int ns_ = 0;
  std::vector<std::array<double, 3>> winv_;  // inverse 2x2 blocks of the weak vertices (a, b, c)
  Eigen::SparseMatrix<double> Hs_;
  Eigen::VectorXd rs_, zs_;
};

}  // namespace sm::newton
