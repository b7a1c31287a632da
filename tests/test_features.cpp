// The feature stage (paper Section 5), each step alone: concavity intensity against known dents
// and its invariances; feature regions and points (spikes separated, partition bookkeeping,
// determinism under rigid motion, scale and re-ordering); the region graph against the face
// partition and geodesic bounds; the Hungarian method against brute force; automatic matching of
// a model with its rotated, re-ordered copy; landmark files and their refusals; the feature-guided
// map in its three modes; and SphereProblem's edge rows (derivatives by finite differences).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "certificate.hpp"
#include "concavity.hpp"
#include "errors.hpp"
#include "guided.hpp"
#include "init_maps.hpp"
#include "matching.hpp"
#include "pipeline.hpp"
#include "problem.hpp"
#include "region_graph.hpp"
#include "regions.hpp"
#include "shapes.hpp"
#include "solver.hpp"

namespace {

using namespace sm;
using namespace sm::features;

// ---------------------------------------------------------------------------------------------
// Helpers

Eigen::Matrix3d rotation_about(const Eigen::Vector3d& axis, double degrees) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

double rotation_angle_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI;
}

// x -> s R x + t on every vertex.
TriMesh transformed(const TriMesh& m, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double s = 1.0) {
  TriMesh out = m;
  for (int i = 0; i < m.num_vertices(); ++i) out.V.row(i) = (s * (R * m.V.row(i).transpose()) + t).transpose();
  return out;
}

// A random re-ordering: A's vertex i is B's vertex vperm[i], A's face f is B's face fperm[f]
// (its corners also rotated cyclically, which keeps the orientation).
struct Permuted {
  TriMesh mesh;
  std::vector<int> vperm, fperm;
};

Permuted permuted(const TriMesh& m, unsigned seed) {
  std::mt19937 gen(seed);
  Permuted p;
  p.vperm.resize(m.num_vertices());
  p.fperm.resize(m.num_faces());
  std::iota(p.vperm.begin(), p.vperm.end(), 0);
  std::iota(p.fperm.begin(), p.fperm.end(), 0);
  std::shuffle(p.vperm.begin(), p.vperm.end(), gen);
  std::shuffle(p.fperm.begin(), p.fperm.end(), gen);
  p.mesh.V.resize(m.num_vertices(), 3);
  p.mesh.F.resize(m.num_faces(), 3);
  for (int i = 0; i < m.num_vertices(); ++i) p.mesh.V.row(p.vperm[i]) = m.V.row(i);
  for (int f = 0; f < m.num_faces(); ++f) {
    const int shift = static_cast<int>(gen() % 3);
    for (int k = 0; k < 3; ++k) p.mesh.F(p.fperm[f], k) = p.vperm[m.F(f, (k + shift) % 3)];
  }
  return p;
}

// Relabels by order of first appearance, so that two labellings of one partition compare equal.
std::vector<int> canonical(const std::vector<int>& labels) {
  std::map<int, int> id;
  std::vector<int> out(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    auto it = id.find(labels[i]);
    if (it == id.end()) it = id.emplace(labels[i], static_cast<int>(id.size())).first;
    out[i] = it->second;
  }
  return out;
}

// Number of places two partitions disagree (after canonical relabelling): 0 for the same partition.
int partition_mismatch(const std::vector<int>& a, const std::vector<int>& b) {
  const std::vector<int> ca = canonical(a), cb = canonical(b);
  int bad = 0;
  for (size_t i = 0; i < ca.size(); ++i) bad += ca[i] != cb[i];
  return bad;
}

// Vertices at distance spike_length from the origin: the spike tips of a spiky star.
std::vector<int> spike_tips(const TriMesh& m, double spike_length) {
  std::vector<int> tips;
  for (int i = 0; i < m.num_vertices(); ++i)
    if (std::abs(m.V.row(i).norm() - spike_length) < 1e-9) tips.push_back(i);
  return tips;
}

const TriMesh& star6() {
  static const TriMesh m = shapes::spiky_star(2, 6, 1.8);
  return m;
}

// A spiky star whose spikes have different lengths (each spike stretched along its axis by its
// own factor), so that it has a unique orientation.
TriMesh asymmetric_star() {
  TriMesh m = shapes::spiky_star(2, 5, 1.8);
  const std::vector<int> tips = spike_tips(m, 1.8);
  const double stretch[5] = {1.0, 1.6, 0.6, 2.2, 1.3};
  std::vector<Eigen::Vector3d> axis;
  for (int t : tips) axis.push_back(m.V.row(t).transpose().normalized());
  for (int i = 0; i < m.num_vertices(); ++i) {
    const Eigen::Vector3d v = m.V.row(i).transpose();
    if (v.norm() < 1 + 1e-9) continue;  // the sphere body
    int k = 0;
    for (int j = 1; j < static_cast<int>(axis.size()); ++j)
      if (v.dot(axis[j]) > v.dot(axis[k])) k = j;
    const double h = v.dot(axis[k]);
    m.V.row(i) = (v + (stretch[k] - 1.0) * (h - 1.0) * axis[k]).transpose();
  }
  return m;
}

double surface_area(const TriMesh& m) { return face_areas(m.V, m.F).sum(); }

// Every vertex moved by up to `fraction` of the mean edge length in a random direction: breaks the
// exact symmetries of the procedural shapes (whose ties only rounding would break) and keeps the
// mesh valid.
TriMesh jittered(const TriMesh& m, double fraction, unsigned seed) {
  double mean_edge = 0;
  const auto edges = mesh_edges(m.F);
  for (const auto& e : edges) mean_edge += (m.V.row(e[0]) - m.V.row(e[1])).norm();
  mean_edge /= static_cast<double>(edges.size());
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  TriMesh out = m;
  for (int i = 0; i < m.num_vertices(); ++i)
    out.V.row(i) += fraction * mean_edge * Eigen::RowVector3d(u(gen), u(gen), u(gen));
  return out;
}

// ---------------------------------------------------------------------------------------------
// 1. Concavity intensity

TEST(Concavity, ConvexMeshHasZeroIntensity) {
  const TriMesh m = shapes::icosphere(3);
  const ConcavityResult c = concavity_intensity(m);
  ASSERT_EQ(c.intensity.size(), m.num_vertices());
  ASSERT_EQ(c.relative.size(), m.num_vertices());
  EXPECT_NEAR(c.scale, std::sqrt(surface_area(m)), 1e-12);
  EXPECT_EQ(c.hull_vertices, m.num_vertices());
  EXPECT_GE(c.hull_facets, m.num_faces());  // every vertex on the hull; facets at least the mesh's
  for (int i = 0; i < m.num_vertices(); ++i) {
    EXPECT_GE(c.intensity[i], 0.0);
    EXPECT_LE(c.intensity[i], 1e-12 * c.scale) << "vertex " << i;
    EXPECT_LE(c.relative[i], 1e-12) << "vertex " << i;
  }
}

TEST(Concavity, DentedVertexIntensityIsItsDistanceToTheHullFacet) {
  TriMesh m = shapes::icosphere(2);
  const int v = 0;  // an icosahedron vertex: valence 5, its one-ring a regular pentagon
  const VertexFaces nb = vertex_neighbours(m.F, m.num_vertices());
  ASSERT_EQ(nb.ptr[v + 1] - nb.ptr[v], 5);
  const Eigen::Vector3d d = m.V.row(v).transpose().normalized();
  // The pentagon's plane (normal d, height h) is the hull facet above the dent once v is pushed in:
  // every other vertex of the unit sphere lies below it.
  double h = 0, h_min = 1e9, h_max = -1e9;
  for (int k = nb.ptr[v]; k < nb.ptr[v + 1]; ++k) {
    const double hk = m.V.row(nb.idx[k]).dot(d);
    h += hk / 5, h_min = std::min(h_min, hk), h_max = std::max(h_max, hk);
  }
  ASSERT_LT(h_max - h_min, 1e-12) << "the one-ring is not planar";
  for (int i = 0; i < m.num_vertices(); ++i)
    if (i != v) { ASSERT_LE(m.V.row(i).dot(d), h + 1e-12); }
  m.V.row(v) = 0.5 * d.transpose();

  const ConcavityResult c = concavity_intensity(m);
  EXPECT_NEAR(c.intensity[v], h - 0.5, 1e-12);
  EXPECT_GT(c.intensity[v], 0.4);
  EXPECT_LE(c.intensity[v], 0.5);
  EXPECT_NEAR(c.relative[v], c.intensity[v] / c.scale, 1e-15);
  EXPECT_EQ(c.hull_vertices, m.num_vertices() - 1);
  for (int i = 0; i < m.num_vertices(); ++i)
    if (i != v) { EXPECT_LE(c.intensity[i], 1e-12 * c.scale) << "vertex " << i; }
}

TEST(Concavity, RigidMotionInvariantAndScaleCovariant) {
  const TriMesh m = jittered(asymmetric_star(), 0.05, 1u);
  const ConcavityResult c = concavity_intensity(m);
  ASSERT_GT(c.intensity.maxCoeff(), 0.01) << "the test shape should have concave vertices";
  const Eigen::Matrix3d R = rotation_about({0.3, -1.0, 0.7}, 73.0);
  const Eigen::Vector3d t(2.5, -1.25, 4.0);
  const ConcavityResult cr = concavity_intensity(transformed(m, R, t));
  ASSERT_EQ(cr.intensity.size(), c.intensity.size());
  EXPECT_LT((cr.intensity - c.intensity).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((cr.relative - c.relative).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(cr.scale, c.scale, 1e-9);

  const double s = 3.7;
  const ConcavityResult cs = concavity_intensity(transformed(m, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), s));
  EXPECT_LT((cs.intensity - s * c.intensity).cwiseAbs().maxCoeff(), 1e-9 * s);
  EXPECT_LT((cs.relative - c.relative).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(cs.scale, s * c.scale, 1e-9 * s);
}

TEST(Concavity, CoplanarInputThrows) {
  // A flat, two-sided quad (4 coplanar points).
  TriMesh quad;
  quad.V.resize(4, 3);
  quad.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  quad.F.resize(4, 3);
  quad.F << 0, 1, 2, 0, 2, 3, 0, 2, 1, 0, 3, 2;
  EXPECT_THROW(concavity_intensity(quad), InputError);

  // Flat, two-sided discs: a regular k-gon and a point inside it, all exactly in the plane z = 0.75.
  // CGAL's hull of coplanar points is a triangulated polygon of k - 2 faces: k >= 6 has >= 4.
  for (int k : {5, 6, 12}) {
  SCOPED_TRACE("disc of " + std::to_string(k));
  TriMesh disc;
  disc.V.resize(k + 1, 3);
  disc.V.row(0) = Eigen::RowVector3d(0.125, -0.25, 0.75);
  for (int i = 0; i < k; ++i)
    disc.V.row(i + 1) = Eigen::RowVector3d(std::cos(2 * M_PI * i / k), std::sin(2 * M_PI * i / k), 0.75);
  disc.F.resize(2 * k, 3);
  for (int i = 0; i < k; ++i) {
    disc.F.row(i) << 0, 1 + i, 1 + (i + 1) % k;
    disc.F.row(k + i) << 0, 1 + (i + 1) % k, 1 + i;
  }
  EXPECT_THROW(concavity_intensity(disc), InputError);
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Feature regions and points

void expect_consistent_regions(const TriMesh& m, const FeatureRegions& fr) {
  const int R = static_cast<int>(fr.regions.size());
  ASSERT_GE(R, 1);
  ASSERT_EQ(static_cast<int>(fr.face_region.size()), m.num_faces());
  ASSERT_EQ(static_cast<int>(fr.vertex_region.size()), m.num_vertices());
  std::vector<int> faces(R, 0);
  for (int f = 0; f < m.num_faces(); ++f) {
    ASSERT_GE(fr.face_region[f], 0);
    ASSERT_LT(fr.face_region[f], R);
    ++faces[fr.face_region[f]];
  }
  for (int v = 0; v < m.num_vertices(); ++v) {
    ASSERT_GE(fr.vertex_region[v], 0);
    ASSERT_LT(fr.vertex_region[v], R);
  }
  const Eigen::VectorXd areas = face_areas(m.V, m.F);
  std::vector<double> area(R, 0);
  for (int f = 0; f < m.num_faces(); ++f) area[fr.face_region[f]] += areas[f];
  double sum = 0;
  for (int r = 0; r < R; ++r) {
    SCOPED_TRACE("region " + std::to_string(r));
    EXPECT_EQ(fr.regions[r].faces, faces[r]);
    EXPECT_GT(fr.regions[r].faces, 0);
    EXPECT_NEAR(fr.regions[r].area, area[r], 1e-9 * areas.sum());
    if (r > 0) { EXPECT_GE(fr.regions[r - 1].area, fr.regions[r].area); }  // decreasing area
    sum += fr.regions[r].area;
    const int tip = fr.regions[r].tip_vertex, centre = fr.regions[r].centre_vertex;
    ASSERT_GE(tip, 0);
    ASSERT_LT(tip, m.num_vertices());
    ASSERT_GE(centre, 0);
    ASSERT_LT(centre, m.num_vertices());
    EXPECT_EQ(fr.vertex_region[tip], r);
    EXPECT_EQ(fr.vertex_region[centre], r);
    EXPECT_NE(std::find(fr.feature_points.begin(), fr.feature_points.end(), tip), fr.feature_points.end());
  }
  EXPECT_NEAR(sum, areas.sum(), 1e-9 * areas.sum());
  const std::set<int> points(fr.feature_points.begin(), fr.feature_points.end());
  EXPECT_EQ(points.size(), fr.feature_points.size()) << "a feature point is listed twice";
  for (int p : fr.feature_points) {
    EXPECT_GE(p, 0);
    EXPECT_LT(p, m.num_vertices());
  }
}

// Each spike of the star is a limb touching the hull: its tip starts a region of its own, so the
// six tips lie in six different regions. (Fails with the defaults at the time of writing: the
// crease test isolates every thin spike's apex from all its neighbours, the spike breaks into
// pieces below min_area_fraction, and two spikes' pieces are merged into one body region.)
TEST(Regions, SpikesOfAStarAreSeparated) {
  const TriMesh& m = star6();
  const std::vector<int> tips = spike_tips(m, 1.8);
  ASSERT_EQ(tips.size(), 6u);
  const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
  expect_consistent_regions(m, fr);
  EXPECT_GE(fr.regions.size(), 6u);
  EXPECT_GE(fr.minima, static_cast<int>(fr.regions.size()));
  std::set<int> tip_regions;
  for (int t : tips) tip_regions.insert(fr.vertex_region[t]);
  EXPECT_EQ(tip_regions.size(), tips.size()) << "two spike tips share a region";
  // Every spike tip is a feature point (the tip of its region, I = 0 at the tip).
  for (int t : tips)
    EXPECT_NE(std::find(fr.feature_points.begin(), fr.feature_points.end(), t), fr.feature_points.end()) << "tip " << t;
  // The faces around a tip are in the tip's region.
  const VertexFaces vf = vertex_faces(m.F, m.num_vertices());
  for (int t : tips)
    for (int k = vf.ptr[t]; k < vf.ptr[t + 1]; ++k) EXPECT_EQ(fr.face_region[vf.idx[k]], fr.vertex_region[t]);
}

TEST(Regions, ConvexSphereIsOneRegion) {
  const TriMesh m = shapes::icosphere(2);
  const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
  expect_consistent_regions(m, fr);
  EXPECT_EQ(fr.regions.size(), 1u);
  EXPECT_EQ(fr.regions[0].faces, m.num_faces());
}

TEST(Regions, BumpyAndTubeShapesAreConsistent) {
  for (const TriMesh& m : {shapes::bumpy_sphere(2, 0.9, 5u), shapes::bent_tube(24, 10, 5.0, 0.5, 2.5)}) {
    const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
    expect_consistent_regions(m, fr);
  }
}

// The partition (of faces and of vertices) and the feature points of `b`, a re-ordered copy of
// `a` (vperm / fperm, identity when empty), are those of `a`.
void expect_same_features(const FeatureRegions& a, const FeatureRegions& b, const std::vector<int>& vperm,
                          const std::vector<int>& fperm, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.face_region.size(), b.face_region.size());
  ASSERT_EQ(a.vertex_region.size(), b.vertex_region.size());
  EXPECT_EQ(a.regions.size(), b.regions.size());
  std::vector<int> bf(a.face_region.size()), bv(a.vertex_region.size());
  for (size_t f = 0; f < bf.size(); ++f) bf[f] = b.face_region[fperm.empty() ? f : fperm[f]];
  for (size_t v = 0; v < bv.size(); ++v) bv[v] = b.vertex_region[vperm.empty() ? v : vperm[v]];
  EXPECT_EQ(partition_mismatch(a.face_region, bf), 0) << "faces in other regions";
  EXPECT_EQ(partition_mismatch(a.vertex_region, bv), 0) << "vertices in other regions";
  std::set<int> pa, pb(b.feature_points.begin(), b.feature_points.end());
  for (int v : a.feature_points) pa.insert(vperm.empty() ? v : vperm[v]);
  EXPECT_EQ(pa, pb) << "other feature points";
  // Region areas agree as multisets.
  std::vector<double> aa, ab;
  for (const Region& r : a.regions) aa.push_back(r.area);
  for (const Region& r : b.regions) ab.push_back(r.area);
  std::sort(aa.begin(), aa.end());
  std::sort(ab.begin(), ab.end());
  if (aa.size() == ab.size()) {  // as fractions of the surface: b may be scaled
    const double ta = std::accumulate(aa.begin(), aa.end(), 0.0), tb = std::accumulate(ab.begin(), ab.end(), 0.0);
    for (size_t i = 0; i < aa.size(); ++i) EXPECT_NEAR(aa[i] / ta, ab[i] / tb, 1e-9) << "area " << i;
  }
}

struct DeterminismCase {
  std::string name;
  TriMesh mesh;
};

// Generic shapes: no two quantities the segmentation compares are equal in exact arithmetic.
std::vector<DeterminismCase> generic_cases() {
  return {{"jittered spiky_star(2,6,1.8)", jittered(star6(), 0.05, 2u)},
          {"jittered asymmetric star", jittered(asymmetric_star(), 0.05, 3u)},
          {"jittered spiky_star(2,4,2.2)", jittered(shapes::spiky_star(2, 4, 2.2), 0.05, 4u)}};
}
// The procedural shapes as they are: symmetric, so that equal areas, boundary lengths and
// intensities in exact arithmetic differ only by rounding, which a rigid motion changes.
std::vector<DeterminismCase> symmetric_cases() {
  return {{"spiky_star(2,6,1.8)", star6()},
          {"asymmetric star", asymmetric_star()},
          {"bent_tube", shapes::bent_tube(24, 10, 5.0, 0.5, 2.5)}};
}

void expect_deterministic(const DeterminismCase& dc) {
  SCOPED_TRACE(dc.name);
  const TriMesh& m = dc.mesh;
  const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
  const TriMesh moved = transformed(m, rotation_about({1, -2, 0.5}, 63), {3, -7, 1.5});
  expect_same_features(fr, feature_regions(moved, concavity_intensity(moved)), {}, {}, "rigid motion");
  const TriMesh scaled = transformed(m, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 4.25);
  expect_same_features(fr, feature_regions(scaled, concavity_intensity(scaled)), {}, {}, "uniform scale");
  for (unsigned seed : {11u, 12u}) {
    const Permuted p = permuted(m, seed);
    expect_same_features(fr, feature_regions(p.mesh, concavity_intensity(p.mesh)), p.vperm, p.fperm,
                         "permutation seed " + std::to_string(seed));
  }
}

TEST(Regions, DeterministicOnGenericShapes) {
  for (const DeterminismCase& dc : generic_cases()) {
    const FeatureRegions fr = feature_regions(dc.mesh, concavity_intensity(dc.mesh));
    EXPECT_GE(fr.regions.size(), 3u) << dc.name << ": too few regions for a meaningful test";
    expect_deterministic(dc);
  }
}

// The symmetric procedural shapes as they are: where two alternatives tie in exact arithmetic,
// rounding (which a rigid motion, a scale or a re-ordering changes) picks one of them, so the
// partition is determined up to the shape's symmetry: the same number of regions with the same
// areas (as fractions of the surface), and as many feature points.
void expect_same_up_to_symmetry(const FeatureRegions& a, const FeatureRegions& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.regions.size(), b.regions.size());
  EXPECT_EQ(a.feature_points.size(), b.feature_points.size());
  double ta = 0, tb = 0;
  for (size_t i = 0; i < a.regions.size(); ++i) ta += a.regions[i].area, tb += b.regions[i].area;
  for (size_t i = 0; i < a.regions.size(); ++i)  // ids are by decreasing area
    EXPECT_NEAR(a.regions[i].area / ta, b.regions[i].area / tb, 0.02) << "region " << i;
}

TEST(Regions, DeterminedUpToSymmetryOnSymmetricShapes) {
  for (const DeterminismCase& dc : symmetric_cases()) {
    SCOPED_TRACE(dc.name);
    const TriMesh& m = dc.mesh;
    const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
    const TriMesh moved = transformed(m, rotation_about({1, -2, 0.5}, 63), {3, -7, 1.5});
    expect_same_up_to_symmetry(fr, feature_regions(moved, concavity_intensity(moved)), "rigid motion");
    const TriMesh scaled = transformed(m, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 4.25);
    expect_same_up_to_symmetry(fr, feature_regions(scaled, concavity_intensity(scaled)), "uniform scale");
    for (unsigned seed : {11u, 12u}) {
      const Permuted p = permuted(m, seed);
      expect_same_up_to_symmetry(fr, feature_regions(p.mesh, concavity_intensity(p.mesh)),
                                 "permutation seed " + std::to_string(seed));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 3. Region graph

TEST(RegionGraph, EdgesAreTheAdjacenciesOfTheFacePartition) {
  for (const TriMesh& m : {star6(), asymmetric_star(), shapes::bumpy_sphere(2, 0.9, 5u), shapes::bent_tube(24, 10, 5.0, 0.5, 2.5)}) {
    const FeatureRegions fr = feature_regions(m, concavity_intensity(m));
    const RegionGraph g = region_graph(m, fr);
    const int R = static_cast<int>(fr.regions.size());
    // Independent adjacency: faces sharing an undirected edge.
    std::map<std::pair<int, int>, std::vector<int>> edge_faces;
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int i = m.F(f, k), j = m.F(f, (k + 1) % 3);
        edge_faces[{std::min(i, j), std::max(i, j)}].push_back(f);
      }
    std::map<std::pair<int, int>, double> expected;
    for (const auto& [e, fs] : edge_faces) {
      ASSERT_EQ(fs.size(), 2u);
      const int a = fr.face_region[fs[0]], b = fr.face_region[fs[1]];
      if (a != b) expected[{std::min(a, b), std::max(a, b)}] += (m.V.row(e.first) - m.V.row(e.second)).norm();
    }
    ASSERT_EQ(g.edges.size(), expected.size());
    if (R > 1) { EXPECT_FALSE(g.edges.empty()); }
    ASSERT_EQ(static_cast<int>(g.degree.size()), R);
    std::vector<int> degree(R, 0);
    int removed = 0;
    for (size_t k = 0; k < g.edges.size(); ++k) {
      const RegionEdge& e = g.edges[k];
      SCOPED_TRACE("edge " + std::to_string(e.a) + "-" + std::to_string(e.b));
      EXPECT_LT(e.a, e.b);
      ASSERT_GE(e.a, 0);
      ASSERT_LT(e.b, R);
      if (k > 0) { EXPECT_LT(std::make_pair(g.edges[k - 1].a, g.edges[k - 1].b), std::make_pair(e.a, e.b)); }
      const auto it = expected.find({e.a, e.b});
      ASSERT_NE(it, expected.end()) << "regions that share no mesh edge";
      EXPECT_NEAR(e.shared_boundary, it->second, 1e-9);
      const int ca = fr.regions[e.a].centre_vertex, cb = fr.regions[e.b].centre_vertex;
      EXPECT_TRUE(std::isfinite(e.geodesic));
      EXPECT_GT(e.geodesic, 0.0);
      EXPECT_GE(e.geodesic, (m.V.row(ca) - m.V.row(cb)).norm() - 1e-12);
      EXPECT_EQ(e.kept, e.geodesic <= 2.0 * g.median_geodesic);
      if (e.kept) ++degree[e.a], ++degree[e.b];
      else ++removed;
    }
    EXPECT_EQ(g.degree, degree);
    EXPECT_EQ(g.removed, removed);
  }
}

TEST(RegionGraph, EdgeGeodesicsOnTheUnitSphere) {
  const TriMesh m = shapes::icosphere(3);
  const VertexFaces nb = vertex_neighbours(m.F, m.num_vertices());
  const int src = 0;
  // Targets: the antipode, a vertex about 90 degrees away, and a neighbour.
  int anti = 0, side = 0;
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double c = m.V.row(i).dot(m.V.row(src));
    if (c < m.V.row(anti).dot(m.V.row(src))) anti = i;
    if (std::abs(c) < std::abs(m.V.row(side).dot(m.V.row(src)))) side = i;
  }
  const int nbr = nb.idx[nb.ptr[src]];
  const std::vector<double> d = edge_geodesics(m, nb, src, {anti, side, nbr});
  ASSERT_EQ(static_cast<int>(d.size()), m.num_vertices());
  EXPECT_EQ(d[src], 0.0);
  EXPECT_NEAR(d[nbr], (m.V.row(nbr) - m.V.row(src)).norm(), 1e-15);  // the edge itself is shortest
  for (int t : {anti, side}) {
    const double chord = (m.V.row(t) - m.V.row(src)).norm();
    const double arc = std::acos(std::clamp(m.V.row(t).dot(m.V.row(src)), -1.0, 1.0));
    EXPECT_GE(d[t], chord);
    EXPECT_GE(d[t], arc * 0.999);  // a path of chords on the unit sphere is not much shorter than the arc
    EXPECT_LE(d[t], 1.2 * arc) << "target " << t;
  }
  // Scaled by 2: distances double.
  const TriMesh m2 = transformed(m, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 2.0);
  const std::vector<double> d2 = edge_geodesics(m2, nb, src, {anti});
  EXPECT_NEAR(d2[anti], 2 * d[anti], 1e-12);
}

// ---------------------------------------------------------------------------------------------
// 4. Optimal assignment

// Brute force: the least total cost over all injective maps of the smaller side into the larger.
double brute_force_assignment(const Eigen::MatrixXd& c) {
  const bool t = c.rows() > c.cols();
  const Eigen::MatrixXd m = t ? Eigen::MatrixXd(c.transpose()) : c;  // rows <= cols
  std::vector<int> cols(m.cols());
  std::iota(cols.begin(), cols.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    double s = 0;
    for (int i = 0; i < m.rows(); ++i) s += m(i, cols[i]);
    best = std::min(best, s);
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

void expect_optimal(const Eigen::MatrixXd& c, const std::string& what) {
  SCOPED_TRACE(what);
  const std::vector<int> asg = optimal_assignment(c);
  ASSERT_EQ(static_cast<Eigen::Index>(asg.size()), c.rows());
  std::set<int> used;
  int unassigned = 0;
  double total = 0;
  for (size_t i = 0; i < asg.size(); ++i) {
    if (asg[i] < 0) {
      EXPECT_EQ(asg[i], -1);
      ++unassigned;
      continue;
    }
    ASSERT_LT(asg[i], c.cols());
    EXPECT_TRUE(used.insert(asg[i]).second) << "column " << asg[i] << " used twice";
    total += c(static_cast<Eigen::Index>(i), asg[i]);
  }
  EXPECT_EQ(unassigned, std::max<Eigen::Index>(0, c.rows() - c.cols()));
  EXPECT_EQ(static_cast<Eigen::Index>(used.size()), std::min(c.rows(), c.cols()));
  EXPECT_NEAR(total, brute_force_assignment(c), 1e-9);
}

TEST(Assignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 gen(2024);
  std::uniform_real_distribution<double> u(0, 10);
  std::uniform_int_distribution<int> small(0, 3);  // many ties
  for (int trial = 0; trial < 20; ++trial)
    for (int n = 1; n <= 6; ++n) {
      Eigen::MatrixXd c(n, n), ci(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) c(i, j) = u(gen), ci(i, j) = small(gen);
      expect_optimal(c, "square " + std::to_string(n) + " trial " + std::to_string(trial));
      expect_optimal(ci, "integer square " + std::to_string(n) + " trial " + std::to_string(trial));
      expect_optimal(-c, "negative square " + std::to_string(n) + " trial " + std::to_string(trial));
    }
  for (int trial = 0; trial < 20; ++trial)
    for (const auto& [r, k] : std::vector<std::pair<int, int>>{{3, 5}, {5, 3}, {1, 4}, {4, 1}, {2, 6}, {6, 2}}) {
      Eigen::MatrixXd c(r, k);
      for (int i = 0; i < r; ++i)
        for (int j = 0; j < k; ++j) c(i, j) = u(gen);
      expect_optimal(c, std::to_string(r) + "x" + std::to_string(k) + " trial " + std::to_string(trial));
    }
}

TEST(Assignment, KnownSmallCasesAndEmpty) {
  Eigen::MatrixXd c(3, 3);
  c << 4, 1, 3, 2, 0, 5, 3, 2, 2;  // optimum 1 + 2 + 2 = 5: rows -> columns 1, 0, 2
  EXPECT_EQ(optimal_assignment(c), (std::vector<int>{1, 0, 2}));
  Eigen::MatrixXd tall(3, 1);
  tall << 5, 1, 3;
  EXPECT_EQ(optimal_assignment(tall), (std::vector<int>{-1, 0, -1}));
  EXPECT_TRUE(optimal_assignment(Eigen::MatrixXd(0, 3)).empty());
  EXPECT_EQ(optimal_assignment(Eigen::MatrixXd(2, 0)), (std::vector<int>{-1, -1}));
}

// ---------------------------------------------------------------------------------------------
// 5. Automatic matching

TEST(Matching, RecoversRotationAndVertexPairsOfARotatedReorderedCopy) {
  // Jittered, so that the segmentation of B does not depend on how rounding breaks ties (see
  // Regions.DeterministicOnSymmetricShapes).
  const TriMesh a = jittered(asymmetric_star(), 0.05, 3u);
  const Eigen::Matrix3d R = rotation_about({0.2, 0.9, -0.4}, 70);
  const Permuted p = permuted(transformed(a, R, {1.5, -0.5, 2.0}), 7u);
  const TriMesh& b = p.mesh;
  const ModelFeatures fa = analyse_features(a), fb = analyse_features(b);
  ASSERT_GE(fa.regions.regions.size(), 5u);
  const FeatureMatch fm = match_features(a, fa, b, fb);
  EXPECT_GT(fm.candidates, 0);
  EXPECT_FALSE(fm.alignment.empty());
  EXPECT_LT(rotation_angle_deg(fm.rotation * R.transpose()), 5.0) << "alignment " << fm.alignment;
  EXPECT_NEAR(fm.rotation.determinant(), 1.0, 1e-9);

  // Regions: unique, in range, most of them matched.
  std::set<int> ra, rb;
  for (const RegionPair& rp : fm.regions) {
    ASSERT_GE(rp.a, 0);
    ASSERT_LT(rp.a, static_cast<int>(fa.regions.regions.size()));
    ASSERT_GE(rp.b, 0);
    ASSERT_LT(rp.b, static_cast<int>(fb.regions.regions.size()));
    EXPECT_TRUE(ra.insert(rp.a).second);
    EXPECT_TRUE(rb.insert(rp.b).second);
    EXPECT_LE(rp.cost, MatchOptions{}.max_region_cost);
  }
  EXPECT_GE(fm.regions.size(), fa.regions.regions.size() * 8 / 10);

  // Points: unique, in range, and mostly the true correspondence.
  ASSERT_GE(fm.points.size(), 5u);
  std::set<int> va, vb;
  int correct = 0;
  for (const PointPair& pp : fm.points) {
    ASSERT_GE(pp.vertex_a, 0);
    ASSERT_LT(pp.vertex_a, a.num_vertices());
    ASSERT_GE(pp.vertex_b, 0);
    ASSERT_LT(pp.vertex_b, b.num_vertices());
    EXPECT_TRUE(va.insert(pp.vertex_a).second) << "vertex of A paired twice";
    EXPECT_TRUE(vb.insert(pp.vertex_b).second) << "vertex of B paired twice";
    EXPECT_LE(pp.distance, MatchOptions{}.max_point_distance);
    correct += p.vperm[pp.vertex_a] == pp.vertex_b;
  }
  EXPECT_GE(correct * 10, static_cast<int>(fm.points.size()) * 8)
      << correct << " of " << fm.points.size() << " pairs are the true correspondence";
  // Every spike tip is matched to its image (the stretch keeps the vertex indices of the star).
  const std::vector<int> tips = spike_tips(shapes::spiky_star(2, 5, 1.8), 1.8);
  ASSERT_EQ(tips.size(), 5u);
  for (int t : tips) {
    bool found = false;
    for (const PointPair& pp : fm.points) found |= pp.vertex_a == t && pp.vertex_b == p.vperm[t];
    EXPECT_TRUE(found) << "spike tip " << t << " not matched to its image";
  }
}

TEST(Matching, IdenticalModelsMatchWithIdentity) {
  const TriMesh a = asymmetric_star();
  const ModelFeatures fa = analyse_features(a);
  const FeatureMatch fm = match_features(a, fa, a, fa);
  EXPECT_LT(rotation_angle_deg(fm.rotation), 1e-6);
  EXPECT_NEAR(fm.cost, 0.0, 1e-9);
  EXPECT_EQ(fm.regions.size(), fa.regions.regions.size());
  for (const RegionPair& rp : fm.regions) EXPECT_EQ(rp.a, rp.b);
  EXPECT_EQ(fm.points.size(), fa.regions.feature_points.size());
  for (const PointPair& pp : fm.points) EXPECT_EQ(pp.vertex_a, pp.vertex_b);
}

// ---------------------------------------------------------------------------------------------
// 6. Landmark files

class Landmarks : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    const std::string path = ::testing::TempDir() + "sm_features_" + name + ".txt";
    std::ofstream(path) << text;
    return path;
  }
  // Expects read_landmarks to throw InputError naming the file and (line > 0) ":line:".
  void expect_refused(const std::string& name, const std::string& text, int line, int na = 10, int nb = 20,
                      int min_pairs = 1) {
    SCOPED_TRACE(name);
    const std::string path = write(name, text);
    try {
      read_landmarks(path, na, nb, min_pairs);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      if (line > 0) { EXPECT_NE(msg.find(":" + std::to_string(line) + ":"), std::string::npos) << msg; }
    } catch (const std::exception& e) {
      ADD_FAILURE() << "threw another exception: " << e.what();
    }
  }
};

TEST_F(Landmarks, GoodFileWithCommentsAndBlankLines) {
  const std::string path = write("good", "# landmarks A -> B\n\n0 19\n  3\t4   # a comment\n\n   \n9 0\n# end\n7 7");
  const std::vector<Landmark> l = read_landmarks(path, 10, 20, 2);
  ASSERT_EQ(l.size(), 4u);
  EXPECT_EQ(l[0].a, 0);
  EXPECT_EQ(l[0].b, 19);
  EXPECT_EQ(l[1].a, 3);
  EXPECT_EQ(l[1].b, 4);
  EXPECT_EQ(l[2].a, 9);
  EXPECT_EQ(l[2].b, 0);
  EXPECT_EQ(l[3].a, 7);
  EXPECT_EQ(l[3].b, 7);
}

TEST_F(Landmarks, Refusals) {
  expect_refused("a_out_of_range", "# c\n1 2\n10 3\n", 3);
  expect_refused("b_out_of_range", "1 2\n\n4 20\n", 3);
  expect_refused("a_repeated", "1 2\n3 4\n1 5\n", 3);
  expect_refused("b_repeated", "1 2\n\n# x\n3 2\n", 4);
  expect_refused("three_fields", "1 2\n3 4 5\n", 2);
  expect_refused("one_field", "7\n", 1);
  expect_refused("not_a_number", "1 2\n3 x\n", 2);
  expect_refused("decimal", "1.0 2\n", 1);
  expect_refused("negative", "1 2\n-3 4\n", 2);
  expect_refused("huge", "1 2\n99999999999999999999 4\n", 2);
  expect_refused("too_few", "1 2\n3 4\n", 0, 10, 20, 3);
  expect_refused("empty", "# nothing\n\n", 0);
  expect_refused("utf8", "1 2\n3 \xc3\xa9\n", 2);
  try {
    const std::string missing = ::testing::TempDir() + "sm_features_no_such_file.txt";
    read_landmarks(missing, 10, 20);
    ADD_FAILURE() << "a missing file was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sm_features_no_such_file.txt"), std::string::npos) << e.what();
  }
}

TEST(GuidedMode, ParsesAndRefuses) {
  EXPECT_EQ(parse_guided_mode("rotation"), GuidedMode::Rotation);
  EXPECT_EQ(parse_guided_mode("paper"), GuidedMode::Paper);
  EXPECT_EQ(parse_guided_mode("elastic"), GuidedMode::Elastic);
  EXPECT_STREQ(to_string(GuidedMode::Paper), "paper");
  EXPECT_THROW(parse_guided_mode("Elastic"), std::invalid_argument);
  EXPECT_THROW(parse_guided_mode(""), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// 7. Feature-guided map

struct GuidedSetup {
  TriMesh mesh;
  Points sphere_b;
};

// A certified map of bumpy_sphere(2, 0.3, 3) from the pipeline (newton).
const GuidedSetup& bumpy_setup() {
  static const GuidedSetup s = [] {
    GuidedSetup g;
    g.mesh = shapes::bumpy_sphere(2, 0.3, 3u);
    const ParamRun run = run_param(g.mesh, ParamRequest{});
    if (!run.valid) throw std::runtime_error("run_param gave no certified map");
    g.sphere_b = run.solve.X;
    return g;
  }();
  return s;
}

std::vector<Landmark> spread_pairs(int n, int count) {
  std::vector<Landmark> p;
  for (int k = 0; k < count; ++k) p.push_back({k * n / count, k * n / count});
  return p;
}

bool all_faces_positive(const Faces& F, const Points& X) {
  for (int f = 0; f < F.rows(); ++f)
    if (orientation_sign(X.row(F(f, 0)).transpose(), X.row(F(f, 1)).transpose(), X.row(F(f, 2)).transpose()) <= 0)
      return false;
  return true;
}

TEST(Guided, RotationModeRecoversTheRotation) {
  const GuidedSetup& s = bumpy_setup();
  ASSERT_TRUE(certify_sphere_map(s.mesh.F, s.sphere_b).valid);
  const Eigen::Matrix3d R = rotation_about({1, 0.5, -0.3}, 50);
  const Points sa = s.sphere_b * R.transpose();
  const std::vector<Landmark> pairs = spread_pairs(s.mesh.num_vertices(), 5);
  GuidedOptions opt;
  opt.mode = GuidedMode::Rotation;
  const GuidedResult r = guide_sphere_map(s.mesh, s.sphere_b, sa, pairs, opt);
  EXPECT_LT(rotation_angle_deg(r.rotation * R.transpose()), 1e-9);
  EXPECT_GT(r.residual_before, 0.1);
  EXPECT_LT(r.residual_rotated, 1e-9);
  EXPECT_LT(r.residual_after, 1e-9);
  EXPECT_LT(r.residual_after_max, 1e-9);
  EXPECT_FALSE(r.solved);
  EXPECT_TRUE(r.valid);
  EXPECT_TRUE(r.certificate.valid);
  ASSERT_EQ(r.sphere.rows(), s.mesh.num_vertices());
  EXPECT_LT((r.sphere - sa).cwiseAbs().maxCoeff(), 1e-12);  // the whole map, not only the pairs
}

TEST(Guided, RefusesBadInput) {
  const TriMesh m = shapes::icosphere(1);
  const Points& s = m.V;
  EXPECT_THROW(guide_sphere_map(m, s, s, {}), std::invalid_argument);
  EXPECT_THROW(guide_sphere_map(m, s, s, {{0, m.num_vertices()}}), std::invalid_argument);
  EXPECT_THROW(guide_sphere_map(m, s, s, {{-1, 0}}), std::invalid_argument);
  GuidedOptions opt;
  opt.backend = "no_such_backend";
  EXPECT_THROW(guide_sphere_map(m, s, s, {{0, 0}, {5, 5}}, opt), std::invalid_argument);
}

// Rotated map with the pair vertices moved `angle` radians along the sphere in random directions.
Points displaced_pairs(const Points& rotated, const std::vector<Landmark>& pairs, double angle, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> g;
  Points sa = rotated;
  for (const Landmark& p : pairs) {
    const Eigen::Vector3d v = rotated.row(p.a).transpose();
    Eigen::Vector3d t(g(gen), g(gen), g(gen));
    t = (t - t.dot(v) * v).normalized();
    sa.row(p.a) = (std::cos(angle) * v + std::sin(angle) * t).transpose();
  }
  return sa;
}

TEST(Guided, ElasticModeMeetsThePairs) {
  const GuidedSetup& s = bumpy_setup();
  const Eigen::Matrix3d R = rotation_about({-0.4, 1, 0.2}, 35);
  const std::vector<Landmark> pairs = spread_pairs(s.mesh.num_vertices(), 5);
  const Points sa = displaced_pairs(s.sphere_b * R.transpose(), pairs, 0.05, 9u);
  ASSERT_TRUE(certify_sphere_map(s.mesh.F, sa).valid) << "the displaced map should stay valid";
  GuidedOptions opt;  // elastic, newton
  const GuidedResult r = guide_sphere_map(s.mesh, s.sphere_b, sa, pairs, opt);
  EXPECT_TRUE(r.solved);
  EXPECT_GT(r.residual_rotated, 0.01);
  EXPECT_LT(rotation_angle_deg(r.rotation * R.transpose()), 3.0);
  EXPECT_LE(10 * r.residual_after, r.residual_rotated)
      << "after " << r.residual_after << " rotated " << r.residual_rotated << ": " << r.message;
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_TRUE(r.certificate.valid) << r.certificate.report();
  ASSERT_EQ(r.sphere.rows(), s.mesh.num_vertices());
  EXPECT_TRUE(all_faces_positive(s.mesh.F, r.sphere));
  EXPECT_EQ(r.constraints, s.mesh.num_vertices() + s.mesh.num_faces());
}

TEST(Guided, PaperModeOnIpoptStaysRigid) {
  if (!create_backend("ipopt")) GTEST_SKIP() << "ipopt not compiled in";
  const TriMesh m = shapes::icosphere(2);
  const Points& sb = m.V;  // the icosphere's own vertices: a valid map
  const Eigen::Matrix3d R = rotation_about({0.3, 0.4, 1.0}, 25);
  const Points sa = sb * R.transpose();
  const std::vector<Landmark> pairs = spread_pairs(m.num_vertices(), 4);
  GuidedOptions opt;
  opt.mode = GuidedMode::Paper;
  const GuidedResult r = guide_sphere_map(m, sb, sa, pairs, opt);
  const int E = static_cast<int>(mesh_edges(m.F).size());
  EXPECT_EQ(r.constraints, m.num_vertices() + 3 * m.num_faces() + E);
  EXPECT_TRUE(r.solved);
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_TRUE(r.certificate.valid) << r.certificate.report();
  EXPECT_LT(r.rotation_disagreement, 1e-2) << r.message;
  EXPECT_LT(r.rigidity_error, 1e-2) << r.message;
  EXPECT_LT(r.residual_after, 0.5 * r.residual_before) << "the map did not turn towards the pairs";
}

TEST(Guided, BackendWithoutEdgeRowsRefusesTheProblem) {
  auto newton = create_backend("newton");
  if (!newton) GTEST_SKIP() << "newton not compiled in";
  EXPECT_FALSE(newton->info().edge_constraints);
  if (auto ipopt = create_backend("ipopt")) { EXPECT_TRUE(ipopt->info().edge_constraints); }
  const TriMesh m = shapes::icosphere(1);
  SphereProblem problem(m.F, m.V, kDefaultEpsFraction);
  const auto edges = problem.edges();
  std::vector<double> values, bands;
  for (const auto& e : edges) values.push_back(m.V.row(e[0]).dot(m.V.row(e[1]))), bands.push_back(1e-3);
  problem.set_edge_constraints(values, bands);
  const Points start = m.V * rotation_about({1, 1, 0}, 10).transpose();
  const SolverSummary s = newton->solve(problem, start, SolverOptions{});
  EXPECT_EQ(s.status, SolveStatus::Failed);
  EXPECT_EQ(s.native_status, "unsupported_problem");
  EXPECT_FALSE(s.message.empty());
  // Without edge rows the same back-end solves it.
  SphereProblem plain(m.F, m.V, kDefaultEpsFraction);
  const SolverSummary ok = newton->solve(plain, start, SolverOptions{});
  EXPECT_NE(ok.native_status, "unsupported_problem");
  EXPECT_NE(ok.status, SolveStatus::Failed);
}

// ---------------------------------------------------------------------------------------------
// 8. SphereProblem's edge rows

struct EdgeProblem {
  TriMesh mesh;
  std::vector<double> values, bands;
};

EdgeProblem edge_problem_input() {
  EdgeProblem e;
  e.mesh = shapes::icosphere(1);
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> u(0.1, 0.9);
  for (size_t k = 0; k < mesh_edges(e.mesh.F).size(); ++k) e.values.push_back(u(gen)), e.bands.push_back(0.01 * u(gen));
  return e;
}

Eigen::VectorXd random_point(int n, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd x(3 * n);
  for (int i = 0; i < 3 * n; ++i) x[i] = u(gen);
  return x;
}

TEST(EdgeRows, CountsBoundsAndRefusals) {
  const EdgeProblem in = edge_problem_input();
  const int V = in.mesh.num_vertices(), F = in.mesh.num_faces(), E = static_cast<int>(in.values.size());
  ASSERT_EQ(E, 3 * F / 2);
  for (ConstraintMode mode : {ConstraintMode::PerFace, ConstraintMode::Paper}) {
    SCOPED_TRACE(to_string(mode));
    SphereProblem p(in.mesh.F, in.mesh.V, kDefaultEpsFraction, mode);
    const int rpf = mode == ConstraintMode::Paper ? 3 : 1;
    EXPECT_EQ(p.num_constraints(), V + rpf * F);
    EXPECT_FALSE(p.has_edge_constraints());
    const int nnz0 = p.jacobian_nnz(), hnnz0 = p.hessian_nnz();
    p.set_edge_constraints(in.values, in.bands);
    EXPECT_TRUE(p.has_edge_constraints());
    EXPECT_EQ(p.num_edge_constraints(), E);
    EXPECT_EQ(p.num_constraints(), V + rpf * F + E);
    EXPECT_EQ(p.jacobian_nnz(), nnz0 + 6 * E);
    EXPECT_EQ(p.hessian_nnz(), hnnz0 + 3 * E);
    EXPECT_EQ(p.edges(), mesh_edges(in.mesh.F));
    std::vector<double> lo(p.num_constraints()), hi(p.num_constraints());
    p.constraint_bounds(lo.data(), hi.data(), 1e19);
    for (int e = 0; e < E; ++e) {
      EXPECT_DOUBLE_EQ(lo[V + rpf * F + e], in.values[e] - in.bands[e]);
      EXPECT_DOUBLE_EQ(hi[V + rpf * F + e], in.values[e] + in.bands[e]);
    }
    // The edge rows' values are v_i . v_j.
    const Eigen::VectorXd x = random_point(V, 3);
    std::vector<double> g(p.num_constraints());
    p.constraints(x.data(), g.data());
    const auto edges = p.edges();
    for (int e = 0; e < E; ++e)
      EXPECT_NEAR(g[V + rpf * F + e], x.segment<3>(3 * edges[e][0]).dot(x.segment<3>(3 * edges[e][1])), 1e-15);

    std::vector<double> short_values(in.values.begin(), in.values.end() - 1);
    EXPECT_THROW(p.set_edge_constraints(short_values, in.bands), std::invalid_argument);
    EXPECT_THROW(p.set_edge_constraints(in.values, short_values), std::invalid_argument);
    std::vector<double> negative = in.bands;
    negative[3] = -1e-6;
    EXPECT_THROW(p.set_edge_constraints(in.values, negative), std::invalid_argument);
    std::vector<double> nan = in.bands;
    nan[0] = std::nan("");
    EXPECT_THROW(p.set_edge_constraints(in.values, nan), std::invalid_argument);
    std::vector<double> inf_values = in.values;
    inf_values[1] = std::numeric_limits<double>::infinity();
    EXPECT_THROW(p.set_edge_constraints(inf_values, in.bands), std::invalid_argument);
    EXPECT_EQ(p.num_edge_constraints(), E) << "a refused call changed the rows";
    std::vector<double> zero(E, 0.0);
    EXPECT_NO_THROW(p.set_edge_constraints(in.values, zero));  // equalities (the paper's)
  }
}

Eigen::MatrixXd dense_jacobian(const SphereProblem& p, const double* x) {
  std::vector<int> rows(p.jacobian_nnz()), cols(p.jacobian_nnz());
  std::vector<double> vals(p.jacobian_nnz());
  p.jacobian_structure(rows.data(), cols.data());
  p.jacobian_values(x, vals.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
  for (int k = 0; k < p.jacobian_nnz(); ++k) {
    EXPECT_GE(rows[k], 0);
    EXPECT_LT(rows[k], p.num_constraints());
    EXPECT_GE(cols[k], 0);
    EXPECT_LT(cols[k], p.num_variables());
    J(rows[k], cols[k]) += vals[k];
  }
  return J;
}

TEST(EdgeRows, JacobianMatchesFiniteDifferences) {
  const EdgeProblem in = edge_problem_input();
  for (ConstraintMode mode : {ConstraintMode::PerFace, ConstraintMode::Paper}) {
    SCOPED_TRACE(to_string(mode));
    SphereProblem p(in.mesh.F, in.mesh.V, kDefaultEpsFraction, mode);
    p.set_edge_constraints(in.values, in.bands);
    const Eigen::VectorXd x = random_point(p.num_vertices(), 17);
    const Eigen::MatrixXd J = dense_jacobian(p, x.data());
    const double h = 1e-6;
    Eigen::VectorXd gp(p.num_constraints()), gm(p.num_constraints());
    double worst = 0;
    for (int j = 0; j < p.num_variables(); ++j) {
      Eigen::VectorXd xp = x, xm = x;
      xp[j] += h, xm[j] -= h;
      p.constraints(xp.data(), gp.data());
      p.constraints(xm.data(), gm.data());
      worst = std::max(worst, ((gp - gm) / (2 * h) - J.col(j)).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-6);
    // The edge block is not empty (a test of zeros against zeros would pass).
    const int e0 = p.num_vertices() + p.num_orientation_constraints();
    EXPECT_GT(J.bottomRows(p.num_edge_constraints()).cwiseAbs().maxCoeff(), 0.1);
    EXPECT_EQ(J.rows() - e0, p.num_edge_constraints());
  }
}

TEST(EdgeRows, HessianOfTheLagrangianMatchesFiniteDifferences) {
  const EdgeProblem in = edge_problem_input();
  for (ConstraintMode mode : {ConstraintMode::PerFace, ConstraintMode::Paper})
    for (ObjectiveForm form : {ObjectiveForm::Linear, ObjectiveForm::Quadratic}) {
      SCOPED_TRACE(std::string(to_string(mode)) + " " + to_string(form));
      std::mt19937 gen(23);
      std::uniform_real_distribution<double> u(-1, 1);
      Points target = in.mesh.V;
      for (int i = 0; i < target.rows(); ++i) {
        target.row(i) += 0.2 * Eigen::RowVector3d(u(gen), u(gen), u(gen));
        target.row(i).normalize();
      }
      SphereProblem p(in.mesh.F, target, kDefaultEpsFraction, mode, form);
      p.set_edge_constraints(in.values, in.bands);
      const int nv = p.num_variables(), nc = p.num_constraints();
      const Eigen::VectorXd x = random_point(p.num_vertices(), 29);
      Eigen::VectorXd lambda(nc);
      for (int r = 0; r < nc; ++r) lambda[r] = u(gen);
      const double sigma = 0.5 + std::abs(u(gen));

      std::vector<int> rows(p.hessian_nnz()), cols(p.hessian_nnz());
      std::vector<double> vals(p.hessian_nnz());
      p.hessian_structure(rows.data(), cols.data());
      p.hessian_values(x.data(), sigma, lambda.data(), vals.data());
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nv, nv);
      std::set<std::pair<int, int>> seen;
      for (int k = 0; k < p.hessian_nnz(); ++k) {
        ASSERT_GE(rows[k], cols[k]) << "entry " << k << " is above the diagonal";
        ASSERT_LT(rows[k], nv);
        ASSERT_GE(cols[k], 0);
        EXPECT_TRUE(seen.insert({rows[k], cols[k]}).second) << "entry (" << rows[k] << "," << cols[k] << ") twice";
        H(rows[k], cols[k]) += vals[k];
        if (rows[k] != cols[k]) H(cols[k], rows[k]) += vals[k];
      }
      // Gradient of the Lagrangian sigma f + lambda . g.
      auto lagrangian_gradient = [&](const Eigen::VectorXd& y) {
        Eigen::VectorXd grad(nv);
        p.objective_gradient(y.data(), grad.data());
        return Eigen::VectorXd(sigma * grad + dense_jacobian(p, y.data()).transpose() * lambda);
      };
      const double h = 1e-6;
      double worst = 0;
      for (int j = 0; j < nv; ++j) {
        Eigen::VectorXd xp = x, xm = x;
        xp[j] += h, xm[j] -= h;
        worst = std::max(worst, ((lagrangian_gradient(xp) - lagrangian_gradient(xm)) / (2 * h) - H.col(j)).cwiseAbs().maxCoeff());
      }
      EXPECT_LT(worst, 1e-6);
      // The edge rows' multipliers alone give the identity blocks.
      Eigen::VectorXd only_edges = Eigen::VectorXd::Zero(nc);
      only_edges.tail(p.num_edge_constraints()).setOnes();
      p.hessian_values(x.data(), 0.0, only_edges.data(), vals.data());
      double edge_diag = 0;
      for (int k = 0; k < p.hessian_nnz(); ++k)
        if (rows[k] != cols[k]) edge_diag = std::max(edge_diag, std::abs(vals[k]));
      EXPECT_NEAR(edge_diag, 1.0, 1e-15);
    }
}

}  // namespace
