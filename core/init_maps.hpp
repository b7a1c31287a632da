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
//  - auto: laplace, falling back to tutte when laplace does not unfold.
// barycentric and tutte results are rotated (best rotation, Kabsch) onto the target v^0, which
// does not change their validity.
#include <string>

#include "certificate.hpp"
#include "mesh.hpp"

namespace sm {

enum class InitMethod { Auto, Laplace, Barycentric, Tutte };
const char* to_string(InitMethod m);
/// Parses "auto", "laplace", "barycentric", "tutte"; throws std::invalid_argument otherwise.
InitMethod parse_init_method(const std::string& s);

struct InitOptions {
  int laplace_max_iterations = 5000;  ///< cap of the smoothing loop
  int laplace_stall_iterations = 500; ///< give up when the fold count has not improved for this long
  int laplace_extra_iterations = 20;  ///< at most this many smoothing steps after unfolding, taken
                                      ///< only while min det is below laplace_min_det_fraction
  double laplace_min_det_fraction = 1e-3;  ///< of the mean face's det 8 pi/|F| (the default eps)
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
};

/// Computes the initial map. target: v^0 (#V x 3, unit vectors, eq. 7); mesh must be closed,
/// manifold, connected, genus 0, outward oriented.
InitResult initial_map(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& options = {});

InitResult barycentric_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});
InitResult laplace_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});
InitResult tutte_init(const TriMesh& mesh, const Points& target, const InitOptions& options = {});

/// Best rotation R (det R = +1) minimising sum |R x_i - t_i|^2, applied to X in place.
void rotate_onto(Points& X, const Points& target);

}  // namespace sm
