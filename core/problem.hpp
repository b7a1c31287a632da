#pragma once
// The common optimization problem of the paper (Section 3.3), defined once for every back-end.
//
// Variables  x = (v_0, ..., v_{n-1}), v_i in R^3, stored as x[3i + k] (n = |V|).
// Objective  (eq. 8, as a minimisation; the paper's "minimise sum v0.v" has the wrong sign)
//              f(x) = sum_i (1 - v_i^0 . v_i)      (= 1/2 sum |v_i - v_i^0|^2 on the sphere)
//            with v_i^0 the central projection of the mesh about its area centroid (eq. 7).
//            See ObjectiveForm for how it is stated off the sphere (default: linear, the paper's).
// Sphere     (eq. 9)  c_i(x) = |v_i|^2 = 1,   i = 0..n-1.
// Orientation (eq. 10) for every face (a, b, c), counter-clockwise seen from outside:
//              d_f(x) = det(v_a, v_b, v_c) = v_a . (v_b x v_c) >= eps.
//            The paper states three constraints per face, (v_b x v_c).v_a, (v_c x v_a).v_b and
//            (v_a x v_b).v_c; they are the same number (cyclic symmetry of the triple product).
//            ConstraintMode::PerFace states it once (|C| = |V| + |F|), ConstraintMode::Paper three
//            times, each by its own formula (|C| = |V| + 3|F|, the paper's counts).
// Scaling    det is about twice the planar area of a spherical triangle, whose mean is 4 pi/|F|,
//            so d_f is O(1/|F|). The orientation rows are stated multiplied by
//            s = |F| / (8 pi) (d_f * s is 1 for a face of mean size) so that absolute constraint
//            tolerances mean the same at every mesh size. eps is given in these units:
//            eps_fraction is the fraction of the mean face's det, eps = eps_fraction * 8 pi / |F|.
// Derivatives d(det)/dv_a = v_b x v_c (cyclically); d2(det)/dv_a dv_b = -[v_c]_x (cross-product
//            matrix), cyclically; the diagonal blocks are zero. d2 c_i / dv_i^2 = 2 I.
#include <vector>

#include "mesh.hpp"

namespace sm {

enum class ConstraintMode { PerFace, Paper };
const char* to_string(ConstraintMode m);

/// How eq. 8 is stated off the sphere. On the feasible set (|v_i| = 1) both are the same number,
/// so the problem, its optima and its objective values are the same; they differ only at
/// infeasible points, which an interior-point method visits.
///  - Linear: f = sum_i (1 - v0_i . v_i), the paper's form; Hessian 0, so all the Lagrangian's
///    curvature comes from the multipliers of the sphere constraints.
///  - Quadratic: f = 1/2 sum_i |v_i - v0_i|^2 (Hessian I); the Lagrangian is then positive definite
///    near a solution without inertia correction.
enum class ObjectiveForm { Linear, Quadratic };
const char* to_string(ObjectiveForm f);

/// Which objective the problem minimises (the constraints are the same for both).
///  - Paper: eq. 8 (in its ObjectiveForm), the default and the reference of Tables 1-3.
///  - Distortion: a distortion energy of the piecewise-linear map surface -> sphere, elliptic and
///    well conditioned: the symmetric Dirichlet energy of every face's affine map from its input
///    triangle (the mesh scaled to total area 4 pi) to its chord triangle (v_a, v_b, v_c),
///      E(x) = sum_f A_f (|J_f|^2 + |J_f^-1|^2) = sum_f A_f P_f (1 + 1 / Q_f),
///      J_f = sum_k v_k w_k^T (3x2; w_k from the input triangle in face-local 2D coordinates),
///      P_f = |j1|^2 + |j2|^2 = s1^2 + s2^2,  Q_f = det(J^T J) = |j1 x j2|^2 = s1^2 s2^2,
///    (A_f: the scaled input area, sum 4 pi; E >= 16 pi, equality for an isometry), plus
///    lambda x (4 pi / |V|) x eq. 8 (the paper's term, per unit area so that lambda means the
///    same at every resolution; it keeps the map aligned with the central projection and fixes
///    the rotation, to which E alone is blind). E is +infinity when a chord triangle degenerates
///    (Q_f <= 0). Derivatives: dP = 2 J, dQ/dj1 = 2 |j2|^2 j1 - 2 (j1.j2) j2 (and symmetrically);
///    the chain rule through J (linear in x) gives the 9-vector and 9x9 matrix of face_distortion.
enum class ObjectiveKind { Paper, Distortion };
const char* to_string(ObjectiveKind k);
/// Default lambda of the distortion objective.
constexpr double kDefaultDistortionLambda = 0.1;

inline double det3(const double* a, const double* b, const double* c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

class SphereProblem {
 public:
  /// F: faces (ccw from outside); target: v^0, one unit vector per vertex; eps_fraction: the
  /// orientation bound as a fraction of the mean face's det 8 pi/|F|.
  SphereProblem(Faces F, Points target, double eps_fraction, ConstraintMode mode = ConstraintMode::PerFace,
                ObjectiveForm form = ObjectiveForm::Linear);

  int num_vertices() const { return n_; }
  int num_faces() const { return static_cast<int>(F_.rows()); }
  int num_variables() const { return 3 * n_; }
  int rows_per_face() const { return mode_ == ConstraintMode::Paper ? 3 : 1; }
  int num_orientation_constraints() const { return rows_per_face() * num_faces(); }
  /// |C| as the paper counts it: sphere + orientation (+ edge) constraints.
  int num_constraints() const { return n_ + num_orientation_constraints() + num_edge_constraints(); }

  // --- Edge constraints (paper eq. 13, the feature-guided step of Section 5): one row per
  //     undirected edge (i < j, mesh_edges order) after the orientation rows,
  //       c_e(x) = v_i . v_j  in  [value_e - band_e, value_e + band_e].
  //     Only back-ends with BackendInfo::edge_constraints state them; the others refuse the
  //     problem. A zero band is an equality (the paper's); with the sphere equalities that is more
  //     equalities (|V| + |E| = 4|V| - 6) than variables (3|V|), so interior-point solvers need a
  //     band > 0.
  /// Sets the edge rows: values and bands per edge in mesh_edges(F) order. Throws
  /// std::invalid_argument on a size mismatch or a negative / non-finite band.
  void set_edge_constraints(std::vector<double> values, std::vector<double> bands);
  int num_edge_constraints() const { return static_cast<int>(edge_values_.size()); }
  bool has_edge_constraints() const { return !edge_values_.empty(); }
  /// The mesh's undirected edges (lo, hi), in the order of the edge rows.
  std::vector<std::array<int, 2>> edges() const;
  ConstraintMode mode() const { return mode_; }
  ObjectiveForm objective_form() const { return form_; }

  // --- Objective kind (see ObjectiveKind). The default is the paper's.
  /// Switches to the distortion objective with rest = the input mesh's vertex positions (#V x 3,
  /// the problem's vertex order) and the paper's term weighted by lambda >= 0. Throws
  /// std::invalid_argument on a size mismatch, a negative / non-finite lambda or an input face of
  /// zero area.
  void set_distortion_objective(const Points& rest, double lambda);
  ObjectiveKind objective_kind() const { return kind_; }
  /// lambda of the distortion objective (0 for the paper's).
  double distortion_lambda() const { return lambda_; }
  /// The weight of eq. 8 in the objective: 1 (Paper) or lambda x 4 pi / |V| (Distortion).
  double paper_weight() const { return paper_weight_; }
  /// Distortion objective: face f's term A_f P_f (1 + 1 / Q_f) at x; with grad9 / hess81 non-null
  /// also its gradient (9, corners a, b, c x 3) and Hessian (9x9, row-major) in x. +infinity (and
  /// no derivatives) when Q_f <= 0.
  double face_distortion(int f, const double* x, double* grad9 = nullptr, double* hess81 = nullptr) const;
  /// The paper's term alone, times paper_weight(): value, gradient (3n) and its Hessian's constant
  /// diagonal (0 for the linear form, paper_weight() for the quadratic one).
  double paper_term(const double* x) const;
  void paper_term_gradient(const double* x, double* grad) const;
  double paper_term_curvature() const { return form_ == ObjectiveForm::Quadratic ? paper_weight_ : 0.0; }
  const Faces& faces() const { return F_; }
  const Points& target() const { return target_; }

  double eps_fraction() const { return eps_fraction_; }
  /// The bound on the raw det: eps = eps_fraction * 8 pi / |F|.
  double eps() const { return eps_fraction_ / scale_; }
  /// The factor s = |F| / (8 pi) the orientation rows are multiplied by.
  double orientation_scale() const { return scale_; }

  // --- Constraint layout: rows [0, n) are the sphere equalities c_i = 1; rows [n, m) the scaled
  //     orientation rows s * d_f >= eps_fraction (Paper mode: face f has rows n + 3f + {0,1,2}).
  void constraint_bounds(double* lower, double* upper, double infinity) const;

  double objective(const double* x) const;
  void objective_gradient(const double* x, double* grad) const;
  void constraints(const double* x, double* g) const;

  // Jacobian in triplet form: jacobian_nnz() entries, fixed structure.
  int jacobian_nnz() const { return 3 * n_ + 9 * num_orientation_constraints() + 6 * num_edge_constraints(); }
  void jacobian_structure(int* rows, int* cols) const;
  void jacobian_values(const double* x, double* values) const;

  // Hessian of the Lagrangian  sigma * Hf + sum_r lambda_r * H g_r  (Hf = 0), lower triangle
  // (row >= col) in triplet form: 3 diagonal entries per vertex and the 6 off-diagonal entries of
  // the skew 3x3 block of every edge; with edge rows also the 3 diagonal entries of every edge's
  // block (d2 (v_i . v_j) / dv_i dv_j = I). The distortion objective (full 3x3 vertex and edge
  // blocks) appends the 3 off-diagonal lower entries of every vertex block and the 3 diagonal
  // entries of every edge block (again after the edge rows' ones: duplicate triplets sum).
  int hessian_nnz() const {
    return 3 * n_ + (has_edge_constraints() ? 9 : 6) * static_cast<int>(edges_.size()) +
           (kind_ == ObjectiveKind::Distortion ? 3 * n_ + 3 * static_cast<int>(edges_.size()) : 0);
  }
  void hessian_structure(int* rows, int* cols) const;
  void hessian_values(const double* x, double sigma, const double* lambda, double* values) const;

  /// Raw dets d_f(x) of every face (unscaled).
  void face_dets(const double* x, double* dets) const;

 private:
  Faces F_;
  Points target_;
  double eps_fraction_;
  ConstraintMode mode_;
  ObjectiveForm form_;
  int n_;
  double scale_;
  std::vector<std::array<int, 2>> edges_;  // (hi, lo): hi > lo, block row hi, column lo
  // For face f and corner k: the edge of (F(f,k), F(f,k+1)) and whether F(f,k) is its hi end.
  std::vector<std::array<int, 3>> face_edge_;
  std::vector<std::array<bool, 3>> face_edge_hi_first_;
  std::vector<double> edge_values_, edge_bands_;  // per edge (edges_ order), empty: no edge rows
  ObjectiveKind kind_ = ObjectiveKind::Paper;
  double lambda_ = 0, paper_weight_ = 1;
  std::vector<std::array<double, 7>> rest_;  // Distortion: per face A_f, then w_a, w_b, w_c (2 each)
};

/// Default eps_fraction: eps = 1e-3 of the mean face's det.
constexpr double kDefaultEpsFraction = 1e-3;

}  // namespace sm
