#pragma once
// Automatic alignment and matching of two models' features (paper Section 5, eq. 11).
//
// Both models are normalised (centred on the area centroid, scaled to unit sqrt(area)). A set of
// candidate rotations of A onto B is tried: the paper's (the two highest-degree regions of the
// reduced graphs paired: the rotation taking one centroid direction onto the other, and a spin
// about it, `spins` angles), and the principal-axes frames with the four proper sign choices
// (the mirror-symmetric alternatives the paper warns about, as rotations), and the identity (the
// frames as given, preferred by a margin: models of one kind usually share a frame). For each candidate the
// regions are paired optimally (Hungarian method, not greedily) by eq. 11,
//     s_ij = |R c_i - c_j| * max(a_i, a_j) / min(a_i, a_j) * max(d_i, d_j) / min(d_i, d_j),
// (centroids c, area fractions a, reduced-graph degrees d + 1, so that isolated nodes have a
// ratio), then the rotation is refined by the best rotation of the paired centroids (weighted by
// the smaller area) and the pairing redone, until the cost stops falling. The cheapest candidate
// wins; pairs above `max_region_cost` are dropped. Feature points are then paired inside every
// matched region pair, optimally by distance after rotating and translating the regions'
// centroids together, pairs farther than `max_point_distance` (sqrt(area) units) dropped.
#include <string>
#include <vector>

#include "concavity.hpp"
#include "region_graph.hpp"
#include "regions.hpp"

namespace sm::features {

struct FeatureOptions {
  RegionOptions regions;
  RegionGraphOptions graph;
};

/// What the feature stage finds on one model.
struct ModelFeatures {
  ConcavityResult concavity;
  FeatureRegions regions;
  RegionGraph graph;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< area centroid
  double scale = 1;                                  ///< sqrt(area)
  double time_s = 0;
};

/// Concavity, regions and graph of one closed mesh.
ModelFeatures analyse_features(const TriMesh& mesh, const FeatureOptions& options = {});

struct MatchOptions {
  int spins = 12;                  ///< spin angles about the highest-degree pair's axis
  bool principal_axes = true;      ///< also try the four proper principal-axes alignments
  int refine_iterations = 8;
  /// The identity (the models' frames as given) is a candidate too, its cost multiplied by this:
  /// another rotation is taken only when it is cheaper than margin x the identity's cost.
  double given_frame_margin = 1.0;
  double max_region_cost = 1.0;    ///< eq. 11 pairs above this are not matched
  double max_point_distance = 0.2; ///< feature points farther apart (sqrt(area) units) are not paired
};

struct RegionPair {
  int a = 0, b = 0;
  double cost = 0;  ///< eq. 11 under the final rotation
};

struct PointPair {
  int vertex_a = 0, vertex_b = 0;
  int region_a = 0, region_b = 0;
  double distance = 0;  ///< after the alignment, sqrt(area) units
};

struct FeatureMatch {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< normalised A -> normalised B
  std::string alignment;         ///< which candidate won ("degree spin k", "axes +-+")
  int candidates = 0;
  double cost = 0;               ///< sum of eq. 11 over the optimal pairing (before the drop)
  std::vector<RegionPair> regions;
  std::vector<PointPair> points;
  double time_s = 0;
};

FeatureMatch match_features(const TriMesh& a, const ModelFeatures& fa, const TriMesh& b, const ModelFeatures& fb,
                            const MatchOptions& options = {});

/// Optimal assignment (Hungarian method, O(n^2 m)) minimising the summed cost of a rows x cols
/// matrix: returns for every row its column, or -1 where rows > cols leaves it unassigned. Every
/// column is used at most once; min(rows, cols) rows are assigned.
std::vector<int> optimal_assignment(const Eigen::MatrixXd& cost);

}  // namespace sm::features
