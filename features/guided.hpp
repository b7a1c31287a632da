#pragma once
// Feature-guided re-optimization of B's sphere map (paper Section 5, eqs. 12-13), and user
// landmarks.
//
// Given certified maps S_A, S_B and pairs (a_k, b_k) of vertices, the aim is S_B(b_k) = S_A(a_k).
//  - rotation: the closed form of the paper's step. Eq. 13 fixes every edge's arc length, and a
//    triangulated sphere with all edge lengths fixed and its orientation kept is rigid, so the
//    feasible set of eqs. 9 + 13 is S_B up to rotation, and eq. 12 (maximise sum S_A(a_k) . v_{b_k})
//    is solved by the best rotation of the pairs (orthogonal Procrustes with det = +1).
//  - paper: eq. 12 + eq. 9 + eq. 13 (+ orientation, eq. 10) stated as published through the common
//    problem on Ipopt, |C| = |V| + 3|F| + |E|. Eq. 13's equalities are |V| + |E| = 4|V| - 6 > 3|V|
//    equalities in 3|V| unknowns (Ipopt refuses: too few degrees of freedom), so each edge row is
//    held in a band of `edge_band` times its value's distance from 1 (a relative arc-length band).
//    The rotation Ipopt's end map makes with S_B is reported beside the closed form's.
//  - elastic (default): non-rigid, so that the pairs meet. After the closed-form rotation, the
//    pairs' displacements on the sphere are extended biharmonically over B's mesh (squared graph
//    Laplacian, the pairs fixed: smooth, where a harmonic field would be a spike at every pair), every vertex's target is its rotated position moved by that field, the
//    pairs' targets are their partners weighted by `landmark_weight`, and the common problem
//    (objective eq. 8 about these targets, eq. 9, eq. 10) is solved from the rotated map by a
//    back-end whose iterates are all valid maps (newton), ending on the certificate.
#include <string>
#include <vector>

#include "mesh.hpp"
#include "solver.hpp"

namespace sm::features {

struct Landmark {
  int a = 0, b = 0;  ///< vertex of A, vertex of B
};

/// Reads a landmark file: one pair `vertex_of_A vertex_of_B` (0-based) a line, `#` comments and
/// blank lines ignored. Throws sm::InputError naming the file and line for a malformed line, a
/// vertex out of range, a vertex of A or of B used twice, or fewer than `min_pairs` pairs.
std::vector<Landmark> read_landmarks(const std::string& path, int vertices_a, int vertices_b, int min_pairs = 1);

enum class GuidedMode { Rotation, Paper, Elastic };
const char* to_string(GuidedMode m);
/// "rotation" | "paper" | "elastic"; throws std::invalid_argument otherwise.
GuidedMode parse_guided_mode(const std::string& s);

struct GuidedOptions {
  GuidedMode mode = GuidedMode::Elastic;
  std::string backend;                ///< empty: newton for elastic, ipopt for paper
  double eps_fraction = 1e-3;         ///< orientation bound, as for param
  double landmark_weight = 10;        ///< elastic: weight of a pair's pull relative to a vertex's target
  /// Pairs whose angle after the closed-form rotation exceeds outlier_factor x the median angle
  /// (and 0.05 rad) are dropped as mismatches and the rotation recomputed, until none is dropped
  /// (0: keep every pair). User landmarks are never dropped (see guide_sphere_map).
  double outlier_factor = 3;
  double edge_band = 1e-2;            ///< paper: |v_i . v_j - c| <= edge_band * (1 - c) (Ipopt: 3000 iterations without convergence at 1e-3 on a 440-V pair, 50 at 1e-2)
  SolverOptions solver;
};

struct GuidedResult {
  Points sphere;                      ///< the new map of B (certified unless valid is false)
  Certificate certificate;
  bool valid = false;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< closed form, applied as x -> R x
  /// Residuals: angle (radians) between S_B(b_k) and S_A(a_k) over the pairs kept (`used`), mean
  /// and max, before anything, after the closed-form rotation, and on the result.
  double residual_before = 0, residual_before_max = 0;
  double residual_rotated = 0, residual_rotated_max = 0;
  double residual_after = 0, residual_after_max = 0;
  std::vector<Landmark> used;         ///< the pairs kept (all but the outliers)
  std::vector<Landmark> outliers;     ///< the pairs dropped as mismatches
  bool solved = false;                ///< a back-end ran (paper / elastic)
  SolverSummary solve;
  int constraints = 0;                ///< |C| of the problem solved
  /// paper: angle (radians) between the rotation Ipopt's map makes with S_B (best fit over all
  /// vertices) and the closed form; and the largest distance of the map from a rigid rotation.
  double rotation_disagreement = 0, rigidity_error = 0;
  double time_rotation_s = 0, time_s = 0;
  std::string message;
};

/// Re-optimizes B's certified map sphere_b (of mesh_b) towards sphere_a at the pairs. Throws
/// std::invalid_argument for an empty pair list, a pair out of range or an unknown back-end.
/// The first `protected_pairs` pairs (user landmarks) are never dropped as outliers.
GuidedResult guide_sphere_map(const TriMesh& mesh_b, const Points& sphere_b, const Points& sphere_a,
                              const std::vector<Landmark>& pairs, const GuidedOptions& options = {},
                              int protected_pairs = 0);

}  // namespace sm::features
