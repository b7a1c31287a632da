#pragma once
// Checks that a triangle mesh is a valid input for spherical parameterization: closed,
// 2-manifold (edges and vertices), one component, genus 0, no repeated or duplicate faces, no
// unused vertices; and consistent outward orientation (faces are re-oriented where needed).
#include <string>
#include <vector>

#include "mesh.hpp"
#include "mesh_io.hpp"

namespace sm {

struct TopologyReport {
  int vertices = 0, edges = 0, faces = 0;
  int components = 0;             ///< connected components of the faces (unused vertices not counted)
  int boundary_edges = 0;         ///< edges with one face
  int nonmanifold_edges = 0;      ///< edges with more than two faces
  int nonmanifold_vertices = 0;   ///< vertices whose faces form more than one fan
  int unused_vertices = 0;        ///< vertices referenced by no face
  int degenerate_faces = 0;       ///< faces that repeat a vertex index
  int duplicate_faces = 0;        ///< faces with the same vertex set as an earlier face
  int euler_characteristic = 0;   ///< V - E + F
  int genus = -1;                 ///< (2 - chi) / 2 when closed, manifold, connected, orientable, no unused vertex; else -1
  bool orientable = true;         ///< false when closed and manifold (per component) but no consistent orientation exists
  int inconsistent_edges = 0;     ///< interior edges whose two faces disagree in orientation
  bool outward = true;            ///< signed volume >= 0 (after making orientation consistent)
  bool accepted = false;
  std::vector<std::string> problems;  ///< human-readable reasons it is not accepted
};

/// Signed volume enclosed by the faces (positive for outward orientation), computed about the
/// bounding box's centre so that it keeps its sign for meshes far from the origin.
double signed_volume(const TriMesh& mesh);

/// Analyses the topology. Does not modify the mesh.
TopologyReport analyse_topology(const TriMesh& mesh);

/// Makes face orientation consistent and outward (positive signed volume). Requires a closed,
/// manifold, connected mesh. Returns the number of faces that were flipped.
int orient_outward(TriMesh& mesh);

struct LoadedMesh {
  TriMesh mesh;
  TopologyReport topology;
  ReadInfo read;
  int reoriented_faces = 0;
  SurfaceAttributes attributes;  ///< colours, texture coordinates and image (per-corner rows follow the reorientation)
};

/// read_mesh + analyse_topology + orient_outward. Throws InputError naming the file and every
/// problem found when the mesh is not accepted.
LoadedMesh load_and_check_mesh(const std::string& path);

/// Same checks for a mesh already in memory (name used in messages).
void check_mesh_or_throw(TriMesh& mesh, const std::string& name, TopologyReport* report = nullptr,
                         int* reoriented = nullptr);

}  // namespace sm
