// Coarse-to-fine start (starts/multilevel) and the collapse sequence it is built on
// (core/decimate.hpp): the recorded collapses replay to a closed genus-0 mesh of the target size,
// and the multilevel start is a certified valid map that a back-end solves from.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <set>
#include <stdexcept>

#include "certificate.hpp"
#include "decimate.hpp"
#include "errors.hpp"
#include "mesh.hpp"
#include "multilevel.hpp"
#include "shapes.hpp"
#include "solver.hpp"
#include "topology.hpp"

namespace sm {
namespace {

TriMesh tube() { return shapes::bent_tube(90, 20, 8.0, 0.3, 4.0); }  // v^0 folds: a non-trivial start is needed

Points target_of(const TriMesh& m) { return central_projection(m, surface_centroid(m)); }

// Levels of 150, 450, ... vertices on the tube: several insertion levels in a short test.
MultilevelOptions small_levels() {
  MultilevelOptions o;
  o.coarse_vertices = 150;
  o.level_ratio = 3;
  return o;
}

TEST(CollapseSequence, ReplaysToAClosedGenusZeroMeshOfTheTargetSize) {
  const TriMesh m = tube();
  DecimateOptions o;
  o.target_vertices = 150;
  const std::vector<Collapse> seq = collapse_sequence(m, o);
  ASSERT_EQ(static_cast<int>(seq.size()), m.num_vertices() - 150);
  // Replay: every vertex mapped through the chain of collapses; faces that degenerate disappear.
  std::vector<int> rep(static_cast<size_t>(m.num_vertices()));
  for (int v = 0; v < m.num_vertices(); ++v) rep[v] = v;
  std::set<int> removed;
  for (const Collapse& c : seq) {
    EXPECT_TRUE(removed.insert(c.removed).second) << "vertex " << c.removed << " removed twice";
    EXPECT_EQ(removed.count(c.kept), 0u) << "collapse into the removed vertex " << c.kept;
    rep[c.removed] = c.kept;
  }
  auto find = [&](int v) {
    while (rep[v] != v) v = rep[v];
    return v;
  };
  std::vector<int> index(static_cast<size_t>(m.num_vertices()), -1);
  TriMesh coarse;
  int nv = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (find(v) == v) index[v] = nv++;
  ASSERT_EQ(nv, 150);
  coarse.V.resize(nv, 3);
  for (int v = 0; v < m.num_vertices(); ++v)
    if (index[v] >= 0) coarse.V.row(index[v]) = m.V.row(v);
  std::vector<std::array<int, 3>> faces;
  for (int f = 0; f < m.num_faces(); ++f) {
    const int a = find(m.F(f, 0)), b = find(m.F(f, 1)), c = find(m.F(f, 2));
    if (a != b && b != c && a != c) faces.push_back({index[a], index[b], index[c]});
  }
  coarse.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) coarse.F(static_cast<Eigen::Index>(f), k) = faces[f][k];
  EXPECT_EQ(coarse.num_faces(), 2 * 150 - 4);
  const TopologyReport t = analyse_topology(coarse);
  EXPECT_TRUE(t.accepted);
  EXPECT_EQ(t.genus, 0);
}

TEST(CollapseSequence, RefusesATargetOutOfRange) {
  DecimateOptions o;
  o.target_vertices = 3;
  EXPECT_THROW(collapse_sequence(shapes::octahedron(), o), InputError);
  o.target_vertices = 7;
  EXPECT_THROW(collapse_sequence(shapes::octahedron(), o), InputError);
}

TEST(Multilevel, StartIsCertifiedAndNewtonSolvesFromIt) {
  const TriMesh m = tube();
  const Points target = target_of(m);
  const MultilevelOptions o = small_levels();
  const InitResult r = multilevel_init(m, target, o);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.method, InitMethod::Multilevel) << r.message;
  EXPECT_TRUE(certify_sphere_map(m.F, r.X).valid);
  EXPECT_NE(r.message.find("->"), std::string::npos) << r.message;
  EXPECT_GT(r.iterations, 0);

  SphereProblem problem(m.F, target, o.eps_fraction);
  auto newton = create_backend("newton");
  ASSERT_TRUE(newton);
  const SolverSummary s = newton->solve(problem, r.X, SolverOptions{});
  EXPECT_TRUE(s.status == SolveStatus::Converged || s.status == SolveStatus::Acceptable) << s.message;
  EXPECT_EQ(s.end_state, EndState::FinalIterate);
  EXPECT_TRUE(s.certificate.valid);
  // Close to the optimum already: the start's objective is within a small factor of the end's,
  // unlike the Tutte start of this shape.
  const InitResult tutte = initial_map(m, target, InitMethod::Tutte);
  ASSERT_TRUE(tutte.success);
  EXPECT_LT(problem.objective(r.X.data()), problem.objective(tutte.X.data()));
  EXPECT_LT(problem.objective(r.X.data()), 5 * s.final_objective + 1e-9);
}

// The repair passes lift the thin faces that re-insertion leaves (vertices placed in tiny kernels
// where the coarser map is compressed): the finest level's smallest scaled det rises, and the
// start stays certified.
TEST(Multilevel, RepairSweepsLiftTheThinFacesOfTheStart) {
  const TriMesh m = tube();
  const Points target = target_of(m);
  MultilevelOptions o = small_levels();
  o.repair_sweeps = 0;
  const InitResult plain = multilevel_init(m, target, o);
  o.repair_sweeps = 20;
  const InitResult repaired = multilevel_init(m, target, o);
  ASSERT_TRUE(plain.success) << plain.message;
  ASSERT_TRUE(repaired.success) << repaired.message;
  ASSERT_EQ(repaired.method, InitMethod::Multilevel) << repaired.message;
  EXPECT_TRUE(certify_sphere_map(m.F, repaired.X).valid);
  const double scale = m.num_faces() / (8 * M_PI);
  const double before = scale * min_floating_point_det(m.F, plain.X);
  const double after = scale * min_floating_point_det(m.F, repaired.X);
  EXPECT_GT(after, before);
  EXPECT_LT(before, o.eps_fraction);  // the plain start is below the problem's bound ...
  EXPECT_GT(after, o.eps_fraction);   // ... the repaired one above it
}

TEST(Multilevel, SmallMeshGetsTheAutoStart) {
  const TriMesh m = tube();
  MultilevelOptions o;
  o.coarse_vertices = m.num_vertices();
  const InitResult r = multilevel_init(m, target_of(m), o);
  EXPECT_TRUE(r.success);
  EXPECT_NE(r.method, InitMethod::Multilevel);
  EXPECT_NE(r.message.find("auto start used"), std::string::npos) << r.message;
}

// The options compute_start and the auto order use: the defaults, except finer levels without
// target pull for the distortion objective on large meshes.
TEST(Multilevel, OptionsByObjectiveAndSize) {
  InitOptions init;
  init.level_objective = ObjectiveKind::Paper;
  const MultilevelOptions defaults;
  for (const int n : {1000, kDistortionFineLevelsVertices, 200000}) {
    const MultilevelOptions p = multilevel_options(init, 2e-3, n);
    EXPECT_EQ(p.level_ratio, defaults.level_ratio);
    EXPECT_EQ(p.target_pull, defaults.target_pull);
    EXPECT_EQ(p.eps_fraction, 2e-3);
    EXPECT_EQ(p.objective, ObjectiveKind::Paper);
  }
  init.level_objective = ObjectiveKind::Distortion;
  init.level_objective_lambda = 0.5;
  const MultilevelOptions small = multilevel_options(init, 1e-3, kDistortionFineLevelsVertices - 1);
  EXPECT_EQ(small.level_ratio, defaults.level_ratio);
  EXPECT_EQ(small.target_pull, defaults.target_pull);
  EXPECT_EQ(small.objective, ObjectiveKind::Distortion);
  EXPECT_EQ(small.objective_lambda, 0.5);
  const MultilevelOptions large = multilevel_options(init, 1e-3, kDistortionFineLevelsVertices);
  EXPECT_EQ(large.level_ratio, 2.0);
  EXPECT_EQ(large.target_pull, 0.0);
}

TEST(Multilevel, RefusesBadOptionsAndSizes) {
  const TriMesh m = tube();
  const Points target = target_of(m);
  MultilevelOptions o;
  o.level_ratio = 1;
  EXPECT_THROW(multilevel_init(m, target, o), std::invalid_argument);
  o = {};
  o.backend = "no-such-solver";
  EXPECT_THROW(multilevel_init(m, target, o), std::invalid_argument);
  o = {};
  o.repair_sweeps = -1;
  EXPECT_THROW(multilevel_init(m, target, o), std::invalid_argument);
  o = {};
  o.repair_factor = 0;
  EXPECT_THROW(multilevel_init(m, target, o), std::invalid_argument);
  o = {};
  EXPECT_THROW(multilevel_init(m, target.topRows(10), o), std::invalid_argument);
  EXPECT_THROW(initial_map(m, target, InitMethod::Multilevel), std::invalid_argument);
  EXPECT_EQ(parse_init_method("multilevel"), InitMethod::Multilevel);
}

// The auto start of m is unusable (not valid, or dets <= 0 in floating point), and compute_start
// gives the multilevel start instead: certified, every det > 0 in floating point.
InitResult expect_auto_falls_back_to_multilevel(const TriMesh& m, const Points& target) {
  const InitResult plain = initial_map(m, target, InitMethod::Auto);
  EXPECT_TRUE(!plain.success || min_floating_point_det(m.F, plain.X) <= 0)
      << "this shape's auto start is expected to be unusable: " << plain.message;
  const InitResult r = compute_start(m, target, InitMethod::Auto, InitOptions{}, kDefaultEpsFraction);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.method, InitMethod::Multilevel) << r.message;
  EXPECT_TRUE(certify_sphere_map(m.F, r.X).valid);
  EXPECT_GT(min_floating_point_det(m.F, r.X), 0);
  return r;
}

// The auto start falls back to the multilevel start when laplace does not unfold and tutte's
// rounded map of long thin limbs folds (twelve spikes of length 6 on a unit icosphere): without
// it no back-end could start at all. (Its 1000-vertex coarse mesh still has a valid auto start;
// for a coiled tube there is none at any coarse size but a tetrahedron's, below.)
TEST(Multilevel, AutoStartFallsBackToMultilevelWhenTutteIsNotUsable) {
  const TriMesh m = shapes::spiky_star(3, 12, 6.0);  // 3126 V, twelve spikes of length 6
  const Points target = target_of(m);
  const InitResult r = expect_auto_falls_back_to_multilevel(m, target);
  EXPECT_NE(r.message.find("multilevel start was used"), std::string::npos) << r.message;
  ASSERT_FALSE(r.attempts.empty());
  EXPECT_FALSE(r.attempts.front().method == InitMethod::Multilevel);

  SphereProblem problem(m.F, target, kDefaultEpsFraction);
  SolverOptions so;
  so.max_iterations = 50;
  const SolverSummary s = create_backend("newton")->solve(problem, r.X, so);
  EXPECT_EQ(s.end_state, EndState::FinalIterate) << s.message;
  EXPECT_TRUE(s.certificate.valid);
  EXPECT_LE(s.final_objective, problem.objective(r.X.data()));
  EXPECT_GT(s.iterations, 0);

  // Any other requested method is returned as it is.
  EXPECT_EQ(compute_start(m, target, InitMethod::Tutte, InitOptions{}, kDefaultEpsFraction).method, InitMethod::Tutte);
}

// A tube coiled twice (shapes::coiled_tube, the shape a stress test found): v^0 folds it onto
// itself, the Laplacian collapses and tutte's rounded map folds, on the mesh and on its
// 1000-vertex decimation. The multilevel start then refines from a coarser mesh: a certified map
// with every det > 0 in floating point.
TEST(Multilevel, ACoiledTubeGetsAStartFromACoarserMesh) {
  // 4802 V: the 1000-vertex coarse mesh has no usable start either, so the refinement starts again
  // from a coarser one
  const TriMesh big = shapes::coiled_tube(400, 12, 3, 0.1);
  const InitResult rb = expect_auto_falls_back_to_multilevel(big, target_of(big));
  EXPECT_NE(rb.message.find("coarser start after"), std::string::npos) << rb.message;
  // 362 V (at most 2 x coarse_vertices): refined from a quarter of its size
  const TriMesh m = shapes::coiled_tube(60, 6, 2, 0.1);
  ASSERT_TRUE(analyse_topology(m).accepted);
  const Points target = target_of(m);
  const InitResult r = expect_auto_falls_back_to_multilevel(m, target);
  EXPECT_NE(r.message.find("multilevel: 90 V"), std::string::npos) << r.message;

  SphereProblem problem(m.F, target, kDefaultEpsFraction);
  SolverOptions so;
  so.max_iterations = 100;
  const SolverSummary s = create_backend("newton")->solve(problem, r.X, so);
  EXPECT_EQ(s.end_state, EndState::FinalIterate) << s.message;
  EXPECT_LE(s.final_objective, problem.objective(r.X.data()));
}

}  // namespace
}  // namespace sm
