#include "mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>

namespace sm {

std::vector<std::array<int, 2>> mesh_edges(const Faces& F) {
  std::vector<std::array<int, 2>> e;
  e.reserve(static_cast<size_t>(F.rows()) * 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      e.push_back({std::min(a, b), std::max(a, b)});
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

VertexFaces vertex_faces(const Faces& F, int n) {
  VertexFaces vf;
  vf.ptr.assign(n + 1, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) vf.ptr[F(f, k) + 1]++;
  for (int v = 0; v < n; ++v) vf.ptr[v + 1] += vf.ptr[v];
  vf.idx.resize(vf.ptr[n]);
  std::vector<int> fill(vf.ptr.begin(), vf.ptr.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) vf.idx[fill[F(f, k)]++] = static_cast<int>(f);
  return vf;
}

VertexFaces vertex_neighbours(const Faces& F, int n) {
  VertexFaces nb;
  nb.ptr.assign(n + 1, 0);
  for (const auto& e : mesh_edges(F)) {
    nb.ptr[e[0] + 1]++;
    nb.ptr[e[1] + 1]++;
  }
  for (int v = 0; v < n; ++v) nb.ptr[v + 1] += nb.ptr[v];
  nb.idx.resize(nb.ptr[n]);
  std::vector<int> fill(nb.ptr.begin(), nb.ptr.end() - 1);
  for (const auto& e : mesh_edges(F)) {
    nb.idx[fill[e[0]]++] = e[1];
    nb.idx[fill[e[1]]++] = e[0];
  }
  return nb;
}

Eigen::VectorXd face_areas(const Points& V, const Faces& F) {
  Eigen::VectorXd a(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d p0 = V.row(F(f, 0)), p1 = V.row(F(f, 1)), p2 = V.row(F(f, 2));
    a[f] = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  }
  return a;
}

Eigen::Vector3d surface_centroid(const TriMesh& mesh) {
  const Eigen::VectorXd a = face_areas(mesh.V, mesh.F);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    Eigen::Vector3d m = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) / 3.0;
    c += a[f] * m;
    total += a[f];
  }
  if (total > 0) return c / total;
  return mesh.V.colwise().mean().transpose();
}

Points central_projection(const TriMesh& mesh, const Eigen::Vector3d& centre) {
  Points P(mesh.V.rows(), 3);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    Eigen::Vector3d d = mesh.V.row(i).transpose() - centre;
    double len = d.norm();
    if (!(len > 0)) d = Eigen::Vector3d(0, 0, 1), len = 1;  // vertex at the centre
    P.row(i) = d / len;
  }
  return P;
}

}  // namespace sm
