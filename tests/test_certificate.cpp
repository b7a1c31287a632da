// Exact validity certificate of spherical maps: valid maps pass; flipped, degenerate, mirrored,
// wrapped (degree 2), off-sphere and non-finite maps fail with the right counts; the orientation
// predicate is exact where floating-point evaluation is not.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>

#include "certificate.hpp"
#include "shapes.hpp"
#include "topology.hpp"

namespace {

using sm::Certificate;
using sm::Faces;
using sm::Points;
using sm::TriMesh;
using Vec3 = Eigen::Vector3d;

Vec3 row(const Points& X, int i) { return X.row(i).transpose(); }

/// Latitude-longitude sphere: north pole, `rings` rings of `lon` vertices, south pole. Vertex
/// (ring i, meridian j) is at polar angle theta_i = pi (i+1)/(rings+1), longitude 2 pi j / lon.
/// Every face has two vertices on one meridian (the northern one first) and its third vertex on
/// the next meridian to the east, which makes det > 0 for any map that keeps latitudes and moves
/// the next meridian by a longitude step in (0, pi).
TriMesh uv_sphere(int rings, int lon) {
  TriMesh m;
  const int nv = rings * lon + 2;
  m.V.resize(nv, 3);
  const int north = rings * lon, south = north + 1;
  auto at = [&](int i, int j) { return i * lon + (j % lon); };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < lon; ++j) {
      const double th = M_PI * (i + 1) / (rings + 1), ph = 2 * M_PI * j / lon;
      m.V.row(at(i, j)) << std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th);
    }
  m.V.row(north) << 0, 0, 1;
  m.V.row(south) << 0, 0, -1;
  m.F.resize(2 * lon * rings, 3);
  int f = 0;
  for (int j = 0; j < lon; ++j) {
    m.F.row(f++) << north, at(0, j), at(0, j + 1);
    m.F.row(f++) << south, at(rings - 1, j + 1), at(rings - 1, j);
    for (int i = 0; i + 1 < rings; ++i) {
      m.F.row(f++) << at(i, j), at(i + 1, j), at(i + 1, j + 1);
      m.F.row(f++) << at(i, j), at(i + 1, j + 1), at(i, j + 1);
    }
  }
  return m;
}

/// (x, y, z) -> same polar angle, longitude doubled: a degree-2 map branched at the poles.
Points double_longitude(const Points& X) {
  Points Y(X.rows(), 3);
  for (int i = 0; i < X.rows(); ++i) {
    const double x = X(i, 0), y = X(i, 1), z = X(i, 2), r = std::hypot(x, y);
    if (r == 0) {
      Y.row(i) << x, y, z;
    } else {
      // cos 2phi = (x^2 - y^2)/r^2, sin 2phi = 2xy/r^2, keep the distance r from the axis.
      Y.row(i) << (x * x - y * y) / r, 2 * x * y / r, z;
    }
  }
  return Y;
}

/// A face containing both u and v other than `not_this`, and its third vertex.
std::pair<int, int> other_face_on_edge(const Faces& F, int u, int v, int not_this) {
  for (int f = 0; f < F.rows(); ++f) {
    if (f == not_this) continue;
    int hits = 0, third = -1;
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == u || F(f, k) == v)
        ++hits;
      else
        third = F(f, k);
    if (hits == 2) return {f, third};
  }
  return {-1, -1};
}

void expect_valid(const Certificate& c) {
  EXPECT_TRUE(c.valid) << c.report();
  EXPECT_TRUE(c.finite);
  EXPECT_TRUE(c.orientation_ok);
  EXPECT_TRUE(c.cover_ok);
  EXPECT_TRUE(c.unit_ok);
  EXPECT_EQ(c.flipped_faces, 0);
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_EQ(c.first_bad_face, -1);
  EXPECT_GT(c.min_det, 0);
  EXPECT_NEAR(c.cover, 1.0, 1e-12);
  EXPECT_NEAR(c.area_sum, 4 * M_PI, 1e-11);
}

// ---------------------------------------------------------------- predicate conventions

TEST(Certificate, OrientationSignConvention) {
  // det(a, b, c) = a . (b x c); det(e_x, e_y, e_z) = +1.
  const Vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
  EXPECT_EQ(sm::orientation_sign(ex, ey, ez), 1);
  EXPECT_EQ(sm::orientation_sign(ey, ez, ex), 1);
  EXPECT_EQ(sm::orientation_sign(ey, ex, ez), -1);
  EXPECT_EQ(sm::orientation_sign(ex, ez, ey), -1);
  EXPECT_EQ(sm::orientation_sign(-ex, ey, ez), -1);
  // Random well-conditioned triples: the exact sign is the sign of the floating-point det.
  std::mt19937 g(3);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0;
  for (int t = 0; t < 2000; ++t) {
    const Vec3 a(u(g), u(g), u(g)), b(u(g), u(g), u(g)), c(u(g), u(g), u(g));
    const double d = a.dot(b.cross(c));
    if (std::abs(d) < 1e-6) continue;
    ASSERT_EQ(sm::orientation_sign(a, b, c), d > 0 ? 1 : -1);
    ++checked;
  }
  EXPECT_GT(checked, 1900);
}

TEST(Certificate, OrientationSignCoplanarIsZero) {
  EXPECT_EQ(sm::orientation_sign(Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, 0, 0)), 0);
  EXPECT_EQ(sm::orientation_sign(Vec3(1, 2, 3), Vec3(2, 4, 6), Vec3(-5, 1, 0.5)), 0);  // a, b parallel
  EXPECT_EQ(sm::orientation_sign(Vec3(0, 0, 0), Vec3(1, 2, 3), Vec3(3, 1, 2)), 0);
  EXPECT_EQ(sm::orientation_sign(Vec3(1, 1, 0), Vec3(0, 1, 1), Vec3(1, 2, 1)), 0);  // c = a + b
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(sm::orientation_sign(Vec3(nan, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)), 0);
}

/// Exact det of integer vectors (|coordinates| < 2^53) whose determinant is known to be below
/// 2^126 in magnitude: computed modulo 2^128 (wrap-around is harmless in modular arithmetic),
/// the residue then is the determinant itself.
int exact_int_det_sign(const std::int64_t a[3], const std::int64_t b[3], const std::int64_t c[3]) {
  using U = unsigned __int128;
  auto u = [](std::int64_t v) { return static_cast<U>(static_cast<__int128>(v)); };
  const U d = u(a[0]) * (u(b[1]) * u(c[2]) - u(b[2]) * u(c[1])) + u(a[1]) * (u(b[2]) * u(c[0]) - u(b[0]) * u(c[2])) +
              u(a[2]) * (u(b[0]) * u(c[1]) - u(b[1]) * u(c[0]));
  const __int128 s = static_cast<__int128>(d);
  return s > 0 ? 1 : (s < 0 ? -1 : 0);
}

TEST(Certificate, OrientationSignExactWhereFloatingPointFails) {
  // a in [2^51, 2^52 - 8)^3 (random signs), b = a + s with |s_i| <= 4, c = a + b + delta with
  // delta in {-1, 0, 1}^3: all exact doubles, c's coordinates in [2^52, 2^53) where one ulp is 1,
  // so delta is a 1-ulp perturbation of the exactly coplanar c = a + b. det(a, b, c) =
  // det(a, s, delta), |det| < 2^57: tiny against the ~2^155 terms of the naive evaluation.
  std::mt19937_64 g(12345);
  const std::int64_t lo = std::int64_t(1) << 51, span = (std::int64_t(1) << 51) - 8;
  int naive_wrong = 0, zeros = 0, pos = 0, neg = 0;
  const double scale = std::ldexp(1.0, -52);  // exact: also test at unit scale
  for (int t = 0; t < 4000; ++t) {
    std::int64_t a[3], b[3], c[3];
    for (int k = 0; k < 3; ++k) {
      const std::int64_t sign = (g() & 1) ? 1 : -1;
      a[k] = sign * (lo + static_cast<std::int64_t>(g() % static_cast<std::uint64_t>(span)));
      b[k] = a[k] + sign * static_cast<std::int64_t>(g() % 5);
      const std::int64_t delta = (t % 4 == 0) ? 0 : static_cast<std::int64_t>(g() % 3) - 1;
      c[k] = a[k] + b[k] + delta;
    }
    const int exact = exact_int_det_sign(a, b, c);
    auto vec = [](const std::int64_t v[3]) {
      return Vec3(static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]));
    };
    const Vec3 A = vec(a), B = vec(b), C = vec(c);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(static_cast<std::int64_t>(C[k]), c[k]);  // exactly representable
    ASSERT_EQ(sm::orientation_sign(A, B, C), exact) << "case " << t;
    ASSERT_EQ(sm::orientation_sign(A * scale, B * scale, C * scale), exact) << "case " << t;
    ASSERT_EQ(sm::orientation_sign(B, C, A), exact);   // cyclic
    ASSERT_EQ(sm::orientation_sign(B, A, C), -exact);  // odd permutation
    const double naive = A.dot(B.cross(C));
    const int naive_sign = naive > 0 ? 1 : (naive < 0 ? -1 : 0);
    naive_wrong += naive_sign != exact;
    zeros += exact == 0, pos += exact > 0, neg += exact < 0;
  }
  // The test only means something if the cases are hard: plain double evaluation must fail often.
  EXPECT_GT(naive_wrong, 400);
  EXPECT_GT(zeros, 1000);
  EXPECT_GT(pos, 500);
  EXPECT_GT(neg, 500);
}

TEST(Certificate, CertifyCountsUseTheExactPredicate) {
  // Many independent faces, each with its own nearly coplanar triple (scaled to |x| ~ 1-2, so
  // not on the unit sphere: only the orientation counts are checked here).
  std::mt19937_64 g(777);
  const std::int64_t lo = std::int64_t(1) << 51;
  const int n = 3000;
  Points X(3 * n, 3);
  Faces F(n, 3);
  int exact_neg = 0, exact_zero = 0, naive_neg = 0, naive_zero = 0, first_bad = -1;
  for (int f = 0; f < n; ++f) {
    std::int64_t p[3][3];
    for (int k = 0; k < 3; ++k) {
      p[0][k] = lo + static_cast<std::int64_t>(g() % (std::uint64_t(1) << 50));
      p[1][k] = p[0][k] + static_cast<std::int64_t>(g() % 5) - 2;
      p[2][k] = p[0][k] + p[1][k] + static_cast<std::int64_t>(g() % 3) - 1;
    }
    const int s = exact_int_det_sign(p[0], p[1], p[2]);
    exact_neg += s < 0, exact_zero += s == 0;
    if (s <= 0 && first_bad < 0) first_bad = f;
    for (int v = 0; v < 3; ++v) {
      for (int k = 0; k < 3; ++k) X(3 * f + v, k) = std::ldexp(static_cast<double>(p[v][k]), -52);
      F(f, v) = 3 * f + v;
    }
    const double d = row(X, 3 * f).dot(row(X, 3 * f + 1).cross(row(X, 3 * f + 2)));
    naive_neg += d < 0, naive_zero += d == 0;
  }
  const Certificate c = sm::certify_sphere_map(F, X);
  EXPECT_EQ(c.flipped_faces, exact_neg);
  EXPECT_EQ(c.degenerate_faces, exact_zero);
  EXPECT_EQ(c.first_bad_face, first_bad);
  EXPECT_GT(exact_zero, 0);
  EXPECT_TRUE(naive_neg != exact_neg || naive_zero != exact_zero);  // floating point would miscount
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.orientation_ok);
}

TEST(Certificate, MinDetSignAgreesWithTheExactPredicate) {
  // Faces whose plain double det has the wrong sign: the reported min_det must still carry the
  // exact sign (so that valid implies min_det > 0) and the counts follow the exact sign.
  std::mt19937_64 g(99);
  const std::int64_t lo = std::int64_t(1) << 51;
  int found[3] = {0, 0, 0};  // exact -1, 0, +1 with a wrong naive sign
  for (int t = 0; t < 20000 && (found[0] < 5 || found[1] < 5 || found[2] < 5); ++t) {
    std::int64_t p[3][3];
    for (int k = 0; k < 3; ++k) {
      p[0][k] = lo + static_cast<std::int64_t>(g() % (std::uint64_t(1) << 50));
      p[1][k] = p[0][k] + static_cast<std::int64_t>(g() % 5) - 2;
      p[2][k] = p[0][k] + p[1][k] + static_cast<std::int64_t>(g() % 3) - 1;
    }
    Points X(3, 3);
    for (int v = 0; v < 3; ++v)
      for (int k = 0; k < 3; ++k) X(v, k) = std::ldexp(static_cast<double>(p[v][k]), -52);
    const double naive = row(X, 0).dot(row(X, 1).cross(row(X, 2)));
    const int exact = exact_int_det_sign(p[0], p[1], p[2]);
    if ((naive > 0 ? 1 : (naive < 0 ? -1 : 0)) == exact) continue;
    ++found[exact + 1];
    Faces F(1, 3);
    F << 0, 1, 2;
    const Certificate c = sm::certify_sphere_map(F, X);
    EXPECT_EQ(c.flipped_faces, exact < 0 ? 1 : 0);
    EXPECT_EQ(c.degenerate_faces, exact == 0 ? 1 : 0);
    EXPECT_EQ(c.orientation_ok, exact > 0);
    EXPECT_EQ(c.min_det_face, 0);
    if (exact > 0) {
      EXPECT_GT(c.min_det, 0);
    } else if (exact == 0) {
      EXPECT_EQ(c.min_det, 0);
    } else {
      EXPECT_LT(c.min_det, 0);
    }
  }
  EXPECT_GE(found[0], 5);
  EXPECT_GE(found[1], 5);
  EXPECT_GE(found[2], 5);
}

// ---------------------------------------------------------------- spherical area

TEST(Certificate, SphericalTriangleArea) {
  const Vec3 ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
  EXPECT_NEAR(sm::spherical_triangle_area(ex, ey, ez), M_PI / 2, 1e-15);
  EXPECT_NEAR(sm::spherical_triangle_area(ey, ex, ez), -M_PI / 2, 1e-15);
  EXPECT_NEAR(sm::spherical_triangle_area(3 * ex, 0.5 * ey, 7 * ez), M_PI / 2, 1e-15);  // normalises
  // A small triangle: close to its planar area.
  const double h = 1e-3;
  const Vec3 a = Vec3(1, 0, 0), b = Vec3(1, h, 0).normalized(), c = Vec3(1, 0, h).normalized();
  EXPECT_NEAR(sm::spherical_triangle_area(a, b, c), 0.5 * h * h, 2 * h * h * h * h);  // O(h^2) relative
  EXPECT_EQ(sm::spherical_triangle_area(ex, ey, -ex), 0.0);                   // on a great circle
  EXPECT_EQ(sm::spherical_triangle_area(Vec3::Zero(), ey, ez), 0.0);         // no NaN
  // Equilateral triangle with 90 + 90 + 90 degree angles is the octant; general check against
  // Girard's theorem for the icosahedron's faces: area = 4 pi / 20.
  const TriMesh ico = sm::shapes::icosphere(0);
  for (int f = 0; f < ico.num_faces(); ++f)
    EXPECT_NEAR(sm::spherical_triangle_area(row(ico.V, ico.F(f, 0)), row(ico.V, ico.F(f, 1)), row(ico.V, ico.F(f, 2))),
                4 * M_PI / 20, 1e-14);
}

// ---------------------------------------------------------------- valid maps

TEST(Certificate, OctahedronAndIcospheresAreValid) {
  const TriMesh oct = sm::shapes::octahedron();
  expect_valid(sm::certify_sphere_map(oct.F, oct.V));
  for (int level : {0, 1, 3, 5}) {
    SCOPED_TRACE(level);
    const TriMesh m = sm::shapes::icosphere(level);
    expect_valid(sm::certify_sphere_map(m.F, m.V));
  }
}

TEST(Certificate, CentralProjectionsOfStarShapedMeshesAreValid) {
  for (unsigned seed : {1u, 2u}) {
    const TriMesh m = sm::shapes::bumpy_sphere(4, 0.4, seed);
    const Points X = sm::central_projection(m, Eigen::Vector3d::Zero());
    expect_valid(sm::certify_sphere_map(m.F, X));
  }
  const TriMesh uv = uv_sphere(10, 16);
  ASSERT_TRUE(sm::analyse_topology(uv).accepted);
  ASSERT_TRUE(sm::analyse_topology(uv).outward);
  expect_valid(sm::certify_sphere_map(uv.F, uv.V));
}

// ---------------------------------------------------------------- invalid maps

TEST(Certificate, SingleFlippedFace) {
  // Move vertex a of face (a, b, c) just across the edge bc, into the neighbouring face (c, b, d):
  // only face (a, b, c) turns over; the map still covers the sphere once.
  const TriMesh m = sm::shapes::icosphere(3);
  for (int f : {0, 77, 500, 1279}) {
    SCOPED_TRACE(f);
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const auto [g, d] = other_face_on_edge(m.F, b, c, f);
    ASSERT_GE(g, 0);
    Points X = m.V;
    X.row(a) = (0.45 * (m.V.row(b) + m.V.row(c)) + 0.1 * m.V.row(d)).normalized();
    // Independent count (the dets here are far from zero, so double evaluation is reliable).
    int negatives = 0;
    for (int h = 0; h < m.num_faces(); ++h)
      negatives += row(X, m.F(h, 0)).dot(row(X, m.F(h, 1)).cross(row(X, m.F(h, 2)))) < 0;
    ASSERT_EQ(negatives, 1);
    const Certificate cert = sm::certify_sphere_map(m.F, X);
    EXPECT_FALSE(cert.valid);
    EXPECT_FALSE(cert.orientation_ok);
    EXPECT_TRUE(cert.cover_ok) << cert.report();  // still a degree-1 map
    EXPECT_TRUE(cert.unit_ok);
    EXPECT_EQ(cert.flipped_faces, 1);
    EXPECT_EQ(cert.degenerate_faces, 0);
    EXPECT_EQ(cert.first_bad_face, f);
    EXPECT_EQ(cert.min_det_face, f);
    EXPECT_LT(cert.min_det, 0);
  }
}

TEST(Certificate, OneMirroredPointOnOctahedron) {
  // +z sent to -z: the four faces around +z turn over (-pi/2 each), the other four keep +pi/2.
  const TriMesh m = sm::shapes::octahedron();
  int top = -1;
  for (int i = 0; i < 6; ++i)
    if (m.V(i, 2) == 1) top = i;
  Points X = m.V;
  X(top, 2) = -1;
  const Certificate c = sm::certify_sphere_map(m.F, X);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.flipped_faces, 4);
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_NEAR(c.area_sum, 0, 1e-14);
  EXPECT_FALSE(c.cover_ok);
  EXPECT_TRUE(c.unit_ok);
}

TEST(Certificate, SwappedVerticesAndMirroredMapsAreInvalid) {
  // Swapping the images of +x and -x on the octahedron is a reflection: all 8 faces flip.
  const TriMesh oct = sm::shapes::octahedron();
  int px = -1, nx = -1;
  for (int i = 0; i < 6; ++i) {
    if (oct.V(i, 0) == 1) px = i;
    if (oct.V(i, 0) == -1) nx = i;
  }
  Points X = oct.V;
  X.row(px).swap(X.row(nx));
  Certificate c = sm::certify_sphere_map(oct.F, X);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.flipped_faces, 8);
  EXPECT_NEAR(c.cover, -1, 1e-14);

  // Mirrored icosphere (z -> -z): every face negative, cover -1.
  const TriMesh m = sm::shapes::icosphere(4);
  Points Y = m.V;
  Y.col(2) *= -1;
  c = sm::certify_sphere_map(m.F, Y);
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.orientation_ok);
  EXPECT_FALSE(c.cover_ok);
  EXPECT_EQ(c.flipped_faces, m.num_faces());
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_EQ(c.first_bad_face, 0);
  EXPECT_NEAR(c.cover, -1, 1e-12);
}

TEST(Certificate, DegreeTwoWrappedMapHasAllFacesPositiveButCoverTwo) {
  // Doubling the longitude on a latitude-longitude sphere: every face keeps two vertices on one
  // meridian and its third on the next one, now 2 * 2 pi / 12 = 60 degrees to the east, so every
  // det stays > 0 exactly; but the faces wrap twice around each pole: area 8 pi.
  const TriMesh uv = uv_sphere(9, 12);
  const Points X = double_longitude(uv.V);
  const Certificate c = sm::certify_sphere_map(uv.F, X);
  EXPECT_TRUE(c.orientation_ok) << c.report();
  EXPECT_EQ(c.flipped_faces, 0);
  EXPECT_EQ(c.degenerate_faces, 0);
  EXPECT_GT(c.min_det, 0);
  EXPECT_TRUE(c.unit_ok);
  EXPECT_TRUE(c.finite);
  EXPECT_NEAR(c.area_sum, 8 * M_PI, 1e-11);
  EXPECT_NEAR(c.cover, 2, 1e-12);
  EXPECT_FALSE(c.cover_ok);
  EXPECT_FALSE(c.valid);
  // Tripling (20 degrees -> 60 degrees per meridian step with 18 meridians) gives cover 3.
  const TriMesh uv3 = uv_sphere(6, 18);
  Points X3 = double_longitude(uv3.V);
  for (int i = 0; i < X3.rows(); ++i) {  // rotate each point by its own longitude once more
    const double ph = std::atan2(uv3.V(i, 1), uv3.V(i, 0)), r = std::hypot(X3(i, 0), X3(i, 1));
    if (r > 0) X3.row(i) << r * std::cos(3 * ph), r * std::sin(3 * ph), X3(i, 2);
  }
  const Certificate c3 = sm::certify_sphere_map(uv3.F, X3);
  EXPECT_TRUE(c3.orientation_ok) << c3.report();
  EXPECT_NEAR(c3.cover, 3, 1e-12);
  EXPECT_FALSE(c3.valid);
}

TEST(Certificate, SquaringInStereographicCoordinatesWrapsTwice) {
  // z -> z^2 in stereographic coordinates on an icosphere rotated so that a vertex sits at each
  // pole (the branch points): checked to give every face det > 0 (the 5 faces around each pole
  // span 144 degrees each after squaring), and area 8 pi.
  for (int level : {2, 4}) {
    SCOPED_TRACE(level);
    const TriMesh m = sm::shapes::icosphere(level);
    const Eigen::Matrix3d R =
        Eigen::Quaterniond::FromTwoVectors(row(m.V, 0), Vec3(0, 0, 1)).toRotationMatrix();
    Points X(m.V.rows(), 3), Y(m.V.rows(), 3);
    for (int i = 0; i < m.num_vertices(); ++i) {
      const Vec3 q = R * row(m.V, i);
      X.row(i) = q.transpose();
      if (i == 0) {  // the north pole (the projection centre) is fixed
        Y.row(i) << 0, 0, 1;
        continue;
      }
      // Stereographic coordinate w = (x + i y) / (1 - z); square it; map back.
      const double wx = q.x() / (1 - q.z()), wy = q.y() / (1 - q.z());
      const double sx = wx * wx - wy * wy, sy = 2 * wx * wy, r2 = sx * sx + sy * sy;
      Y.row(i) << 2 * sx / (1 + r2), 2 * sy / (1 + r2), (r2 - 1) / (1 + r2);
    }
    expect_valid(sm::certify_sphere_map(m.F, X));
    const Certificate c = sm::certify_sphere_map(m.F, Y);
    EXPECT_TRUE(c.orientation_ok) << c.report();
    EXPECT_TRUE(c.unit_ok) << c.report();
    EXPECT_NEAR(c.cover, 2, 1e-9);
    EXPECT_FALSE(c.cover_ok);
    EXPECT_FALSE(c.valid);
  }
}

TEST(Certificate, CentralProjectionOfNonStarShapedShapesIsInvalid) {
  // Eq. 7 (projection from the surface centroid) on shapes that are not star-shaped about it.
  for (const TriMesh& m : {sm::shapes::bent_tube(40, 16, 6.0, 0.25, M_PI), sm::shapes::bent_tube(30, 10, 10.0, 0.3, 0.5),
                           sm::shapes::spiky_star(3, 12, 4.0), sm::shapes::spiky_star(4, 7, 5.0)}) {
    const Certificate c = sm::certify_sphere_map(m.F, sm::central_projection(m, sm::surface_centroid(m)));
    EXPECT_FALSE(c.valid);
    EXPECT_GT(c.flipped_faces, 0);
  }
  // The spikes are radial, so the star is star-shaped about the origin (its centre of symmetry
  // when there is one): projecting from there is valid.
  const TriMesh star = sm::shapes::spiky_star(3, 12, 4.0);
  expect_valid(sm::certify_sphere_map(star.F, sm::central_projection(star, Eigen::Vector3d::Zero())));
}

TEST(Certificate, DegenerateFacesExactlyZero) {
  // Octahedron with +z sent onto the equator at (1, 1, 0)/sqrt 2: the four faces around +z now
  // lie on the great circle z = 0; their dets are exactly 0.
  {
    const TriMesh m = sm::shapes::octahedron();
    Points X = m.V;
    for (int i = 0; i < 6; ++i)
      if (m.V(i, 2) == 1) X.row(i) << std::sqrt(0.5), std::sqrt(0.5), 0;
    const Certificate c = sm::certify_sphere_map(m.F, X);
    EXPECT_FALSE(c.valid);
    EXPECT_FALSE(c.orientation_ok);
    EXPECT_EQ(c.degenerate_faces, 4);
    EXPECT_EQ(c.flipped_faces, 0);
    EXPECT_EQ(c.min_det, 0.0);
  }
  // Exactly one degenerate face: on the icosahedron, b = (0, 1, phi)/n and c = (0, -1, phi)/n
  // have x == 0 exactly; move the third vertex a of a face on the edge bc to (0, 0, 1), on that
  // edge's great circle x = 0 (inside a's star otherwise): det(a', b, c) == 0, all else positive.
  {
    const TriMesh m = sm::shapes::icosphere(0);
    int b = -1, c = -1;
    for (int i = 0; i < m.num_vertices(); ++i)
      if (m.V(i, 0) == 0 && m.V(i, 2) > 0) (b < 0 ? b : c) = i;
    ASSERT_GE(c, 0);
    const auto [f, a] = other_face_on_edge(m.F, b, c, -1);
    ASSERT_GE(f, 0);
    Points X = m.V;
    X.row(a) << 0, 0, 1;
    const Certificate cert = sm::certify_sphere_map(m.F, X);
    EXPECT_FALSE(cert.valid);
    EXPECT_FALSE(cert.orientation_ok);
    EXPECT_EQ(cert.degenerate_faces, 1) << cert.report();
    EXPECT_EQ(cert.flipped_faces, 0);
    EXPECT_EQ(cert.first_bad_face, f);
    EXPECT_EQ(cert.min_det, 0.0);
    EXPECT_EQ(cert.min_det_face, f);
    EXPECT_TRUE(cert.cover_ok);  // the degenerate face has zero area; the rest cover once
    EXPECT_TRUE(cert.unit_ok);
  }
}

TEST(Certificate, PointsOffTheSphere) {
  const TriMesh m = sm::shapes::icosphere(2);
  Points X = m.V;
  X.row(17) *= 1 + 1e-6;
  Certificate c = sm::certify_sphere_map(m.F, X);
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.unit_ok);
  EXPECT_TRUE(c.orientation_ok);
  EXPECT_TRUE(c.cover_ok);  // the areas use the normalised points
  EXPECT_NEAR(c.max_unit_deviation, 1e-6, 1e-12);
  // Within the tolerance, or with a looser tolerance: valid.
  X = m.V;
  X.row(17) *= 1 - 1e-12;
  expect_valid(sm::certify_sphere_map(m.F, X));
  X.row(17) = m.V.row(17) * (1 + 1e-6);
  sm::CertificateOptions loose;
  loose.unit_tolerance = 1e-5;
  c = sm::certify_sphere_map(m.F, X, loose);
  EXPECT_TRUE(c.valid) << c.report();
  EXPECT_EQ(c.options.unit_tolerance, 1e-5);
  // Everything scaled by 2: orientation and cover fine, not on the sphere.
  c = sm::certify_sphere_map(m.F, 2 * m.V);
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.unit_ok);
  EXPECT_TRUE(c.orientation_ok);
  EXPECT_NEAR(c.max_unit_deviation, 1, 1e-15);
}

TEST(Certificate, NonFiniteInputIsInvalidWithoutCrashing) {
  const TriMesh m = sm::shapes::icosphere(2);
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    Points X = m.V;
    X(5, 1) = bad;
    const Certificate c = sm::certify_sphere_map(m.F, X);
    EXPECT_FALSE(c.finite);
    EXPECT_FALSE(c.valid);
    EXPECT_FALSE(c.orientation_ok);
    EXPECT_FALSE(c.cover_ok);
    EXPECT_FALSE(c.unit_ok);
    EXPECT_NE(c.report().find("NOT VALID"), std::string::npos);
  }
  // Huge but finite coordinates: no crash, not valid.
  Points X = m.V;
  X.row(3) *= 1e300;
  const Certificate c = sm::certify_sphere_map(m.F, X);
  EXPECT_TRUE(c.finite);
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.unit_ok);
}

TEST(Certificate, BadIndicesThrow) {
  const TriMesh m = sm::shapes::octahedron();
  Faces F = m.F;
  F(2, 1) = 6;
  EXPECT_THROW(sm::certify_sphere_map(F, m.V), std::invalid_argument);
  F(2, 1) = -1;
  EXPECT_THROW(sm::certify_sphere_map(F, m.V), std::invalid_argument);
}

TEST(Certificate, EmptyMapIsNotValid) {
  const Certificate c = sm::certify_sphere_map(Faces(0, 3), Points(0, 3));
  EXPECT_FALSE(c.valid);
  EXPECT_FALSE(c.cover_ok);
}

TEST(Certificate, Report) {
  const TriMesh m = sm::shapes::icosphere(2);
  const std::string ok = sm::certify_sphere_map(m.F, m.V).report();
  EXPECT_NE(ok.find("VALID"), std::string::npos);
  EXPECT_EQ(ok.find("NOT VALID"), std::string::npos);
  EXPECT_NE(ok.find("faces checked:       320"), std::string::npos) << ok;
  EXPECT_NE(ok.find("1e-09"), std::string::npos) << ok;  // the unit tolerance
  EXPECT_NE(ok.find("1e-06"), std::string::npos) << ok;  // the cover tolerance
  Points X = m.V;
  X.col(0) *= -1;
  const std::string bad = sm::certify_sphere_map(m.F, X).report();
  EXPECT_NE(bad.find("NOT VALID"), std::string::npos);
  EXPECT_NE(bad.find("flipped 320"), std::string::npos) << bad;
  EXPECT_GE(std::count(bad.begin(), bad.end(), '\n'), 6);
}

TEST(Certificate, Speed) {
  // About 100k faces (bumpy sphere level 6: 81,920 faces; level 7: 327,680) in a few ms.
  for (int level : {6, 7}) {
    const TriMesh m = sm::shapes::bumpy_sphere(level, 0.3, 5);
    const Points X = sm::central_projection(m, Eigen::Vector3d::Zero());
    double best = 1e9;
    Certificate c;
    for (int rep = 0; rep < 5; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      c = sm::certify_sphere_map(m.F, X);
      const auto t1 = std::chrono::steady_clock::now();
      best = std::min(best, std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
    expect_valid(c);
    std::cout << "[ timing ] certify " << m.num_faces() << " faces: " << best << " ms ("
              << best * 1e5 / m.num_faces() << " ms per 100k faces)\n";
    EXPECT_LT(best * 1e5 / m.num_faces(), 200.0);  // generous: catches only pathologies
  }
}

}  // namespace
