#include "distortion.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sm {
namespace {
// The triangle's edge vectors p1 - p0, p2 - p0 in an orthonormal frame of its plane (columns).
bool local_frame(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, Eigen::Matrix2d& E) {
  const Eigen::Vector3d a = p1 - p0, b = p2 - p0;
  const double la = a.norm();
  const Eigen::Vector3d n = a.cross(b);
  if (!(la > 0) || !(n.norm() > 0)) return false;
  const Eigen::Vector3d e1 = a / la, e2 = n.normalized().cross(e1);
  E << la, b.dot(e1), 0, b.dot(e2);
  return true;
}
}  // namespace

Eigen::MatrixX2d face_singular_values(const TriMesh& mesh, const Points& sphere) {
  if (sphere.rows() != mesh.num_vertices())
    throw std::invalid_argument("map_distortion: the map has " + std::to_string(sphere.rows()) + " rows, the mesh " +
                                std::to_string(mesh.num_vertices()) + " vertices");
  Eigen::MatrixX2d sv = Eigen::MatrixX2d::Zero(mesh.num_faces(), 2);
  const double total_m = face_areas(mesh.V, mesh.F).sum(), total_s = face_areas(sphere, mesh.F).sum();
  if (!(total_m > 0) || !(total_s > 0)) return sv;
  const double scale = std::sqrt(total_s / total_m);  // mesh lengths x scale: equal total area
  for (int f = 0; f < mesh.num_faces(); ++f) {
    Eigen::Matrix2d P, Q;
    const auto v = [&](const Points& X, int k) { return Eigen::Vector3d(X.row(mesh.F(f, k)).transpose()); };
    if (!local_frame(scale * v(mesh.V, 0), scale * v(mesh.V, 1), scale * v(mesh.V, 2), P) ||
        !local_frame(v(sphere, 0), v(sphere, 1), v(sphere, 2), Q))
      continue;
    const Eigen::Matrix2d J = Q * P.inverse();
    Eigen::JacobiSVD<Eigen::Matrix2d> svd(J);
    if (!(svd.singularValues()[1] > 0)) continue;
    sv.row(f) = svd.singularValues().transpose();
  }
  return sv;
}

MapDistortion map_distortion(const TriMesh& mesh, const Points& sphere) {
  const Eigen::MatrixX2d sv = face_singular_values(mesh, sphere);
  MapDistortion d;
  const Eigen::VectorXd am = face_areas(mesh.V, mesh.F);
  double w = 0, conf = 0, alog = 0, l2 = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const double s1 = sv(f, 0), s2 = sv(f, 1);
    if (!(s2 > 0)) {
      ++d.degenerate_faces;
      continue;
    }
    const double a = am[f], c = s1 / s2, lg = std::abs(std::log(s1 * s2));
    w += a;
    conf += a * c;
    alog += a * lg;
    l2 += a * (s1 * s1 + s2 * s2) / 2;
    d.conformal_max = std::max(d.conformal_max, c);
    d.area_log_max = std::max(d.area_log_max, lg);
    d.stretch_linf = std::max(d.stretch_linf, s1);
  }
  if (w > 0) {
    d.conformal_mean = conf / w;
    d.area_log_mean = alog / w;
    d.stretch_l2 = std::sqrt(l2 / w);
  }
  return d;
}

}  // namespace sm
