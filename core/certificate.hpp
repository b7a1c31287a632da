#pragma once
// Exact validity certificate of a spherical map (see docs/method.md, "The certificate": what
// bijective means here).
//
// A map X (one point per vertex) of a closed genus-0 triangle mesh is certified valid when
//  1. every face is positively oriented: sign(det(x_a, x_b, x_c)) > 0, decided by an exact
//     predicate on the stored doubles (CGAL's filtered orientation of (origin, x_a, x_b, x_c));
//  2. the signed spherical areas of the faces (geodesic triangles through the normalised points,
//     Van Oosterom-Strackee) sum to 4 pi: a degree-1 cover, so no face wraps twice around a
//     vertex (by Riemann-Hurwitz a degree-1 branched cover of the sphere has no branch points);
//  3. every point has |x| = 1 within unit_tolerance.
#include <string>

#include "mesh.hpp"

namespace sm {

struct CertificateOptions {
  double unit_tolerance = 1e-9;   ///< max allowed | |x_i| - 1 |
  double cover_tolerance = 1e-6;  ///< max allowed | area_sum / (4 pi) - 1 |
};

struct Certificate {
  bool valid = false;
  bool orientation_ok = false;   ///< no face with det <= 0 (exact)
  bool cover_ok = false;         ///< area sum is 4 pi
  bool unit_ok = false;          ///< all points on the unit sphere within tolerance
  bool finite = false;           ///< all coordinates finite (otherwise nothing else is checked)
  int flipped_faces = 0;         ///< faces with exact det < 0
  int degenerate_faces = 0;      ///< faces with exact det == 0
  int first_bad_face = -1;       ///< a face with det <= 0, or -1
  double min_det = 0;            ///< min over faces of det(x_a, x_b, x_c) (floating point, its sign
                                 ///< corrected to the exact one: valid implies min_det > 0)
  int min_det_face = -1;
  double area_sum = 0;           ///< sum of signed spherical areas
  double cover = 0;              ///< area_sum / (4 pi); 1 for a valid map
  double max_unit_deviation = 0; ///< max | |x_i| - 1 |
  int faces_checked = 0;         ///< number of faces examined (0 when not finite)
  CertificateOptions options;    ///< the tolerances the certificate was issued under

  /// Multi-line human-readable report.
  std::string report() const;
};

/// Certifies X (#V x 3) as a spherical map of the faces F. Never throws for bad geometry.
Certificate certify_sphere_map(const Faces& F, const Points& X, const CertificateOptions& options = {});

/// Signed area of the geodesic triangle through the normalised a, b, c, in (-2 pi, 2 pi).
double spherical_triangle_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Exact sign of det(a, b, c): +1, 0 or -1.
int orientation_sign(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);
/// The same on raw x, y, z triples (for inner loops over row-major Points).
int orientation_sign(const double* a, const double* b, const double* c);

}  // namespace sm
