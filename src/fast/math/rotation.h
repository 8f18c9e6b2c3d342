// Rotation helpers. Quaternions are stored scalar first, [w, x, y, z], and represent R_AB (B's axes
// in A), as in Simbody.
#pragma once

#include <Eigen/Core>

#include "fast/math/spatial.h"

namespace fast::math {

using Vec4 = Eigen::Vector4d;

Mat3 RotX(double a);
Mat3 RotY(double a);
Mat3 RotZ(double a);
// Unit quaternion [w,x,y,z] to rotation matrix.
Mat3 QuatToRot(const Vec4& q);
// Rotation matrix to a unit quaternion with w >= 0.
Vec4 RotToQuat(const Mat3& R);
// Time derivative of q (R_AB) for angular velocity w_AB expressed in B: qdot = 1/2 q * [0, w].
Vec4 QuatDerivativeBody(const Vec4& q, const Vec3& w_B);
// Rotation by angle |v| about v (the SO(3) exponential of skew(v)).
Mat3 RotFromVector(const Vec3& v);
// Rotation vector of R (inverse of RotFromVector, angle in [0, pi]).
Vec3 RotToVector(const Mat3& R);

}  // namespace fast::math
