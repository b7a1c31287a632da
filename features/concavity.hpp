#pragma once
// Concavity intensity (paper Section 5, Definition 1): the distance of every vertex from the
// convex hull of the mesh. For a point inside a convex polytope that distance is the smallest
// distance to the planes of the hull's facets, so I(v) = min_h (n_h . (q_h - v)) over the hull
// facets h (outward unit normal n_h, a point q_h of the facet); hull vertices get 0.
// Invariant to rigid motion; `relative` divides by sqrt(surface area) so that thresholds mean the
// same at every scale.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mesh.hpp"

namespace sm::features {

struct ConcavityResult {
  Eigen::VectorXd intensity;   ///< I(v), #V, in the mesh's units (>= 0)
  Eigen::VectorXd relative;    ///< I(v) / sqrt(area), #V
  double scale = 0;            ///< sqrt(surface area)
  int hull_vertices = 0, hull_facets = 0;
  double time_s = 0;
};

/// I(v) for every vertex of a closed mesh (the hull by CGAL's convex_hull_3 with exact predicates).
/// Throws sm::InputError for a mesh whose points span no volume (all coplanar).
ConcavityResult concavity_intensity(const TriMesh& mesh);

}  // namespace sm::features
