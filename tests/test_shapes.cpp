// Procedural shapes: closed, manifold, connected, genus 0, outward, no degenerate faces; exact
// element counts where the construction fixes them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "shapes.hpp"
#include "topology.hpp"

namespace {

using sm::TriMesh;

double volume_about_origin(const TriMesh& m) {  // an independent oracle
  double s = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    s += a.dot(b.cross(c));
  }
  return s / 6;
}

/// Everything every shape must satisfy.
void expect_valid_genus0(const TriMesh& m, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_GT(m.num_faces(), 0);
  EXPECT_TRUE(m.V.allFinite());
  const sm::TopologyReport r = sm::analyse_topology(m);
  std::string problems;
  for (const auto& p : r.problems) problems += p + "; ";
  EXPECT_TRUE(r.accepted) << problems;
  EXPECT_TRUE(r.outward);
  EXPECT_EQ(r.genus, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.nonmanifold_edges, 0);
  EXPECT_EQ(r.nonmanifold_vertices, 0);
  EXPECT_EQ(r.unused_vertices, 0);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_EQ(r.duplicate_faces, 0);
  EXPECT_EQ(r.inconsistent_edges, 0);
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.vertices, m.num_vertices());
  EXPECT_EQ(r.faces, m.num_faces());
  EXPECT_EQ(2 * r.edges, 3 * r.faces);
  EXPECT_GT(volume_about_origin(m), 0);

  // No geometrically degenerate faces: every face has a real area and no tiny angle.
  const Eigen::VectorXd area = sm::face_areas(m.V, m.F);
  double min_sin = 1;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d p = m.V.row(m.F(f, k)), q = m.V.row(m.F(f, (k + 1) % 3)), s = m.V.row(m.F(f, (k + 2) % 3));
      Eigen::Vector3d u = (q - p).normalized(), v = (s - p).normalized();
      min_sin = std::min(min_sin, u.cross(v).norm());
    }
  EXPECT_GT(area.minCoeff(), 1e-8 * area.mean());
  EXPECT_GT(min_sin, 1e-4);
}

TEST(Shapes, Octahedron) {
  const TriMesh m = sm::shapes::octahedron();
  EXPECT_EQ(m.num_vertices(), 6);
  EXPECT_EQ(m.num_faces(), 8);
  EXPECT_EQ(sm::mesh_edges(m.F).size(), 12u);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(m.V.row(i).norm(), 1.0);
  expect_valid_genus0(m, "octahedron");
  EXPECT_NEAR(volume_about_origin(m), 4.0 / 3.0, 1e-14);
}

TEST(Shapes, IcosphereCounts) {
  for (int level = 0; level <= 5; ++level) {
    const TriMesh m = sm::shapes::icosphere(level);
    const int p = 1 << (2 * level);  // 4^level
    EXPECT_EQ(m.num_vertices(), 10 * p + 2) << level;
    EXPECT_EQ(m.num_faces(), 20 * p) << level;
    EXPECT_EQ(static_cast<int>(sm::mesh_edges(m.F).size()), 30 * p) << level;
    expect_valid_genus0(m, "icosphere " + std::to_string(level));
  }
}

TEST(Shapes, IcosphereOnUnitSphereAndFacesOutward) {
  for (int level : {0, 2, 4}) {
    const TriMesh m = sm::shapes::icosphere(level);
    for (int i = 0; i < m.num_vertices(); ++i) EXPECT_NEAR(m.V.row(i).norm(), 1.0, 1e-15);
    // Convex around the origin: every face individually outward.
    for (int f = 0; f < m.num_faces(); ++f) {
      Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      EXPECT_GT(a.dot(b.cross(c)), 0) << "level " << level << " face " << f;
    }
  }
  // Volume approaches the ball's.
  EXPECT_NEAR(signed_volume(sm::shapes::icosphere(5)), 4 * M_PI / 3, 3e-3);
}

TEST(Shapes, IcosphereRejectsBadLevel) {
  EXPECT_THROW(sm::shapes::icosphere(-1), std::invalid_argument);
  EXPECT_THROW(sm::shapes::icosphere(11), std::invalid_argument);
}

TEST(Shapes, BentTubeCounts) {
  struct P { int segments, sides; double length, radius, bend; };
  const P params[] = {
      {2, 3, 1.0, 0.2, 0.0},               // smallest: two triangular rings, straight
      {10, 8, 3.0, 0.3, 0.0},              // straight
      {20, 12, 4.0, 0.3, M_PI / 2},        // quarter turn
      {40, 16, 6.0, 0.25, M_PI},           // half turn: not star-shaped
      {60, 16, 6.0, 0.2, -1.5 * M_PI},     // three-quarter turn, bent the other way
      {30, 10, 10.0, 0.3, 0.5},            // long and slightly bent
  };
  for (const P& p : params) {
    const TriMesh m = sm::shapes::bent_tube(p.segments, p.sides, p.length, p.radius, p.bend);
    const std::string what = "bent_tube " + std::to_string(p.segments) + "x" + std::to_string(p.sides) +
                             " bend " + std::to_string(p.bend);
    EXPECT_EQ(m.num_vertices(), p.segments * p.sides + 2) << what;
    EXPECT_EQ(m.num_faces(), 2 * p.segments * p.sides) << what;
    expect_valid_genus0(m, what);
    // Ring vertices at distance `radius` from the centre-line: the enclosed volume is about a
    // cylinder's (the polygonal rings and conical caps make it a little smaller).
    const double cyl = M_PI * p.radius * p.radius * p.length;
    EXPECT_GT(volume_about_origin(m), 0.3 * cyl) << what;
    EXPECT_LT(volume_about_origin(m), 1.3 * cyl) << what;
  }
}

TEST(Shapes, BentTubeRejectsBadParameters) {
  EXPECT_THROW(sm::shapes::bent_tube(1, 8, 1, 0.1, 0), std::invalid_argument);
  EXPECT_THROW(sm::shapes::bent_tube(4, 2, 1, 0.1, 0), std::invalid_argument);
  EXPECT_THROW(sm::shapes::bent_tube(4, 8, -1, 0.1, 0), std::invalid_argument);
  EXPECT_THROW(sm::shapes::bent_tube(4, 8, 1, 0, 0), std::invalid_argument);
  EXPECT_THROW(sm::shapes::bent_tube(4, 8, 1, 0.5, 3.0), std::invalid_argument);  // arc radius < tube radius
  EXPECT_THROW(sm::shapes::bent_tube(40, 8, 6, 0.5, 1.95 * M_PI), std::invalid_argument);  // ends touch
}

TEST(Shapes, CoiledTube) {
  for (auto [rings, sides, turns] : {std::tuple{60, 6, 2.0}, std::tuple{400, 12, 3.0}, std::tuple{2, 3, 0.5}}) {
    const TriMesh m = sm::shapes::coiled_tube(rings, sides, turns, 0.1);
    const std::string what = "coiled_tube " + std::to_string(rings) + "x" + std::to_string(sides);
    EXPECT_EQ(m.num_vertices(), rings * sides + 2) << what;
    EXPECT_EQ(m.num_faces(), 2 * rings * sides) << what;
    expect_valid_genus0(m, what);
    // in the xy-plane: |z| <= radius, and the centre line between 1 and 1 + turns / 2 from the z axis
    EXPECT_LE(m.V.col(2).cwiseAbs().maxCoeff(), 0.1 + 1e-12) << what;
    const double r_max = m.V.leftCols(2).rowwise().norm().maxCoeff();
    EXPECT_LE(r_max, 1 + turns / 2 + 0.1 + 1e-12) << what;
  }
  EXPECT_THROW(sm::shapes::coiled_tube(1, 6, 2, 0.1), std::invalid_argument);
  EXPECT_THROW(sm::shapes::coiled_tube(60, 2, 2, 0.1), std::invalid_argument);
  EXPECT_THROW(sm::shapes::coiled_tube(60, 6, 0, 0.1), std::invalid_argument);
  EXPECT_THROW(sm::shapes::coiled_tube(60, 6, 2, 0.25), std::invalid_argument);  // turns 0.5 apart would touch
}

TEST(Shapes, SpikyStar) {
  struct P { int level, spikes; double length; };
  const P params[] = {{1, 1, 1.5}, {2, 4, 3.0}, {3, 12, 4.0}, {4, 20, 2.5}, {3, 0, 2.0}};
  for (const P& p : params) {
    const TriMesh m = sm::shapes::spiky_star(p.level, p.spikes, p.length);
    const std::string what = "spiky_star level " + std::to_string(p.level) + " spikes " + std::to_string(p.spikes);
    expect_valid_genus0(m, what);
    const int ico_v = 10 * (1 << (2 * p.level)) + 2;
    if (p.spikes == 0) {
      EXPECT_EQ(m.num_vertices(), ico_v) << what;
    } else {
      EXPECT_GT(m.num_vertices(), ico_v) << what;  // spikes add rings
    }
    // Exactly `spikes` tips at distance spike_length; nothing farther out.
    int tips = 0;
    double max_r = 0;
    for (int i = 0; i < m.num_vertices(); ++i) {
      const double r = m.V.row(i).norm();
      max_r = std::max(max_r, r);
      if (std::abs(r - p.length) < 1e-12) ++tips;
    }
    EXPECT_EQ(tips, p.spikes) << what;
    EXPECT_LE(max_r, p.length * (1 + 1e-12)) << what;
    EXPECT_EQ(m.num_faces(), 2 * m.num_vertices() - 4) << what;
  }
}

TEST(Shapes, SpikyStarSpikesAreThin) {
  // A spike is long compared with its base: the spike's volume is small next to the sphere's.
  const TriMesh plain = sm::shapes::spiky_star(3, 0, 2.0);
  const TriMesh star = sm::shapes::spiky_star(3, 6, 4.0);
  const double extra = signed_volume(star) - signed_volume(plain);
  EXPECT_GT(extra, 0);
  EXPECT_LT(extra / 6, 0.05 * signed_volume(plain));  // per spike: under 5% of the core
}

TEST(Shapes, SpikyStarRejectsBadParameters) {
  EXPECT_THROW(sm::shapes::spiky_star(2, 3, 0.9), std::invalid_argument);     // tips inside
  EXPECT_THROW(sm::shapes::spiky_star(1, 42, 2.0), std::invalid_argument);    // stars overlap
  EXPECT_THROW(sm::shapes::spiky_star(2, -1, 2.0), std::invalid_argument);
}

TEST(Shapes, BumpySphere) {
  for (int level : {1, 3, 4})
    for (double amp : {0.05, 0.3, 0.6})
      for (unsigned seed : {0u, 7u}) {
        const TriMesh m = sm::shapes::bumpy_sphere(level, amp, seed);
        const std::string what = "bumpy level " + std::to_string(level) + " amp " + std::to_string(amp);
        const int p = 1 << (2 * level);
        EXPECT_EQ(m.num_vertices(), 10 * p + 2) << what;
        EXPECT_EQ(m.num_faces(), 20 * p) << what;
        expect_valid_genus0(m, what);
        double rmin = 1e9, rmax = 0;
        for (int i = 0; i < m.num_vertices(); ++i) {
          const double r = m.V.row(i).norm();
          rmin = std::min(rmin, r), rmax = std::max(rmax, r);
        }
        EXPECT_GE(rmin, 1 - amp - 1e-12) << what;
        EXPECT_LE(rmax, 1 + amp + 1e-12) << what;
        EXPECT_GT(rmax - rmin, 0.1 * amp) << what;  // really bumpy
      }
}

TEST(Shapes, BumpySphereDeterministicAndRadial) {
  const TriMesh a = sm::shapes::bumpy_sphere(3, 0.2, 42), b = sm::shapes::bumpy_sphere(3, 0.2, 42);
  const TriMesh c = sm::shapes::bumpy_sphere(3, 0.2, 43);
  EXPECT_EQ(a.V, b.V);
  EXPECT_EQ(a.F, b.F);
  EXPECT_GT((a.V - c.V).cwiseAbs().maxCoeff(), 1e-3);
  // Star-shaped: each vertex is the icosphere's, moved along its own direction.
  const TriMesh ico = sm::shapes::icosphere(3);
  EXPECT_EQ(a.F, ico.F);
  for (int i = 0; i < a.num_vertices(); ++i)
    EXPECT_NEAR((a.V.row(i).normalized() - ico.V.row(i)).norm(), 0, 1e-14);
  EXPECT_THROW(sm::shapes::bumpy_sphere(2, 1.0, 0), std::invalid_argument);
}

}  // namespace
