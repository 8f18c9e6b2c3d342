// Node queries against hand-computed kinematics, and point loads against Newton-Euler by hand.
#include <gtest/gtest.h>

#include "fast/dynamics/multibody.h"
#include "fast/math/rotation.h"

namespace fast::dynamics {
namespace {

TEST(Nodes, SpinningBodyGivesRigidBodyKinematics) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "rotor";
  b.mass = 2.0;
  b.inertia = Vec3(1, 1, 2).asDiagonal();
  b.joint.type = "free";
  mb.AddBody(b);
  NodeSpec n;
  n.name = "rim";
  n.body = "rotor";
  n.T_BN.p = Vec3(0.5, 0, 0);
  n.T_BN.R = math::RotX(M_PI / 2);
  mb.AddNode(n);
  auto m = mb.Compile();
  ASSERT_TRUE(m.ok());
  State s = State::Zero(*m);
  const double w = 3.0;
  s.u[2] = w;    // spin about body z (principal: torque-free steady spin)
  s.u[3] = 1.0;  // and translate along body x
  Workspace ws(*m);
  ForwardDynamics(*m, s, Loads(*m), ws);
  const int k = m->FindNode("rim");
  const Vec3 v_W = NodeVelocity(*m, ws, s, k, Frame::kInertial);
  EXPECT_NEAR((v_W - Vec3(1.0, w * 0.5, 0)).norm(), 0.0, 1e-14);
  const Vec3 a_W = NodeAcceleration(*m, ws, s, k, Frame::kInertial);
  EXPECT_NEAR((a_W - Vec3(-w * w * 0.5, 0, 0)).norm(), 0.0, 1e-12);  // centripetal
  // The same in node axes (node x = body x, node y = body z, node z = -body y).
  const Vec3 a_N = NodeAcceleration(*m, ws, s, k, Frame::kNode);
  EXPECT_NEAR((a_N - Vec3(-w * w * 0.5, 0, 0)).norm(), 0.0, 1e-12);
  const Vec3 w_N = NodeAngularVelocity(*m, ws, s, k, Frame::kNode);
  EXPECT_NEAR((w_N - Vec3(0, w, 0)).norm(), 0.0, 1e-14);
  EXPECT_NEAR((NodeAngularVelocity(*m, ws, s, k, Frame::kBody) - Vec3(0, 0, w)).norm(), 0.0, 1e-14);
  EXPECT_NEAR((NodePose(*m, ws, s, k).p - Vec3(0.5, 0, 0)).norm(), 0.0, 1e-15);
}

TEST(Nodes, ForceAtNodeGivesNewtonEuler) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "bus";
  b.mass = 4.0;
  b.com = Vec3(0.1, 0, 0);
  b.inertia = Vec3(2, 3, 4).asDiagonal();
  mb.AddBody(b);
  NodeSpec n;
  n.name = "thruster";
  n.body = "bus";
  n.T_BN.p = Vec3(0.1, 1.0, 0);  // 1 m from the centre of mass along y
  n.T_BN.R = math::RotZ(M_PI / 2);
  mb.AddNode(n);
  auto m = mb.Compile();
  ASSERT_TRUE(m.ok());
  const State s = State::Zero(*m);
  Workspace ws(*m);
  Loads l(*m);
  // Force along node y = body -x: torque about z = r x F = (0,1,0) x (-2,0,0) = (0,0,2).
  l.AddNodeWrench(0, Frame::kNode, Vec3(0, 2, 0), Vec3::Zero());
  ForwardDynamics(*m, s, l, ws);
  // Angular acceleration 2/4 about z; the centre of mass accelerates at F/m.
  EXPECT_NEAR((ws.udot.head<3>() - Vec3(0, 0, 0.5)).norm(), 0.0, 1e-14);
  const Vec3 a_origin = ws.udot.tail<3>();
  const Vec3 a_com = a_origin + Vec3(0, 0, 0.5).cross(b.com);
  EXPECT_NEAR((a_com - Vec3(-0.5, 0, 0)).norm(), 0.0, 1e-14);
  // The same load given in inertial axes.
  Loads li(*m);
  li.AddNodeWrench(0, Frame::kInertial, Vec3(-2, 0, 0), Vec3::Zero());
  Workspace wi(*m);
  ForwardDynamics(*m, s, li, wi);
  EXPECT_LT((wi.udot - ws.udot).norm(), 1e-14);
}

TEST(Nodes, FlexibleNodeFollowsModes) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "panel";
  b.joint.type = "free";
  FlexSpec f;
  f.stiffness = Eigen::MatrixXd::Identity(1, 1) * 4.0;
  f.damping = Eigen::MatrixXd::Zero(1, 1);
  f.participation = Eigen::MatrixXd::Zero(6, 1);
  b.flex = f;
  mb.AddBody(b);
  NodeSpec n;
  n.name = "tip";
  n.body = "panel";
  n.T_BN.p = Vec3(1, 0, 0);
  n.translation_shapes = Eigen::MatrixXd(3, 1);
  n.translation_shapes << 0, 0, 2.0;  // 2 m per unit modal coordinate along z
  n.rotation_shapes = Eigen::MatrixXd(3, 1);
  n.rotation_shapes << 0, -1.5, 0;
  mb.AddNode(n);
  auto m = mb.Compile();
  ASSERT_TRUE(m.ok());
  State s = State::Zero(*m);
  s.q[7] = 0.01;  // eta
  s.u[6] = 0.3;   // eta_dot
  Workspace ws(*m);
  ForwardDynamics(*m, s, Loads(*m), ws);
  const Transform T = NodePose(*m, ws, s, 0);
  EXPECT_NEAR((T.p - Vec3(1, 0, 0.02)).norm(), 0, 1e-15);
  EXPECT_NEAR((T.R - math::RotY(-0.015)).norm(), 0, 1e-15);
  EXPECT_NEAR((NodeVelocity(*m, ws, s, 0, Frame::kBody) - Vec3(0, 0, 0.6)).norm(), 0, 1e-15);
  // Free-free with no coupling: eta_ddot = -K eta / Mee, seen at the tip as 2 * that.
  EXPECT_NEAR(ws.udot[6], -0.04, 1e-15);
  EXPECT_NEAR(NodeAcceleration(*m, ws, s, 0, Frame::kBody).z(), -0.08, 1e-12);
}

}  // namespace
}  // namespace fast::dynamics
