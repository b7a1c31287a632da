#pragma once
// Overlay (merging) of two certified spherical maps (paper Section 4) and projection of the merged
// vertices onto both meshes: the common topology through which A morphs into B.
//
// The merged mesh has every vertex of A, every vertex of B and every crossing of an edge of A with
// an edge of B (V = V_A + V_B + K); its faces fan-triangulate the convex regions "face of A
// intersected with face of B" (F = 2V - 4). Every combinatorial decision is an exact orientation
// predicate on the stored doubles; exact degeneracies (a vertex of one map on an edge or vertex of
// the other, overlapping arcs) are resolved by a small seeded random rotation of B's sphere.
#include <vector>

#include "attributes.hpp"
#include "mesh.hpp"

namespace sm {

struct OverlayOptions {
  unsigned seed = 1;          ///< seed of the random rotation used to resolve degeneracies
  int max_retries = 8;        ///< rotations tried before giving up (then throw std::runtime_error)
  /// Angle (radians) of the first resolving rotation; retry k uses rotation_angle * 10^(k-1)
  /// (capped at pi). Small, so the A-B correspondence of the maps is kept (the morph is unchanged
  /// to the eye) while the exact coincidences disappear.
  double rotation_angle = 1e-6;
};

struct OverlayResult {
  TriMesh on_a;               ///< merged topology with positions on mesh A
  TriMesh on_b;               ///< same faces and vertex order, positions on mesh B
  Points sphere;              ///< merged vertices on the unit sphere (A's sphere frame)
  std::vector<int> face_a, face_b;   ///< per merged face: containing face of A / of B
  /// The vertex correspondence (paper Section 4): where each vertex of A lies on mesh B and each
  /// vertex of B on mesh A. a_in_b_face[i] is the face of B whose spherical triangle contains A's
  /// vertex i and row i of a_in_b_bary its gnomonic barycentric coordinates for the corners
  /// b.F(face, 0..2) (non-negative, summing to 1), the ones its position on B was projected with:
  /// on_b.V.row(i) = sum_k a_in_b_bary(i, k) * b.V.row(b.F(a_in_b_face[i], k)) up to rounding.
  /// b_in_a_face, b_in_a_bary: the same for B's vertex j on A (merged vertex V_A + j).
  std::vector<int> a_in_b_face, b_in_a_face;
  Points a_in_b_bary, b_in_a_bary;
  /// How every merged vertex's position on A is combined from A's vertices, and likewise on B:
  /// on_a.V.row(m) = sum_k a_weight(m, k) * a.V.row(a_source(m, k)) up to rounding. A vertex of A:
  /// itself with weight 1; a vertex of B: the corners of the face of A containing it (b_in_a_bary);
  /// a crossing: the two ends of the edge of A it lies on (the third weight 0, its source the first
  /// end). The weights are non-negative and sum to 1; carry_attributes() uses them.
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> a_source, b_source;
  Points a_weight, b_weight;
  int num_a_vertices = 0, num_b_vertices = 0, num_intersections = 0;  ///< V_A, V_B, K
  int retries = 0;            ///< rotations applied to resolve degeneracies (0 = none needed)
  Eigen::Matrix3d rotation_b = Eigen::Matrix3d::Identity(); ///< rotation applied to S_B
  /// Phases: locate = checks of the inputs (certificates, rotated B) and the seed point location
  /// (one vertex of each map, by a scan); trace = tracing every edge of A across B and of B across A
  /// (this walk also locates all other vertices) and matching the crossings; triangulate = the
  /// merged half-edge graph, its regions and their fans; project = positions on A and on B.
  /// Attempts abandoned for a degeneracy count in the phase where they stopped.
  double time_locate_s = 0, time_trace_s = 0, time_triangulate_s = 0, time_project_s = 0;
};

/// Overlays the spherical map sphere_a (#V_A x 3) of mesh a with sphere_b (#V_B x 3) of mesh b.
/// Merged vertices are ordered: A's vertices (same indices), then B's (offset V_A), then the K
/// crossings. sphere rows of B's vertices are rotation_b * sphere_b rows.
/// Throws sm::InputError if either map is not certified valid (says which and why) or a mesh is
/// not a closed manifold triangle mesh; std::runtime_error when no rotation within max_retries
/// removed every exact degeneracy.
OverlayResult overlay_spherical_meshes(const TriMesh& a, const Points& sphere_a, const TriMesh& b,
                                       const Points& sphere_b, const OverlayOptions& options = {});

/// A per-vertex quantity of A (values: one row per vertex of A), or of B when side_b, at the merged
/// vertices: row m = sum_k weight(m, k) * values.row(source(m, k)). E.g. the inputs' vertex normals,
/// so that the merged mesh is shaded as A at t = 0 and as B at t = 1.
Eigen::MatrixXd carry_vertex_values(const OverlayResult& overlay, bool side_b, const Eigen::MatrixXd& values);

/// A's and B's attributes (attributes.hpp) on the merged mesh's vertices and faces, combined by the
/// weights that give the merged positions: a merged vertex's colour from A is
/// sum_k a_weight(m, k) * colour_A(a_source(m, k)); the texture coordinates of a merged corner
/// from the corners of the face of A that contains the merged face (so a face crossing a seam of A
/// takes the coordinates of its own side). Per-corner results are indexed (equal rows merged); the
/// texture image is shared, not copied.
struct MergedAttributes {
  SurfaceAttributes a, b;  ///< on overlay.on_a.F (= on_b.F)
  double time_s = 0;
};
MergedAttributes carry_attributes(const OverlayResult& overlay, const Faces& faces_a, const SurfaceAttributes& attributes_a,
                                  const Faces& faces_b, const SurfaceAttributes& attributes_b);

}  // namespace sm
