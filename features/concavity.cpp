#include "concavity.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/convex_hull_3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "errors.hpp"

namespace sm::features {
namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Hull = CGAL::Surface_mesh<Point>;
}  // namespace

ConcavityResult concavity_intensity(const TriMesh& mesh) {
  const auto t0 = std::chrono::steady_clock::now();
  ConcavityResult r;
  const int n = mesh.num_vertices();
  const Eigen::VectorXd areas = face_areas(mesh.V, mesh.F);
  r.scale = std::sqrt(areas.sum());
  std::vector<Point> pts;
  pts.reserve(n);
  for (int i = 0; i < n; ++i) pts.emplace_back(mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2));
  Hull hull;
  CGAL::convex_hull_3(pts.begin(), pts.end(), hull);
  // Coplanar points give a triangulated polygon (open, hull vertices - 2 faces), not a closed hull.
  if (hull.number_of_faces() < 4 || !CGAL::is_closed(hull) || !(r.scale > 0))
    throw InputError("concavity intensity: the mesh's points span no volume (no 3D convex hull)");
  r.hull_vertices = static_cast<int>(hull.number_of_vertices());
  r.hull_facets = static_cast<int>(hull.number_of_faces());

  // Facet planes: outward unit normal and offset, n . x <= d inside.
  std::vector<Eigen::Vector4d> planes;
  planes.reserve(hull.number_of_faces());
  for (auto f : hull.faces()) {
    Eigen::Vector3d p[3];
    int k = 0;
    for (auto v : hull.vertices_around_face(hull.halfedge(f))) {
      if (k == 3) break;
      const Point& q = hull.point(v);
      p[k++] = Eigen::Vector3d(q.x(), q.y(), q.z());
    }
    Eigen::Vector3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
    const double len = nrm.norm();
    if (!(len > 0)) continue;  // a sliver facet: its neighbours bound the same region
    nrm /= len;
    planes.emplace_back(nrm.x(), nrm.y(), nrm.z(), nrm.dot((p[0] + p[1] + p[2]) / 3.0));
  }
  r.intensity.resize(n);
  r.relative.resize(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = mesh.V.row(i).transpose();
    double d = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector4d& h : planes) d = std::min(d, h[3] - h.head<3>().dot(v));
    // Hull vertices are at distance 0 up to rounding of the plane offsets; clamp it to 0 so that
    // plateaus on the hull are exact ties (the region growing treats them as one level).
    if (d < 1e-12 * r.scale) d = 0;
    r.intensity[i] = d;
    r.relative[i] = d / r.scale;
  }
  r.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sm::features
