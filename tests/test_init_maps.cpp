// Initial maps: tutte and barycentric are certified valid on every procedural shape, laplace on
// the star-shaped ones; laplace reports failure (never loops) when it cannot unfold, and auto
// then falls back to tutte; rotate_onto recovers a known rotation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "certificate.hpp"
#include "init_maps.hpp"
#include "shapes.hpp"

namespace {

using namespace sm;

struct Shape {
  std::string name;
  TriMesh mesh;
  bool star_shaped;
};

const std::vector<Shape>& shapes_under_test() {
  static const std::vector<Shape> s = {
      {"octahedron", shapes::octahedron(), true},
      {"icosahedron", shapes::icosphere(0), true},
      {"icosphere3", shapes::icosphere(3), true},
      {"bumpy_sphere", shapes::bumpy_sphere(3, 0.3, 7u), true},
      {"bent_tube", shapes::bent_tube(48, 16, 8.0, 0.5, 3.0), false},
      {"spiky_star", shapes::spiky_star(3, 6, 3.0), true},
  };
  return s;
}

Points target_of(const TriMesh& m) { return central_projection(m, surface_centroid(m)); }

// A strongly bent tube: eq. 7 folds much of it.
TriMesh strongly_bent_tube() { return shapes::bent_tube(60, 12, 12.0, 0.4, 3.1); }

void expect_valid(const InitResult& r, const TriMesh& m, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(r.X.rows(), m.V.rows());
  EXPECT_TRUE(r.success) << r.message << "\n" << r.certificate.report();
  EXPECT_TRUE(r.certificate.valid);
  EXPECT_EQ(r.certificate.flipped_faces, 0);
  EXPECT_EQ(r.certificate.degenerate_faces, 0);
  EXPECT_NEAR(r.certificate.cover, 1.0, 1e-6);
  // The certificate is the one of the returned X.
  const Certificate c = certify_sphere_map(m.F, r.X);
  EXPECT_TRUE(c.valid);
  for (Eigen::Index i = 0; i < r.X.rows(); ++i) EXPECT_NEAR(r.X.row(i).norm(), 1.0, 1e-12);
  EXPECT_GE(r.time_s, 0.0);
  EXPECT_FALSE(r.message.empty());
}

TEST(InitMaps, TutteValidOnAllShapes) {
  for (const Shape& s : shapes_under_test()) {
    const InitResult r = tutte_init(s.mesh, target_of(s.mesh));
    EXPECT_EQ(r.method, InitMethod::Tutte);
    expect_valid(r, s.mesh, "tutte " + s.name);
  }
}

TEST(InitMaps, BarycentricValidOnAllShapes) {
  for (const Shape& s : shapes_under_test()) {
    const InitResult r = barycentric_init(s.mesh, target_of(s.mesh));
    EXPECT_EQ(r.method, InitMethod::Barycentric);
    expect_valid(r, s.mesh, "barycentric " + s.name);
  }
}

TEST(InitMaps, TetrahedronIsHandled) {
  TriMesh t;
  t.V.resize(4, 3);
  t.V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  t.F.resize(4, 3);
  t.F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  const Points tg = target_of(t);
  ASSERT_TRUE(certify_sphere_map(t.F, tg).valid);  // the faces are outward
  for (InitMethod m : {InitMethod::Laplace, InitMethod::Tutte, InitMethod::Barycentric, InitMethod::Auto})
    expect_valid(initial_map(t, tg, m), t, std::string("tetrahedron ") + to_string(m));
}

TEST(InitMaps, LaplaceValidOnStarShapedShapes) {
  for (const Shape& s : shapes_under_test()) {
    const InitResult r = laplace_init(s.mesh, target_of(s.mesh));
    EXPECT_EQ(r.method, InitMethod::Laplace);
    if (s.star_shaped) {
      expect_valid(r, s.mesh, "laplace " + s.name);
    } else {
      // Whatever the outcome, it terminates and says what happened.
      EXPECT_FALSE(r.message.empty());
      EXPECT_EQ(r.success, r.certificate.valid) << r.message;
    }
  }
}

TEST(InitMaps, LaplaceExtraIterationsMoveAwayFromZero) {
  const TriMesh m = shapes::bumpy_sphere(3, 0.3, 7u);
  InitOptions none;
  none.laplace_extra_iterations = 0;
  InitOptions some;
  some.laplace_extra_iterations = 30;
  const InitResult a = laplace_init(m, target_of(m), none);
  const InitResult b = laplace_init(m, target_of(m), some);
  ASSERT_TRUE(a.success && b.success);
  EXPECT_GE(b.certificate.min_det, a.certificate.min_det);
  EXPECT_GE(b.iterations, a.iterations);
}

TEST(InitMaps, LaplaceReportsFailureAndAutoFallsBackToTutte) {
  const TriMesh m = strongly_bent_tube();
  const Points tg = target_of(m);
  ASSERT_FALSE(certify_sphere_map(m.F, tg).valid);  // eq. 7 is folded here
  InitOptions o;
  o.laplace_max_iterations = 5;
  const InitResult lap = laplace_init(m, tg, o);
  EXPECT_FALSE(lap.success);
  EXPECT_FALSE(lap.certificate.valid);
  EXPECT_LE(lap.iterations, 5);
  EXPECT_NE(lap.message.find("did not unfold"), std::string::npos) << lap.message;
  EXPECT_NE(lap.message.find("folded"), std::string::npos) << lap.message;

  const InitResult a = initial_map(m, tg, InitMethod::Auto, o);
  EXPECT_EQ(a.method, InitMethod::Tutte);
  ASSERT_EQ(a.attempts.size(), 2u);
  EXPECT_EQ(a.attempts[0].method, InitMethod::Laplace);
  EXPECT_FALSE(a.attempts[0].success);
  EXPECT_EQ(a.attempts[1].method, InitMethod::Tutte);
  EXPECT_TRUE(a.attempts[1].success);
  EXPECT_TRUE(a.attempts[0].attempts.empty() && a.attempts[1].attempts.empty());
  expect_valid(a, m, "auto on the strongly bent tube");
  EXPECT_NE(a.message.find("tutte"), std::string::npos) << a.message;
}

TEST(InitMaps, LaplaceStallStops) {
  const TriMesh m = strongly_bent_tube();
  InitOptions o;
  o.laplace_max_iterations = 1000000;  // only the stall (or collapse/work budget) test can stop it
  o.laplace_stall_iterations = 20;
  const InitResult r = laplace_init(m, target_of(m), o);
  if (!r.success) {
    EXPECT_NE(r.message.find("did not unfold"), std::string::npos) << r.message;
  }
  EXPECT_LT(r.time_s, 30.0);
}

TEST(InitMaps, LaplaceDetectsCollapse) {
  // A start with every point in a small cap: half the faces are folded and the mean is ~1.
  const TriMesh m = shapes::icosphere(3);
  Points tg(m.V.rows(), 3);
  for (Eigen::Index i = 0; i < tg.rows(); ++i)
    tg.row(i) = (Eigen::RowVector3d(0, 0, 1) + 0.05 * m.V.row(i)).normalized();
  const InitResult r = laplace_init(m, tg);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("collapsed"), std::string::npos) << r.message;
}

TEST(InitMaps, AutoUsesLaplaceWhenItUnfolds) {
  const TriMesh m = shapes::icosphere(3);
  const InitResult a = initial_map(m, target_of(m), InitMethod::Auto);
  EXPECT_EQ(a.method, InitMethod::Laplace);
  ASSERT_EQ(a.attempts.size(), 1u);
  EXPECT_EQ(a.attempts[0].method, InitMethod::Laplace);
  expect_valid(a, m, "auto on icosphere");
}

TEST(InitMaps, RotateOntoRecoversAKnownRotation) {
  std::mt19937 g(3);
  std::normal_distribution<double> nd;
  const int n = 200;
  Points X(n, 3);
  for (int i = 0; i < n; ++i) X.row(i) = Eigen::RowVector3d(nd(g), nd(g), nd(g)).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Points target = X * R.transpose();
  Points Y = X;
  rotate_onto(Y, target);
  EXPECT_LT((Y - target).cwiseAbs().maxCoeff(), 1e-12);

  // A mirrored target: the best proper rotation (det +1), never a reflection.
  Points mirrored = target;
  mirrored.col(0) *= -1;
  Points Z = X;
  rotate_onto(Z, mirrored);
  const Eigen::Matrix3d M = (X.transpose() * X).ldlt().solve(X.transpose() * Z);  // Z = X M
  EXPECT_NEAR(M.determinant(), 1.0, 1e-9);
  EXPECT_LT((M.transpose() * M - Eigen::Matrix3d::Identity()).norm(), 1e-9);

  Points bad(n - 1, 3);
  EXPECT_THROW(rotate_onto(Y, bad), std::invalid_argument);
}

TEST(InitMaps, TutteAndBarycentricAreRotatedOntoTheTarget) {
  const TriMesh m = shapes::bumpy_sphere(3, 0.3, 7u);
  const Points tg = target_of(m);
  for (InitMethod meth : {InitMethod::Tutte, InitMethod::Barycentric}) {
    const InitResult r = initial_map(m, tg, meth);
    ASSERT_TRUE(r.success) << r.message;
    // Aligned: applying rotate_onto again changes nothing.
    Points again = r.X;
    rotate_onto(again, tg);
    EXPECT_LT((again - r.X).cwiseAbs().maxCoeff(), 1e-9) << to_string(meth);
    // Close to the target on a star-shaped sphere (mean dot product well above 0).
    EXPECT_GT((r.X.array() * tg.array()).rowwise().sum().mean(), 0.5) << to_string(meth);
  }
}

TEST(InitMaps, MismatchedSizesThrow) {
  const TriMesh m = shapes::icosphere(1);
  const Points bad(m.V.rows() - 1, 3);
  for (InitMethod meth : {InitMethod::Laplace, InitMethod::Tutte, InitMethod::Barycentric, InitMethod::Auto})
    EXPECT_THROW(initial_map(m, bad, meth), std::invalid_argument) << to_string(meth);
}

TEST(InitMaps, MethodNames) {
  for (InitMethod meth : {InitMethod::Laplace, InitMethod::Tutte, InitMethod::Barycentric, InitMethod::Auto})
    EXPECT_EQ(parse_init_method(to_string(meth)), meth);
  EXPECT_THROW(parse_init_method("spectral"), std::invalid_argument);
}

// Correctness at a size where clustering and sparse solves matter (speed is measured by
// experiments/bench_kernels, not asserted here).
TEST(InitMaps, LargeMeshValid) {
  const TriMesh m = shapes::bumpy_sphere(6, 0.2, 11u);  // 40962 vertices
  const Points tg = target_of(m);
  for (InitMethod meth : {InitMethod::Tutte, InitMethod::Barycentric, InitMethod::Laplace}) {
    const InitResult r = initial_map(m, tg, meth);
    EXPECT_TRUE(r.success) << to_string(meth) << ": " << r.message;
    std::printf("  %-12s V=%d  iterations=%d  time=%.3f s  min det=%.3g\n", to_string(meth), m.num_vertices(),
                r.iterations, r.time_s, r.certificate.min_det);
    EXPECT_EQ(r.certificate.flipped_faces, 0) << to_string(meth);
  }
}

// unfold_locally: where eq. 7 is valid it is returned unchanged; where it folds, the result is
// valid and every vertex is at least as near its target as in the start (the blend of start and
// target lies on the arc between them), so the objective of eq. 8 does not grow.
double objective_of(const Points& X, const Points& tg) {
  double f = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) f += 1 - X.row(i).dot(tg.row(i).normalized());
  return f;
}

TEST(InitMaps, UnfoldLocallyKeepsAValidTarget) {
  const TriMesh m = shapes::bumpy_sphere(3, 0.3, 7u);
  const Points tg = target_of(m);
  ASSERT_TRUE(certify_sphere_map(m.F, tg).valid);
  const InitResult t = tutte_init(m, tg);
  ASSERT_TRUE(t.success) << t.message;
  const InitResult r = unfold_locally(m, tg, t.X);
  expect_valid(r, m, "unfold_locally on the bumpy sphere");
  for (Eigen::Index i = 0; i < tg.rows(); ++i) EXPECT_NEAR((r.X.row(i) - tg.row(i).normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(objective_of(r.X, tg), 0.0, 1e-9);
}

TEST(InitMaps, UnfoldLocallyRepairsOnlyTheFoldsAndNeverMovesAway) {
  const TriMesh m = strongly_bent_tube();
  const Points tg = target_of(m);
  ASSERT_FALSE(certify_sphere_map(m.F, tg).valid);
  const InitResult t = tutte_init(m, tg);
  ASSERT_TRUE(t.success) << t.message;
  const InitResult r = unfold_locally(m, tg, t.X);
  expect_valid(r, m, "unfold_locally on the strongly bent tube");
  EXPECT_NE(r.message.find("unfolded locally"), std::string::npos) << r.message;
  for (Eigen::Index i = 0; i < tg.rows(); ++i)
    EXPECT_GE(r.X.row(i).dot(tg.row(i).normalized()), t.X.row(i).dot(tg.row(i).normalized()) - 1e-12) << i;
  EXPECT_LT(objective_of(r.X, tg), 0.9 * objective_of(t.X, tg));  // 97 vs 133 when written
  // some vertices stay exactly at the target (the unfolded part of eq. 7)
  int at_target = 0;
  for (Eigen::Index i = 0; i < tg.rows(); ++i) at_target += (r.X.row(i) - tg.row(i).normalized()).norm() < 1e-12;
  EXPECT_GT(at_target, 0);
  // every det at least the bound (the default eps of 1e-3 of the mean face, or half the start's)
  const double mean_det = 8 * M_PI / m.num_faces();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    auto d = [&](const Points& X) {
      return Eigen::Vector3d(X.row(m.F(f, 0))).dot(Eigen::Vector3d(X.row(m.F(f, 1))).cross(Eigen::Vector3d(X.row(m.F(f, 2)))));
    };
    EXPECT_GT(d(r.X), std::min(1e-3 * mean_det, 0.5 * d(t.X)) * (1 - 1e-9)) << f;
  }
}

TEST(InitMaps, UnfoldLocallyGivesUpToTheStart) {
  const TriMesh m = strongly_bent_tube();
  const Points tg = target_of(m);
  const InitResult t = tutte_init(m, tg);
  ASSERT_TRUE(t.success) << t.message;
  LocalUnfoldOptions o;
  o.max_rounds = 1;  // one round cannot unfold this tube
  const InitResult r = unfold_locally(m, tg, t.X, o);
  expect_valid(r, m, "unfold_locally with one round");
  EXPECT_NE(r.message.find("gave up"), std::string::npos) << r.message;
  EXPECT_LT((r.X - t.X).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(unfold_locally(m, tg, Points(3, 3)), std::invalid_argument);
}

}  // namespace
