#pragma once
// Feature regions and feature points (paper Section 5, Figures 4 and 6, Definition 2).
//
// Regions: a region growing over the vertices in ascending concavity intensity I (a watershed
// of I): a vertex whose already grown neighbours belong to no region starts one (a local minimum
// of I: a part touching the convex hull, e.g. a limb's tip); a vertex between regions is a saddle
// point of I, where the younger region (higher minimum) is merged into the older when its
// persistence, I(saddle) - min of the younger, is below `merge_persistence` (similar regions
// merged, lowest-persistence first because the sweep meets the saddles in ascending I). Rapid
// normal variation stops the growing: an edge whose two faces' normals differ by more than
// `crease_angle_deg` (a crease) is not grown across, so a sharp crease bounds a region. Faces take the region
// of the majority of their corners. Regions below `min_area_fraction` of the surface are then
// merged into the neighbour they share the longest boundary with, smallest first.
// Feature points: the region's lowest vertex of I (its minimum: the tip), and every local maximum
// of I whose persistence (the same sweep in descending I) is at least `point_persistence`, so that
// noise gives no points.
// Determinism: vertices are swept by (I, then distance from the area centroid, larger first), both
// invariant to rigid motion, uniform scale (I relative to sqrt(area)) and re-ordering; region ids
// are numbered by decreasing area; areas and boundary lengths equal within 1e-9 (relative) count
// as equal. Only exact ties of both sweep keys fall back to the vertex index. On a shape with exact
// symmetries the values that decide between symmetric alternatives differ by rounding only, so the
// result is one of the symmetric alternatives, which one depending on the rounding.
#include <vector>

#include "concavity.hpp"
#include "mesh.hpp"

namespace sm::features {

struct RegionOptions {
  double merge_persistence = 0.005; ///< saddle - minimum, relative to sqrt(area): below it regions merge
  double crease_angle_deg = 80;     ///< edges whose faces' normals differ by more are not grown across
  double min_area_fraction = 0.01;  ///< smaller regions are merged into a neighbour
  double point_persistence = 0.01;  ///< maxima of I with a smaller persistence are no feature points
};

struct Region {
  double area = 0;                          ///< surface area of its faces
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< area centroid of its faces (off the surface)
  int centre_vertex = -1;                   ///< its vertex closest to the centroid
  int tip_vertex = -1;                      ///< its vertex of lowest I
  double min_intensity = 0, mean_intensity = 0;  ///< relative I
  int faces = 0;
};

struct FeatureRegions {
  std::vector<int> face_region;   ///< #F, region id of every face
  std::vector<int> vertex_region; ///< #V, region of the vertex after the sweep and the merges
  std::vector<Region> regions;    ///< by decreasing area
  std::vector<int> feature_points;///< vertices (tips of the regions, then persistent maxima of I)
  int minima = 0;                 ///< regions started by the sweep (before any merge)
  int merged_by_persistence = 0, merged_small = 0;
  double time_s = 0;
};

/// Segments a closed mesh into feature regions. `concavity` is concavity_intensity(mesh).
FeatureRegions feature_regions(const TriMesh& mesh, const ConcavityResult& concavity, const RegionOptions& options = {});

}  // namespace sm::features
