// Overlay of two certified spherical maps: counts (V = V_A + V_B + K, F = 2V - 4), a closed genus-0
// manifold result, every merged face inside its recorded faces of A and B (exact tests), total
// spherical area 4 pi, positions on both meshes, the degenerate cases resolved by rotation, and
// refusal of uncertified input. The comparison with CGAL's arrangement is in test_overlay_cgal.cpp.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "certificate.hpp"
#include "errors.hpp"
#include "init_maps.hpp"
#include "overlay.hpp"
#include "shapes.hpp"
#include "topology.hpp"

namespace {

using namespace sm;
using Vec3 = Eigen::Vector3d;

Vec3 row(const Points& X, int i) { return X.row(i).transpose(); }

Points rotated(const Points& X, const Eigen::Matrix3d& R) { return X * R.transpose(); }

Eigen::Matrix3d rotation(double angle, const Vec3& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

/// The mesh with its vertices moved by R (so a map given by the vertices stays valid).
TriMesh rotated_mesh(const TriMesh& m, const Eigen::Matrix3d& R) {
  TriMesh r = m;
  r.V = rotated(m.V, R);
  return r;
}

/// Largest distance of a point x from triangle (a, b, c) in 3D, as (plane distance, most negative
/// barycentric coordinate).
std::pair<double, double> off_triangle(const Vec3& x, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  const double dist = std::abs(n.dot(x - a)) / std::sqrt(n2);
  const double la = n.dot((b - x).cross(c - x)) / n2, lb = n.dot((c - x).cross(a - x)) / n2,
               lc = n.dot((a - x).cross(b - x)) / n2;
  return {dist, std::min({la, lb, lc})};
}

double diameter(const Points& V) { return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm(); }

/// Every property the overlay promises, checked against the inputs (sa, sb as given to the overlay).
// The vertex correspondence of one side: every vertex of the source mesh (sphere points s_src) lies
// strictly inside the spherical triangle of its face of the destination mesh dst (sphere points
// s_dst, in the overlay's frame), its coordinates are in [0, 1] and sum to 1, and applied to that
// face's corners on dst they give the merged position of the vertex (merged row offset + i).
void check_correspondence(const std::vector<int>& face, const Points& bary, const Points& s_src, const TriMesh& dst,
                          const Points& s_dst, const Points& merged, int offset, const char* what) {
  const int n = static_cast<int>(s_src.rows());
  ASSERT_EQ(static_cast<int>(face.size()), n) << what;
  ASSERT_EQ(bary.rows(), n) << what;
  const double tol = 1e-12 * diameter(dst.V);
  double worst_pos = 0, worst_sum = 0, lowest = 1, highest = 0;
  int outside = 0;
  for (int i = 0; i < n; ++i) {
    const int f = face[i];
    ASSERT_TRUE(f >= 0 && f < dst.num_faces()) << what << " vertex " << i << ": face " << f;
    const Vec3 x = row(s_src, i), d0 = row(s_dst, dst.F(f, 0)), d1 = row(s_dst, dst.F(f, 1)), d2 = row(s_dst, dst.F(f, 2));
    if (!(orientation_sign(d0, d1, x) > 0 && orientation_sign(d1, d2, x) > 0 && orientation_sign(d2, d0, x) > 0))
      ++outside;
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) p += bary(i, k) * row(dst.V, dst.F(f, k));
    worst_pos = std::max(worst_pos, (p - row(merged, offset + i)).norm());
    worst_sum = std::max(worst_sum, std::abs(bary.row(i).sum() - 1));
    lowest = std::min(lowest, bary.row(i).minCoeff());
    highest = std::max(highest, bary.row(i).maxCoeff());
  }
  EXPECT_EQ(outside, 0) << what;
  EXPECT_LE(worst_pos, tol) << what;
  EXPECT_LE(worst_sum, 1e-12) << what;
  EXPECT_GE(lowest, -1e-12) << what;
  EXPECT_LE(highest, 1 + 1e-12) << what;
}

void check_overlay(const TriMesh& a, const Points& sa, const TriMesh& b, const Points& sb, const OverlayResult& r) {
  const int nA = a.num_vertices(), nB = b.num_vertices(), K = r.num_intersections;
  const int V = nA + nB + K;
  ASSERT_EQ(r.num_a_vertices, nA);
  ASSERT_EQ(r.num_b_vertices, nB);
  ASSERT_EQ(r.on_a.num_vertices(), V);
  ASSERT_EQ(r.on_b.num_vertices(), V);
  ASSERT_EQ(r.sphere.rows(), V);
  ASSERT_EQ(r.on_a.num_faces(), 2 * V - 4);
  ASSERT_TRUE(r.on_a.F == r.on_b.F);
  ASSERT_EQ(static_cast<int>(r.face_a.size()), r.on_a.num_faces());
  ASSERT_EQ(static_cast<int>(r.face_b.size()), r.on_a.num_faces());
  EXPECT_GT(K, 0);

  const TopologyReport topo = analyse_topology(r.on_a);
  EXPECT_TRUE(topo.accepted) << (topo.problems.empty() ? "" : topo.problems.front());
  EXPECT_EQ(topo.genus, 0);
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.nonmanifold_edges, 0);
  EXPECT_EQ(topo.nonmanifold_vertices, 0);
  EXPECT_EQ(topo.unused_vertices, 0);
  EXPECT_EQ(topo.inconsistent_edges, 0);

  // Input vertices present, unchanged; B's sphere points are the rotated map.
  const double eps = 1e-14;
  for (int i = 0; i < nA; ++i) {
    EXPECT_TRUE(r.on_a.V.row(i) == a.V.row(i)) << "A vertex " << i;
    EXPECT_TRUE(r.sphere.row(i) == sa.row(i)) << "A vertex " << i;
  }
  for (int j = 0; j < nB; ++j) {
    EXPECT_TRUE(r.on_b.V.row(nA + j) == b.V.row(j)) << "B vertex " << j;
    EXPECT_LT((row(r.sphere, nA + j) - r.rotation_b * row(sb, j)).norm(), eps) << "B vertex " << j;
  }
  EXPECT_LT((r.rotation_b * r.rotation_b.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.rotation_b.determinant(), 1.0, 1e-12);
  for (int i = 0; i < V; ++i) EXPECT_NEAR(r.sphere.row(i).norm(), 1.0, 1e-9);

  // Sphere points of B in the overlay's frame: exactly those the predicates saw.
  Points sb_frame(nB, 3);
  for (int j = 0; j < nB; ++j) sb_frame.row(j) = r.sphere.row(nA + j);

  // Every merged face's centroid direction strictly inside its face of A and of B; area 4 pi.
  int outside_a = 0, outside_b = 0;
  double area = 0;
  for (int f = 0; f < r.on_a.num_faces(); ++f) {
    const Vec3 x0 = row(r.sphere, r.on_a.F(f, 0)), x1 = row(r.sphere, r.on_a.F(f, 1)), x2 = row(r.sphere, r.on_a.F(f, 2));
    const Vec3 c = x0 + x1 + x2;
    area += spherical_triangle_area(x0, x1, x2);
    const int fa = r.face_a[f], fb = r.face_b[f];
    ASSERT_TRUE(fa >= 0 && fa < a.num_faces() && fb >= 0 && fb < b.num_faces());
    const Vec3 a0 = row(sa, a.F(fa, 0)), a1 = row(sa, a.F(fa, 1)), a2 = row(sa, a.F(fa, 2));
    const Vec3 b0 = row(sb_frame, b.F(fb, 0)), b1 = row(sb_frame, b.F(fb, 1)), b2 = row(sb_frame, b.F(fb, 2));
    if (!(orientation_sign(a0, a1, c) > 0 && orientation_sign(a1, a2, c) > 0 && orientation_sign(a2, a0, c) > 0))
      ++outside_a;
    if (!(orientation_sign(b0, b1, c) > 0 && orientation_sign(b1, b2, c) > 0 && orientation_sign(b2, b0, c) > 0))
      ++outside_b;
  }
  EXPECT_EQ(outside_a, 0);
  EXPECT_EQ(outside_b, 0);
  EXPECT_NEAR(area, 4 * M_PI, 1e-9);
  const Certificate cert = certify_sphere_map(r.on_a.F, r.sphere);
  EXPECT_TRUE(cert.valid) << cert.report();

  // Projection: each corner of a merged face lies on (in the plane of, inside) its face of A on
  // mesh A, and of B on mesh B.
  const double tol_a = 1e-12 * diameter(a.V), tol_b = 1e-12 * diameter(b.V);
  double worst_plane_a = 0, worst_plane_b = 0, worst_bary_a = 0, worst_bary_b = 0;
  for (int f = 0; f < r.on_a.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int x = r.on_a.F(f, k), fa = r.face_a[f], fb = r.face_b[f];
      const auto da = off_triangle(row(r.on_a.V, x), row(a.V, a.F(fa, 0)), row(a.V, a.F(fa, 1)), row(a.V, a.F(fa, 2)));
      const auto db = off_triangle(row(r.on_b.V, x), row(b.V, b.F(fb, 0)), row(b.V, b.F(fb, 1)), row(b.V, b.F(fb, 2)));
      worst_plane_a = std::max(worst_plane_a, da.first);
      worst_plane_b = std::max(worst_plane_b, db.first);
      worst_bary_a = std::min(worst_bary_a, da.second);
      worst_bary_b = std::min(worst_bary_b, db.second);
    }
  EXPECT_LE(worst_plane_a, tol_a);
  // ... and at the right place: its barycentric coordinates in that face, applied to the face's
  // sphere points, give back the merged sphere point (the projection is the gnomonic one).
  double worst_dir_a = 0, worst_dir_b = 0;
  auto back_to_sphere = [](const Vec3& x, const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& s0,
                           const Vec3& s1, const Vec3& s2) {
    const Vec3 n = (a1 - a0).cross(a2 - a0);
    const double n2 = n.squaredNorm();
    const double l0 = n.dot((a1 - x).cross(a2 - x)) / n2, l1 = n.dot((a2 - x).cross(a0 - x)) / n2,
                 l2 = n.dot((a0 - x).cross(a1 - x)) / n2;
    return Vec3((l0 * s0 + l1 * s1 + l2 * s2).normalized());
  };
  for (int f = 0; f < r.on_a.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int x = r.on_a.F(f, k), fa = r.face_a[f], fb = r.face_b[f];
      const Vec3 s = row(r.sphere, x).normalized();
      const Vec3 da = back_to_sphere(row(r.on_a.V, x), row(a.V, a.F(fa, 0)), row(a.V, a.F(fa, 1)), row(a.V, a.F(fa, 2)),
                                     row(sa, a.F(fa, 0)), row(sa, a.F(fa, 1)), row(sa, a.F(fa, 2)));
      const Vec3 db = back_to_sphere(row(r.on_b.V, x), row(b.V, b.F(fb, 0)), row(b.V, b.F(fb, 1)), row(b.V, b.F(fb, 2)),
                                     row(sb_frame, b.F(fb, 0)), row(sb_frame, b.F(fb, 1)), row(sb_frame, b.F(fb, 2)));
      worst_dir_a = std::max(worst_dir_a, (da - s).norm());
      worst_dir_b = std::max(worst_dir_b, (db - s).norm());
    }
  // After a resolving rotation by a small angle, arcs that overlapped cross at about that angle:
  // their crossing is ill-conditioned (error ~ machine eps / angle along the arcs).
  const double angle = Eigen::AngleAxisd(r.rotation_b).angle();
  const double tol_dir = r.retries == 0 ? 1e-9 : std::max(1e-9, 1e-13 / angle);
  EXPECT_LE(worst_dir_a, tol_dir);
  EXPECT_LE(worst_dir_b, tol_dir);
  std::printf("  V %d K %d: worst plane distance %.2g / %.2g, barycentric %.2g / %.2g, direction %.2g / %.2g (A / B)\n",
              V, K, worst_plane_a, worst_plane_b, worst_bary_a, worst_bary_b, worst_dir_a, worst_dir_b);
  EXPECT_LE(worst_plane_b, tol_b);
  EXPECT_GE(worst_bary_a, -1e-12);
  EXPECT_GE(worst_bary_b, -1e-12);
  check_correspondence(r.a_in_b_face, r.a_in_b_bary, sa, b, sb_frame, r.on_b.V, 0, "A on B");
  check_correspondence(r.b_in_a_face, r.b_in_a_bary, sb_frame, a, sa, r.on_a.V, nA, "B on A");
}

const Eigen::Matrix3d kGeneric = rotation(0.7, Vec3(0.3, -0.5, 0.8));

TEST(Overlay, IcosphereVsRotatedIcosphere) {
  const TriMesh a = shapes::icosphere(1);
  const TriMesh b = rotated_mesh(shapes::icosphere(2), kGeneric);
  const OverlayResult r = overlay_spherical_meshes(a, a.V, b, b.V);
  check_overlay(a, a.V, b, b.V, r);
  EXPECT_EQ(r.retries, 0);
  EXPECT_TRUE(r.rotation_b == Eigen::Matrix3d::Identity());
  // On the sphere every merged vertex projects to the sphere's polyhedra: positions on A and B are
  // inscribed in the unit ball, and each vertex of B seen on A lies inside A's face (checked above).
  EXPECT_LE(r.on_a.V.rowwise().norm().maxCoeff(), 1 + 1e-12);
}

TEST(Overlay, BumpySpheresCentralProjection) {
  const TriMesh a = shapes::bumpy_sphere(2, 0.3, 7u);
  const TriMesh b = rotated_mesh(shapes::bumpy_sphere(3, 0.25, 11u), kGeneric);
  const Points sa = central_projection(a, surface_centroid(a)), sb = central_projection(b, surface_centroid(b));
  ASSERT_TRUE(certify_sphere_map(a.F, sa).valid);
  ASSERT_TRUE(certify_sphere_map(b.F, sb).valid);
  const OverlayResult r = overlay_spherical_meshes(a, sa, b, sb);
  check_overlay(a, sa, b, sb, r);
  // Swapping the roles gives the same number of crossings (a property of the two maps).
  const OverlayResult s = overlay_spherical_meshes(b, sb, a, sa);
  check_overlay(b, sb, a, sa, s);
  EXPECT_EQ(s.num_intersections, r.num_intersections);
}

TEST(Overlay, TutteMapOfBentTube) {
  // A mesh that is not star-shaped, with a map from sm::initial_map.
  const TriMesh a = shapes::bent_tube(12, 10, 4.0, 0.5, 2.5);
  const InitResult init = initial_map(a, central_projection(a, surface_centroid(a)), InitMethod::Tutte);
  ASSERT_TRUE(init.success) << init.message;
  const TriMesh b = shapes::bumpy_sphere(2, 0.2, 3u);
  const Points sb = rotated(central_projection(b, surface_centroid(b)), kGeneric);
  const OverlayResult r = overlay_spherical_meshes(a, init.X, b, sb);
  check_overlay(a, init.X, b, sb, r);
}

TEST(Overlay, Deterministic) {
  const TriMesh a = shapes::icosphere(1);
  const OverlayResult r1 = overlay_spherical_meshes(a, a.V, a, a.V), r2 = overlay_spherical_meshes(a, a.V, a, a.V);
  EXPECT_TRUE(r1.on_a.F == r2.on_a.F);
  EXPECT_TRUE(r1.sphere == r2.sphere);
  EXPECT_TRUE(r1.rotation_b == r2.rotation_b);
  OverlayOptions other;
  other.seed = 12345;
  const OverlayResult r3 = overlay_spherical_meshes(a, a.V, a, a.V, other);
  EXPECT_FALSE(r3.rotation_b == r1.rotation_b);
  check_overlay(a, a.V, a, a.V, r3);
}

// ---- degenerate cases: each one needs a rotation, and the result is still a valid overlay.

TEST(OverlayDegenerate, MapWithItself) {
  // Every vertex of B on a vertex of A, every edge on an edge.
  for (const TriMesh& m : {shapes::octahedron(), shapes::icosphere(2)}) {
    const OverlayResult r = overlay_spherical_meshes(m, m.V, m, m.V);
    EXPECT_GE(r.retries, 1);
    EXPECT_FALSE(r.rotation_b == Eigen::Matrix3d::Identity());
    // The resolving rotation is small: the correspondence of the maps is kept.
    EXPECT_LT(Eigen::AngleAxisd(r.rotation_b).angle(), 1e-3);
    check_overlay(m, m.V, m, m.V, r);
    // B's vertex seen on A is (nearly) the A vertex it coincided with.
    for (int i = 0; i < m.num_vertices(); ++i)
      EXPECT_LT((row(r.on_a.V, m.num_vertices() + i) - row(m.V, i)).norm(), 1e-5);
  }
}

TEST(OverlayDegenerate, VertexExactlyOnEdge) {
  // B = octahedron turned by 45 degrees about z: its equator vertices (c, c, 0) lie exactly on the
  // equator edges of A (det(e_x, e_y, (c, c, 0)) = 0 exactly), and its poles on A's poles.
  const TriMesh a = shapes::octahedron();
  TriMesh b = a;
  const double c = std::sqrt(0.5);
  for (int i = 0; i < b.num_vertices(); ++i) {
    const Vec3 v = row(a.V, i);
    b.V.row(i) = Eigen::RowVector3d(c * (v.x() - v.y()), c * (v.x() + v.y()), v.z());
  }
  ASSERT_TRUE(certify_sphere_map(b.F, b.V).valid);
  int on_edge = 0;
  for (int i = 0; i < b.num_vertices(); ++i)
    if (b.V(i, 2) == 0 && orientation_sign(Vec3::UnitX(), Vec3::UnitY(), row(b.V, i)) == 0) ++on_edge;
  ASSERT_EQ(on_edge, 4);  // the construction really is degenerate
  const OverlayResult r = overlay_spherical_meshes(a, a.V, b, b.V);
  EXPECT_GE(r.retries, 1);
  check_overlay(a, a.V, b, b.V, r);
}

TEST(OverlayDegenerate, OneSharedVertexOnly) {
  // B = icosahedron turned so that its vertex 0 is exactly A's vertex +z; nothing else coincides.
  const TriMesh a = shapes::icosphere(1);
  TriMesh b = shapes::icosphere(0);
  const Eigen::Matrix3d R =
      Eigen::Quaterniond::FromTwoVectors(row(b.V, 0), Vec3::UnitZ()).toRotationMatrix() * Eigen::Matrix3d::Identity();
  b.V = rotated(b.V, rotation(0.3, Vec3::UnitZ()) * R);
  b.V.row(0) = Eigen::RowVector3d(0, 0, 1);
  ASSERT_TRUE(certify_sphere_map(b.F, b.V).valid);
  int shared = 0;
  for (int i = 0; i < a.num_vertices(); ++i) shared += a.V.row(i) == b.V.row(0);
  ASSERT_EQ(shared, 1) << "icosphere(1) must have the vertex +z for this test";
  const OverlayResult r = overlay_spherical_meshes(a, a.V, b, b.V);
  EXPECT_GE(r.retries, 1);
  check_overlay(a, a.V, b, b.V, r);
}

TEST(OverlayDegenerate, OverlappingArcs) {
  // B = octahedron turned by 30 degrees about z: its four equator edges lie on A's equator great
  // circle (overlapping arcs), its poles are A's poles.
  const TriMesh a = shapes::octahedron();
  TriMesh b = a;
  const double co = std::sqrt(3.0) / 2, si = 0.5;
  for (int i = 0; i < b.num_vertices(); ++i) {
    const Vec3 v = row(a.V, i);
    b.V.row(i) = Eigen::RowVector3d(co * v.x() - si * v.y(), si * v.x() + co * v.y(), v.z());
  }
  ASSERT_TRUE(certify_sphere_map(b.F, b.V).valid);
  const OverlayResult r = overlay_spherical_meshes(a, a.V, b, b.V);
  EXPECT_GE(r.retries, 1);
  check_overlay(a, a.V, b, b.V, r);
}

TEST(OverlayDegenerate, GivesUpWithoutRetries) {
  const TriMesh m = shapes::octahedron();
  OverlayOptions none;
  none.max_retries = 0;
  EXPECT_THROW(overlay_spherical_meshes(m, m.V, m, m.V, none), std::runtime_error);
}

// ---- refused input

TEST(OverlayInput, UncertifiedMapsAreRefused) {
  const TriMesh a = shapes::icosphere(1);
  Points bad = a.V;
  bad.row(0) = -bad.row(0);  // folds the faces around vertex 0
  ASSERT_FALSE(certify_sphere_map(a.F, bad).valid);
  try {
    overlay_spherical_meshes(a, bad, a, a.V);
    ADD_FAILURE() << "no InputError for an uncertified map A";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("map A"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("NOT VALID"), std::string::npos) << e.what();
  }
  try {
    overlay_spherical_meshes(a, a.V, a, bad);
    ADD_FAILURE() << "no InputError for an uncertified map B";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("map B"), std::string::npos) << e.what();
  }
  Points off = a.V;
  off.row(3) *= 1.01;  // not on the unit sphere
  EXPECT_THROW(overlay_spherical_meshes(a, a.V, a, off), InputError);
  EXPECT_THROW(overlay_spherical_meshes(a, a.V.topRows(10), a, a.V), InputError);  // wrong row count
  TriMesh open = a;
  open.F.conservativeResize(a.num_faces() - 1, 3);  // a hole: not a degree-1 cover
  EXPECT_THROW(overlay_spherical_meshes(open, a.V, a, a.V), InputError);
}

// ---- two real meshes (skipped loudly when ../shared/data/meshes is absent)

TEST(OverlayShared, TwoRealMeshesWithTutteMaps) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(SM_SOURCE_DIR "/../shared/data/meshes");
  const fs::path pa = dir / "fox-313.off", pb = dir / "suzanne-440.obj";
  if (!fs::exists(pa) || !fs::exists(pb)) {
    std::printf("*** shared meshes not found under %s: OverlayShared skipped ***\n", dir.string().c_str());
    GTEST_SKIP() << "shared mesh folder missing: " << dir;
  }
  const LoadedMesh la = load_and_check_mesh(pa.string()), lb = load_and_check_mesh(pb.string());
  const InitResult ia = initial_map(la.mesh, central_projection(la.mesh, surface_centroid(la.mesh)), InitMethod::Tutte);
  const InitResult ib = initial_map(lb.mesh, central_projection(lb.mesh, surface_centroid(lb.mesh)), InitMethod::Tutte);
  ASSERT_TRUE(ia.certificate.valid) << ia.certificate.report();
  ASSERT_TRUE(ib.certificate.valid) << ib.certificate.report();
  const OverlayResult r = overlay_spherical_meshes(la.mesh, ia.X, lb.mesh, ib.X);
  check_overlay(la.mesh, ia.X, lb.mesh, ib.X, r);
  std::printf("fox-313 (V %d) x suzanne-440 (V %d): K = %d, merged V %d F %d, retries %d\n", r.num_a_vertices,
              r.num_b_vertices, r.num_intersections, r.on_a.num_vertices(), r.on_a.num_faces(), r.retries);
}

}  // namespace
