#pragma once
// Distortion of a spherical map, the figures users compare maps by (BFF, Choi's conformal map and
// surface-maps report them): per face, the singular values sigma1 >= sigma2 of the linear map from
// the mesh triangle to the map's chord triangle (the piecewise-linear map surface -> sphere), with
// the mesh scaled to the same total area as the chord triangles ("at equal total area").
//   conformal distortion  sigma1 / sigma2 (1: angles kept), area-weighted mean and max
//   area distortion       |log(sigma1 sigma2)| (0: areas kept), area-weighted mean and max
//   L2 stretch            sqrt(sum_f A_f (sigma1^2 + sigma2^2) / 2 / sum_f A_f) (Sander et al. 2001; 1 at best)
//   Linf stretch          max_f sigma1
// Faces of zero area on either side are left out and counted.
#include "mesh.hpp"

namespace sm {

struct MapDistortion {
  double conformal_mean = 0, conformal_max = 0;
  double area_log_mean = 0, area_log_max = 0;
  double stretch_l2 = 0, stretch_linf = 0;
  int degenerate_faces = 0;  ///< left out (zero area in the mesh or on the sphere)
};

/// Distortion of the map sphere (#V x 3, the mesh's vertex order) of mesh. Throws
/// std::invalid_argument on a size mismatch.
MapDistortion map_distortion(const TriMesh& mesh, const Points& sphere);

/// Per face, the singular values (sigma1 >= sigma2) of the same linear maps as map_distortion
/// (#F x 2); a degenerate face (left out by map_distortion) has (0, 0). For pictures coloured by
/// distortion (sm_figures). Throws std::invalid_argument on a size mismatch.
Eigen::MatrixX2d face_singular_values(const TriMesh& mesh, const Points& sphere);

}  // namespace sm
