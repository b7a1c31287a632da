#pragma once
// Initial spherical maps (paper Section 3.2), each reported with its own iterations, time and
// certificate.
//  - barycentric: poles at the mesh's diameter pair; latitude theta from a Laplace problem
//    (uniform weights) with the poles fixed, longitude phi from a second Laplace problem across a
//    cut path (date line) from pole to pole with a 2 pi jump; (theta, phi) to the sphere.
//  - laplace: eq. 7 (central projection about the area centroid), then area-weighted projected
//    Laplacian smoothing v_i <- normalize(sum_{faces k at i} a_k c_k) until no face is folded;
//    capped, and reported as failed when it does not unfold.
//  - tutte: valid by construction: remove one vertex's star, Tutte-embed the remaining disk with
//    convex (mean-value) weights inside a circle, inverse stereographic projection with the
//    removed vertex at the pole, then Moebius balancing against clustering.
//  - auto: laplace, falling back to tutte when laplace does not unfold (sm::AutoStarts in
//    starts/multilevel.hpp goes on to the multilevel start when tutte is unusable in floating
//    point, or when the back-end cannot leave the start it was given).
//  - multilevel: coarse-to-fine (solve a decimated mesh, re-insert vertices validly); it needs a
//    back-end, so it is declared in starts/multilevel.hpp (sm::multilevel_init, target
//    sm_multilevel), not in initial_map.
//  - given: a map supplied by the caller (`param --start FILE`); only named here, for records.
// barycentric and tutte results are rotated (best rotation, Kabsch) onto the target v^0, which
// does not change their validity.
// One file per algorithm in starts/: laplace.cpp, tutte.cpp, barycentric.cpp, unfold.cpp
// (unfold_locally), rotation.cpp (best_rotation, rotate_onto), auto.cpp (names, initial_map and the
// auto chain); their shared helpers in start_internal.hpp. Target sm_starts (above core only).
#include <string>

#include "certificate.hpp"
#include "mesh.hpp"
#include "problem.hpp"

namespace sm {

enum class InitMethod { Auto, Laplace, Barycentric, Tutte, Multilevel, Given };
const char* to_string(InitMethod m);
/// Parses "auto", "laplace", "barycentric", "tutte", "multilevel"; throws std::invalid_argument otherwise.
InitMethod parse_init_method(const std::string& s);

struct InitOptions {
  int laplace_max_iterations = 5000;  ///< cap of the smoothing loop
  int laplace_stall_iterations = 500; ///< give up when the fold count has not improved for this long
  int laplace_extra_iterations = 20;  ///< at most this many smoothing steps after unfolding, taken
                                      ///< only while min det is below laplace_min_det_fraction
  double laplace_min_det_fraction = 1e-3;  ///< of the mean face's det 8 pi/|F| (the default eps)
  /// The objective the multilevel start's level solves minimise (MultilevelOptions::objective):
  /// sm::run_param sets it to the request's objective.
  ObjectiveKind level_objective = ObjectiveKind::Paper;
  double level_objective_lambda = kDefaultDistortionLambda;
};

struct InitResult {
  Points X;                       ///< #V x 3 points on the unit sphere
  InitMethod method;              ///< the method that produced X (for auto: laplace or tutte)
  bool success = false;           ///< X is certified valid
  int iterations = 0;             ///< smoothing iterations (laplace), linear-solver iterations or 0
  double time_s = 0;
  std::string message;            ///< why it failed, or notes (e.g. "laplace did not unfold; tutte used")
  Certificate certificate;        ///< certificate of X
  std::vector<InitResult> attempts; ///< for auto: every method tried, in order (without nesting)
  /// (auto, sm::AutoStarts) why auto passed over this start: it did not unfold, is not valid, has
  /// too many floating-point dets <= 0, or the back-end could not leave it; empty for the one used
  std::string left_because;
};

/// Computes the initial map. target: v^0 (#V x 3, unit vectors, eq. 7); mesh must be closed,
/// manifold, connected, genus 0, outward oriented. Throws std::invalid_argument for Multilevel and Given.
InitResult initial_map(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& options = {});

InitResult barycentric_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});
InitResult laplace_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});
InitResult tutte_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});

/// Options of unfold_locally().
struct LocalUnfoldOptions {
  int max_rounds = 200;          ///< rounds of shrinking the blend weights before giving up
  double shrink = 0.5;           ///< a vertex of a face below the bound has its weight multiplied by this
  double ramp = 0.25;            ///< weights may grow by at most this per ring away from a shrunk vertex
  double min_det_fraction = 1e-3;///< bound on det, as a fraction of the mean face's det 8 pi/|F|
                                 ///< (per face: lowered to half its det at the start when that is below)
};

/// Pulls a valid map towards the target wherever that keeps it valid: every vertex becomes
/// normalize((1 - w_i) start_i + w_i target_i) with blend weights w_i in [0, 1], at first all 1
/// (the target itself, eq. 7); the weights of the vertices of faces whose det is below the bound
/// (folded or too thin) are shrunk, with a ramp of ring width 1/ramp around them, until no face
/// is below the bound and the exact certificate holds. Where the target is already a valid map
/// locally it is kept unchanged, so that the result starts much nearer the optimum of eq. 8 than
/// a globally smoothed map. w = 0 everywhere is the start itself, so the result is valid whenever
/// the start is (certified; if the rounds run out, the start is returned). iterations = rounds;
/// method = the start's method is not known here, so Laplace is reported and message says what
/// was done. Throws std::invalid_argument on mismatched sizes.
InitResult unfold_locally(const TriMesh& mesh, const Points& target, const Points& start,
                          const LocalUnfoldOptions& options = {});

/// Best rotation R (det R = +1) minimising sum w_i |R x_i - t_i|^2 (orthogonal Procrustes /
/// Kabsch with the determinant fix; w = 1 when weights is empty). Identity for empty or
/// non-finite input. Throws std::invalid_argument on mismatched sizes.
Eigen::Matrix3d best_rotation(const Points& X, const Points& target, const Eigen::VectorXd& weights = {});

/// X <- X R^T with R = best_rotation(X, target).
void rotate_onto(Points& X, const Points& target);

}  // namespace sm
