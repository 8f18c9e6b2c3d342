// Spatial (6-D) vector algebra in Plücker coordinates, after Featherstone, "Rigid Body Dynamics
// Algorithms" (2008). Motion vectors are [angular; linear] = [w; v], force vectors [n; f]. Everything
// is fixed size and inlined: no heap allocation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fast::math {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline Mat3 Skew(const Vec3& a) {
  Mat3 s;
  s << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return s;
}

// Pose of frame C in frame P: R = R_PC (C's axes in P), p = p_PC_P (C's origin from P's, in P).
struct Transform {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();

  static Transform Identity() { return {}; }
  // T_AC = T_AB * T_BC.
  Transform operator*(const Transform& bc) const { return {R * bc.R, p + R * bc.p}; }
  Transform Inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
  Vec3 Apply(const Vec3& x_C) const { return p + R * x_C; }

  // Motion vector given in P, expressed in C about C's origin (Featherstone's X_CP * v).
  Vec6 MotionToChild(const Vec6& v_P) const {
    Vec6 out;
    const Vec3 w = v_P.head<3>();
    out.head<3>().noalias() = R.transpose() * w;
    out.tail<3>().noalias() = R.transpose() * (v_P.tail<3>() - p.cross(w));
    return out;
  }
  // Motion vector given in C, expressed in P (X_PC * v).
  Vec6 MotionToParent(const Vec6& v_C) const {
    Vec6 out;
    const Vec3 w = R * v_C.head<3>();
    out.head<3>() = w;
    out.tail<3>().noalias() = R * v_C.tail<3>() + p.cross(w);
    return out;
  }
  // Force vector given in C, expressed in P about P's origin (X_CP^T * f).
  Vec6 ForceToParent(const Vec6& f_C) const {
    Vec6 out;
    const Vec3 f = R * f_C.tail<3>();
    out.tail<3>() = f;
    out.head<3>().noalias() = R * f_C.head<3>() + p.cross(f);
    return out;
  }
  // A symmetric 6x6 inertia (rigid or articulated) given in C, expressed in P: X_CP^T * I * X_CP.
  // With I = [A B; B^T C] (A, C symmetric) rotated to A', B', C' in P's axes and px = [p]x:
  // top right B' + px C', top left A' + px B'^T - (B' + px C') px.
  Mat6 InertiaToParent(const Mat6& I_C) const {
    Mat6 out;
    SetInertiaToParent<false>(I_C, out);
    return out;
  }
  // out (+)= X_CP^T * I_C * X_CP, without temporaries.
  void AddInertiaToParent(const Mat6& I_C, Mat6& out) const { SetInertiaToParent<true>(I_C, out); }

  template <bool kAdd>
  void SetInertiaToParent(const Mat6& I_C, Mat6& out) const {
    const Mat3 RA = R * I_C.topLeftCorner<3, 3>();
    const Mat3 RB = R * I_C.topRightCorner<3, 3>();
    const Mat3 RC = R * I_C.bottomRightCorner<3, 3>();
    Mat3 A, C;
    for (int i = 0; i < 3; ++i) {
      for (int j = i; j < 3; ++j) {
        A(i, j) = A(j, i) = RA.row(i).dot(R.row(j));
        C(i, j) = C(j, i) = RC.row(i).dot(R.row(j));
      }
    }
    const Mat3 B = RB * R.transpose();
    // px X = p x (columns of X); X px = -(px X^T)^T.
    Mat3 pxC, pxBt;
    for (int j = 0; j < 3; ++j) {
      pxC.col(j) = p.cross(C.col(j));
      pxBt.col(j) = p.cross(B.row(j).transpose());
    }
    const Mat3 TR = B + pxC;
    Mat3 TRpx;  // TR px, row by row: r px = -(p x r)^T
    for (int i = 0; i < 3; ++i) TRpx.row(i) = -p.cross(TR.row(i).transpose()).transpose();
    if constexpr (kAdd) {
      out.topRightCorner<3, 3>() += TR;
      out.bottomLeftCorner<3, 3>() += TR.transpose();
      out.bottomRightCorner<3, 3>() += C;
      out.topLeftCorner<3, 3>() += A + pxBt - TRpx;
    } else {
      out.topRightCorner<3, 3>() = TR;
      out.bottomLeftCorner<3, 3>() = TR.transpose();
      out.bottomRightCorner<3, 3>() = C;
      out.topLeftCorner<3, 3>() = A + pxBt - TRpx;
    }
  }
};

// Spatial cross product for motions: v x m.
inline Vec6 CrossMotion(const Vec6& v, const Vec6& m) {
  Vec6 out;
  const Vec3 w = v.head<3>();
  out.head<3>() = w.cross(m.head<3>());
  out.tail<3>() = w.cross(m.tail<3>()) + v.tail<3>().cross(m.head<3>());
  return out;
}

// Spatial cross product for forces: v x* f.
inline Vec6 CrossForce(const Vec6& v, const Vec6& f) {
  Vec6 out;
  const Vec3 w = v.head<3>();
  out.head<3>() = w.cross(f.head<3>()) + v.tail<3>().cross(f.tail<3>());
  out.tail<3>() = w.cross(f.tail<3>());
  return out;
}

// Spatial inertia about a frame's origin, of a body of mass m, centre of mass c and inertia Ic about
// the centre of mass (all in that frame).
inline Mat6 SpatialInertia(double m, const Vec3& c, const Mat3& Ic) {
  const Mat3 cx = Skew(c);
  Mat6 out;
  out.topLeftCorner<3, 3>() = Ic - m * cx * cx;
  out.topRightCorner<3, 3>() = m * cx;
  out.bottomLeftCorner<3, 3>() = -m * cx;
  out.bottomRightCorner<3, 3>() = m * Mat3::Identity();
  return out;
}

}  // namespace fast::math
