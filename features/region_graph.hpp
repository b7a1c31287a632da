#pragma once
// Region adjacency graph (paper Section 5, Figure 5): a node per feature region, an edge between
// regions that share a mesh edge, weighted by the geodesic distance between the regions' centre
// vertices (the vertex closest to each region's area centroid). Geodesics: Dijkstra on the mesh's
// edge graph (edge lengths), an upper bound of the exact surface geodesic that converges to it
// under refinement; it is run from every centre and stops once the adjacent centres are settled.
// Graph reduction: edges longer than `reduce_factor` times the median edge are removed, so that
// the matching compares local neighbourhoods (the paper's motivation); degrees are counted in the
// reduced graph.
#include <vector>

#include "mesh.hpp"
#include "regions.hpp"

namespace sm::features {

struct RegionGraphOptions {
  double reduce_factor = 2.0;  ///< edges longer than this times the median edge length are removed
};

struct RegionEdge {
  int a = 0, b = 0;           ///< region ids, a < b
  double geodesic = 0;        ///< between the centre vertices, in mesh units
  double shared_boundary = 0; ///< length of the boundary the two regions share
  bool kept = true;           ///< survives the reduction
};

struct RegionGraph {
  std::vector<RegionEdge> edges;  ///< every adjacency, sorted by (a, b)
  std::vector<int> degree;        ///< per region, in the reduced graph
  double median_geodesic = 0;
  int removed = 0;
  double time_s = 0;
};

RegionGraph region_graph(const TriMesh& mesh, const FeatureRegions& regions, const RegionGraphOptions& options = {});

/// Dijkstra distances along mesh edges from `source`, stopping once every vertex in `targets` is
/// settled (others may stay at infinity). #V entries.
std::vector<double> edge_geodesics(const TriMesh& mesh, const VertexFaces& neighbours, int source,
                                   const std::vector<int>& targets);

}  // namespace sm::features
