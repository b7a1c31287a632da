// Distortion of a spherical map (core/distortion.hpp): exact on maps whose distortion is known.
#include <gtest/gtest.h>

#include "distortion.hpp"
#include "shapes.hpp"

namespace {
using namespace sm;

TEST(Distortion, AMeshThatIsItsOwnMapHasNone) {
  const TriMesh m = shapes::icosphere(3);
  const MapDistortion d = map_distortion(m, m.V);
  EXPECT_NEAR(d.conformal_mean, 1, 1e-9);
  EXPECT_NEAR(d.conformal_max, 1, 1e-9);
  EXPECT_NEAR(d.area_log_mean, 0, 1e-9);
  EXPECT_NEAR(d.area_log_max, 0, 1e-9);
  EXPECT_NEAR(d.stretch_l2, 1, 1e-9);
  EXPECT_NEAR(d.stretch_linf, 1, 1e-9);
  EXPECT_EQ(d.degenerate_faces, 0);
}

TEST(Distortion, MeasuredAtEqualTotalArea) {
  TriMesh m = shapes::icosphere(3);
  const Points sphere = m.V;
  m.V *= 3.7;  // a uniform scale is no distortion
  const MapDistortion d = map_distortion(m, sphere);
  EXPECT_NEAR(d.conformal_max, 1, 1e-9);
  EXPECT_NEAR(d.area_log_max, 0, 1e-9);
  EXPECT_NEAR(d.stretch_l2, 1, 1e-9);
}

TEST(Distortion, AStretchedMeshMappedToTheSphere) {
  TriMesh m = shapes::icosphere(3);
  const Points sphere = m.V;
  m.V.col(0) *= 2;  // an ellipsoid 2:1:1 mapped back onto the sphere it came from
  const MapDistortion d = map_distortion(m, sphere);
  EXPECT_GT(d.conformal_mean, 1.2);
  EXPECT_LE(d.conformal_max, 2 + 1e-9);  // a face's stretch ratio is at most the ellipsoid's 2
  EXPECT_GT(d.conformal_max, 1.8);
  EXPECT_GT(d.area_log_mean, 0.05);
  EXPECT_GT(d.stretch_l2, 1);
  EXPECT_GE(d.stretch_linf, d.stretch_l2);
}

TEST(Distortion, RefusesAMapOfAnotherMesh) {
  const TriMesh m = shapes::icosphere(2);
  EXPECT_THROW(map_distortion(m, shapes::icosphere(1).V), std::invalid_argument);
}

}  // namespace
