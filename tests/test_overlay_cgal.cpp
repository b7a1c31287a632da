// Independent check of the overlay: CGAL's arrangement of geodesic arcs on the sphere (exact
// rational directions, the doubles converted exactly by Epeck) built from the edges of both maps
// must have the same number of crossings K and the same number of faces (= merged convex regions,
// before triangulation) as sm::overlay_spherical_meshes. Kept apart from test_overlay.cpp because
// CGAL's arrangement code is slow to compile.
#include <gtest/gtest.h>

#include <CGAL/Arr_geodesic_arc_on_sphere_traits_2.h>
#include <CGAL/Arr_spherical_topology_traits_2.h>
#include <CGAL/Arrangement_on_surface_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <set>
#include <utility>
#include <vector>

#include "certificate.hpp"
#include "overlay.hpp"
#include "shapes.hpp"

namespace {

using namespace sm;
using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using GeomTraits = CGAL::Arr_geodesic_arc_on_sphere_traits_2<Kernel>;
using TopolTraits = CGAL::Arr_spherical_topology_traits_2<GeomTraits>;
using Arrangement = CGAL::Arrangement_on_surface_2<GeomTraits, TopolTraits>;

struct ArrCounts {
  int vertices = 0;          ///< vertices of degree >= 3 (input vertices and crossings)
  int degree2_vertices = 0;  ///< split points CGAL adds where an arc meets its identification curve
  int faces = 0;
};

/// Arrangement of the edges of both maps (sb already in the overlay's frame).
ArrCounts cgal_arrangement(const Faces& fa, const Points& sa, const Faces& fb, const Points& sb) {
  GeomTraits traits;
  Arrangement arr(&traits);
  auto point = traits.construct_point_2_object();
  auto curve = traits.construct_curve_2_object();
  std::vector<GeomTraits::Curve_2> curves;
  for (const auto& [F, S] : {std::pair<const Faces&, const Points&>(fa, sa), {fb, sb}})
    for (const auto& e : mesh_edges(F))
      curves.push_back(curve(point(S(e[0], 0), S(e[0], 1), S(e[0], 2)), point(S(e[1], 0), S(e[1], 1), S(e[1], 2))));
  CGAL::insert(arr, curves.begin(), curves.end());
  ArrCounts c;
  for (auto v = arr.vertices_begin(); v != arr.vertices_end(); ++v) {
    if (v->degree() >= 3) ++c.vertices;
    if (v->degree() == 2) ++c.degree2_vertices;
  }
  c.faces = static_cast<int>(arr.number_of_faces());
  return c;
}

/// Number of merged convex regions: merged faces grouped by (face of A, face of B).
int region_count(const OverlayResult& r) {
  std::set<std::pair<int, int>> regions;
  for (size_t f = 0; f < r.face_a.size(); ++f) regions.insert({r.face_a[f], r.face_b[f]});
  return static_cast<int>(regions.size());
}

void compare(const char* name, const TriMesh& a, const Points& sa, const TriMesh& b, const Points& sb) {
  ASSERT_TRUE(certify_sphere_map(a.F, sa).valid);
  ASSERT_TRUE(certify_sphere_map(b.F, sb).valid);
  const OverlayResult r = overlay_spherical_meshes(a, sa, b, sb);
  ASSERT_EQ(r.retries, 0) << "generic inputs should need no rotation";
  const ArrCounts c = cgal_arrangement(a.F, sa, b.F, sb);
  const int K_cgal = c.vertices - a.num_vertices() - b.num_vertices();
  std::printf("%s: V_A %d V_B %d | overlay K %d regions %d | CGAL K %d faces %d (degree-2 split points %d)\n", name,
              a.num_vertices(), b.num_vertices(), r.num_intersections, region_count(r), K_cgal, c.faces,
              c.degree2_vertices);
  EXPECT_EQ(r.num_intersections, K_cgal);
  EXPECT_EQ(region_count(r), c.faces);
  // Euler on the sphere for the arrangement: R = 2 - V + E with E = E_A + E_B + 2K.
  const int E = static_cast<int>(mesh_edges(a.F).size() + mesh_edges(b.F).size()) + 2 * r.num_intersections;
  EXPECT_EQ(region_count(r), 2 - r.on_a.num_vertices() + E);
}

// Both maps turned by generic rotations so that no vertex lies on CGAL's identification meridian.
const Eigen::Matrix3d kRotA = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 0.9, -0.3).normalized()).toRotationMatrix();
const Eigen::Matrix3d kRotB = Eigen::AngleAxisd(1.3, Eigen::Vector3d(-0.6, 0.1, 0.7).normalized()).toRotationMatrix();

TEST(OverlayCgal, IcosphereVsRotatedIcosphere) {
  const TriMesh a = shapes::icosphere(1), b = shapes::icosphere(2);
  compare("icosphere(1) x icosphere(2)", a, a.V * kRotA.transpose(), b, b.V * kRotB.transpose());
}

TEST(OverlayCgal, BumpySpheres) {
  const TriMesh a = shapes::bumpy_sphere(2, 0.3, 7u), b = shapes::bumpy_sphere(2, 0.3, 8u);
  const Points sa = central_projection(a, surface_centroid(a)), sb = central_projection(b, surface_centroid(b));
  compare("bumpy(2) x bumpy(2)", a, sa * kRotA.transpose(), b, sb * kRotB.transpose());
}

TEST(OverlayCgal, OctahedronVsIcosphere) {
  const TriMesh a = shapes::octahedron(), b = shapes::icosphere(1);
  compare("octahedron x icosphere(1)", a, a.V * kRotA.transpose(), b, b.V * kRotB.transpose());
}

}  // namespace
