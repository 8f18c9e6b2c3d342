#include "fast/math/spatial.h"

#include <gtest/gtest.h>

#include "fast/math/rotation.h"

namespace fast::math {
namespace {

// The explicit 6x6 Plücker motion transform X_CP for the pose of C in P.
Mat6 MotionMatrixToChild(const Transform& T) {
  Mat6 X = Mat6::Zero();
  X.topLeftCorner<3, 3>() = T.R.transpose();
  X.bottomRightCorner<3, 3>() = T.R.transpose();
  X.bottomLeftCorner<3, 3>() = -T.R.transpose() * Skew(T.p);
  return X;
}

Transform RandomPose(int seed) {
  std::srand(static_cast<unsigned>(seed));
  Transform T;
  T.R = RotFromVector(Vec3::Random() * 2.0);
  T.p = Vec3::Random();
  return T;
}

TEST(Spatial, TransformsMatchExplicitMatrices) {
  const Transform T = RandomPose(3);
  const Mat6 X = MotionMatrixToChild(T);
  const Vec6 v = Vec6::Random(), f = Vec6::Random();
  EXPECT_LT((T.MotionToChild(v) - X * v).norm(), 1e-14);
  EXPECT_LT((T.MotionToParent(T.MotionToChild(v)) - v).norm(), 1e-14);
  EXPECT_LT((T.ForceToParent(f) - X.transpose() * f).norm(), 1e-14);
  // Power is frame independent.
  EXPECT_NEAR(T.ForceToParent(f).dot(v), f.dot(T.MotionToChild(v)), 1e-14);
  const Mat6 I = SpatialInertia(2.5, Vec3(0.1, -0.2, 0.3), Vec3(1.0, 2.0, 2.5).asDiagonal());
  EXPECT_LT((T.InertiaToParent(I) - X.transpose() * I * X).norm(), 1e-13);
}

TEST(Spatial, CrossProductsAreDualAndPowerFree) {
  const Vec6 v = Vec6::Random(), m = Vec6::Random(), f = Vec6::Random();
  // (v x*) = -(v x)^T, so f . (v x m) = -(v x* f) . m, and v . (v x* f) = 0.
  EXPECT_NEAR(f.dot(CrossMotion(v, m)), -CrossForce(v, f).dot(m), 1e-14);
  EXPECT_NEAR(v.dot(CrossForce(v, f)), 0.0, 1e-14);
}

TEST(Spatial, InertiaOfOffsetPointMass) {
  // A point mass 2 kg at (0, 0, 1): about the origin, I_xx = I_yy = 2, I_zz = 0.
  const Mat6 I = SpatialInertia(2.0, Vec3(0, 0, 1), Mat3::Zero());
  EXPECT_DOUBLE_EQ(I(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(I(1, 1), 2.0);
  EXPECT_DOUBLE_EQ(I(2, 2), 0.0);
  // Rotating about z at 1 rad/s gives no linear momentum at the origin; moving along x gives p = 2.
  Vec6 v = Vec6::Zero();
  v[3] = 1.0;
  const Vec6 h = I * v;
  EXPECT_DOUBLE_EQ(h[3], 2.0);
  EXPECT_DOUBLE_EQ(h[1], 2.0);  // angular momentum about y of mass at z=1 moving +x
}

}  // namespace
}  // namespace fast::math
