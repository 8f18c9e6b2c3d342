#include "fast/math/rotation.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fast::math {
namespace {

TEST(Rotation, QuaternionRoundTrip) {
  const Mat3 R = RotX(0.3) * RotY(-1.1) * RotZ(2.0);
  const Vec4 q = RotToQuat(R);
  EXPECT_LT((QuatToRot(q) - R).norm(), 1e-14);
}

TEST(Rotation, QuaternionDerivativeMatchesBodyAngularVelocity) {
  // R(t) = R0 * exp(t [w]x): body-frame angular velocity w.
  const Vec3 w(0.3, -0.5, 0.8);
  const Mat3 R0 = RotX(0.2) * RotZ(-0.4);
  const Vec4 q0 = RotToQuat(R0);
  const double h = 1e-6;
  const Vec4 qp = RotToQuat(R0 * RotFromVector(w * h)), qm = RotToQuat(R0 * RotFromVector(-w * h));
  EXPECT_LT(((qp - qm) / (2 * h) - QuatDerivativeBody(q0, w)).norm(), 1e-9);
}

TEST(Rotation, RotationVectorRoundTrip) {
  const Vec3 v(0.2, -1.0, 0.5);
  EXPECT_LT((RotToVector(RotFromVector(v)) - v).norm(), 1e-13);
  EXPECT_NEAR(RotFromVector(Vec3(0, 0, M_PI / 2))(1, 0), 1.0, 1e-15);
}

}  // namespace
}  // namespace fast::math
