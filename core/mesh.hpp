#pragma once
// Triangle mesh as plain arrays: V (#V x 3, row-major so a vertex's x,y,z are contiguous, which is
// also the layout of the optimization variables) and F (#F x 3 vertex indices, counter-clockwise
// seen from outside).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace sm {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct TriMesh {
  Points V;  ///< #V x 3 vertex positions
  Faces F;   ///< #F x 3 vertex indices per face

  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_faces() const { return static_cast<int>(F.rows()); }
};

/// Undirected edges (i < j), each once, sorted. For a closed triangle mesh |E| = 3|F|/2.
std::vector<std::array<int, 2>> mesh_edges(const Faces& F);

/// For every vertex the faces around it (compressed: faces of v are idx[ptr[v] .. ptr[v+1])).
struct VertexFaces {
  std::vector<int> ptr;
  std::vector<int> idx;
};
VertexFaces vertex_faces(const Faces& F, int num_vertices);

/// For every vertex its neighbours (compressed like VertexFaces), each once, unordered.
VertexFaces vertex_neighbours(const Faces& F, int num_vertices);

/// Area-weighted centroid of the surface (the centre used for eq. 7).
Eigen::Vector3d surface_centroid(const TriMesh& mesh);

/// Per-face areas of the planar triangles.
Eigen::VectorXd face_areas(const Points& V, const Faces& F);

/// Eq. 7: vertices centred on the surface centroid and projected to the unit sphere. A vertex at
/// the centre (zero length) is given a deterministic unit direction so the result is finite.
Points central_projection(const TriMesh& mesh, const Eigen::Vector3d& centre);

}  // namespace sm
