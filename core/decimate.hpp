#pragma once
// Levels of detail: edge-collapse decimation to a target vertex count with OpenMesh's Decimater
// (quadric error priority, guarded against normal flips and slivers), for reproducing the
// paper's LOD series (Tables 1-2) from one fine mesh; and Loop subdivision (OpenMesh's
// Subdivider), for scaling series above the finest mesh at hand.
#include <string>
#include <vector>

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

/// One halfedge collapse: vertex `removed` is merged into vertex `kept` (indices of the input
/// mesh). Every face that held both disappears; every other face of `removed` gets `kept` instead.
struct Collapse {
  int removed = 0;
  int kept = 0;
};

/// The collapses decimate_to_vertices performs (same priority, guards and relaxation), in order,
/// in the input's vertex indices, without the tolerance requirement: decimation stops at the
/// target or where the relaxed guards block it. Replaying them on the input's faces (each face's
/// vertices mapped through the chain of collapses) gives every intermediate mesh; undoing them
/// in reverse order is a progressive mesh (Hoppe 1996). Throws InputError like
/// decimate_to_vertices for an unaccepted input or a target outside 4..|V|.
std::vector<Collapse> collapse_sequence(const TriMesh& mesh, const DecimateOptions& options,
                                        int* guard_relaxations = nullptr);

/// Loop subdivision (OpenMesh::Subdivider::Uniform::LoopT) applied `times` times: every face
/// split into 4, positions smoothed by Loop's rules, so |V| -> |V| + |E| (about 4x) per round and
/// the shape stays that of the input. Throws InputError when the input is not accepted by
/// analyse_topology or times is outside 0..5.
TriMesh loop_subdivide(const TriMesh& mesh, int times);

}  // namespace sm
