#pragma once
// Levels of detail: edge-collapse decimation to a target vertex count with OpenMesh's Decimater
// (quadric error priority, guarded against normal flips and slivers), for reproducing the
// paper's LOD series (Tables 1-2) from one fine mesh.
#include <string>

#include "mesh.hpp"
#include "topology.hpp"

namespace sm {

struct DecimateOptions {
  int target_vertices = 0;            ///< wanted |V| of the result (> 3, <= the input's |V|)
  double tolerance_fraction = 0.03;   ///< accepted |V - target| / target (the result must be within)
  double max_normal_deviation_deg = 60.0;  ///< a collapse may turn no face normal by more than this
  double max_aspect_ratio = 20.0;     ///< a collapse may not create a face with a worse aspect ratio
};

struct DecimateResult {
  TriMesh mesh;                 ///< the decimated mesh (compact indices, outward orientation)
  TopologyReport topology;      ///< sm::analyse_topology of the result (accepted, genus 0)
  int collapses = 0;            ///< edge collapses performed
  int guard_relaxations = 0;    ///< times the flip/aspect guards had to be relaxed to reach the target
};

/// Decimates a closed, manifold, genus-0 mesh to options.target_vertices. Throws InputError when the
/// input is not accepted by analyse_topology, when the target is out of range, or when the result
/// is not within tolerance_fraction of the target or is not closed, manifold and genus 0.
DecimateResult decimate_to_vertices(const TriMesh& mesh, const DecimateOptions& options);

}  // namespace sm
