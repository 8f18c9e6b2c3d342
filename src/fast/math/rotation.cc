#include "fast/math/rotation.h"

#include <Eigen/Geometry>
#include <cmath>

namespace fast::math {

Mat3 RotX(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}

Mat3 RotY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Mat3 RotZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

Mat3 QuatToRot(const Vec4& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Mat3 r;
  r << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return r;
}

Vec4 RotToQuat(const Mat3& R) {
  const Eigen::Quaterniond q(R);
  Vec4 out(q.w(), q.x(), q.y(), q.z());
  if (out[0] < 0) out = -out;
  return out / out.norm();
}

Vec4 QuatDerivativeBody(const Vec4& q, const Vec3& w) {
  return 0.5 * Vec4(-q[1] * w[0] - q[2] * w[1] - q[3] * w[2],  //
                    q[0] * w[0] + q[2] * w[2] - q[3] * w[1],   //
                    q[0] * w[1] - q[1] * w[2] + q[3] * w[0],   //
                    q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
}

Mat3 RotFromVector(const Vec3& v) {
  const double th = v.norm();
  if (th < 1e-12) return Mat3::Identity() + Skew(v);
  return Eigen::AngleAxisd(th, v / th).toRotationMatrix();
}

Vec3 RotToVector(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace fast::math
