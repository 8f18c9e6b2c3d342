// Bad models are refused with an error naming the body, joint or node.
#include "fast/dynamics/model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fast::dynamics {
namespace {

BodySpec Body(const std::string& name, const std::string& parent = "", const std::string& joint = "free") {
  BodySpec b;
  b.name = name;
  b.parent = parent;
  b.joint.type = joint;
  return b;
}

std::string CompileError(const ModelBuilder& mb) {
  auto r = mb.Compile();
  return r.ok() ? std::string("<compiled>") : r.error().message;
}

TEST(ModelErrors, MassAndInertia) {
  BodySpec b = Body("bus");
  b.mass = -1.0;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)), "body 'bus': mass must be positive and finite (got -1)");
  b = Body("bus");
  b.inertia = Vec3(1.0, -2.0, 1.0).asDiagonal();
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'bus': inertia is not symmetric positive definite");
  b.inertia = Vec3(1.0, 1.0, 3.0).asDiagonal();
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'bus': inertia breaks the triangle inequality (principal moments 1, 1, 3)");
  b.inertia = Mat3::Identity();
  b.inertia(0, 1) = 0.1;  // not symmetric
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'bus': inertia is not symmetric positive definite");
}

TEST(ModelErrors, TreeStructure) {
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("a")).AddBody(Body("b"))),
            "bodies 'a' and 'b' both attach to ground: a model has exactly one root");
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("a")).AddBody(Body("b", "c", "pin"))),
            "body 'b': parent 'c' is not a body of the model");
  EXPECT_EQ(
      CompileError(
          ModelBuilder().AddBody(Body("root")).AddBody(Body("a", "b", "pin")).AddBody(Body("b", "a", "pin"))),
      "bodies form a cycle: a -> b -> a");
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("a", "a", "pin"))), "bodies form a cycle: a -> a");
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("a")).AddBody(Body("a", "a", "pin"))),
            "body 'a' is defined twice");
  EXPECT_EQ(CompileError(ModelBuilder()), "model has no bodies");
}

TEST(ModelErrors, UnknownJointType) {
  EXPECT_EQ(
      CompileError(ModelBuilder().AddBody(Body("a", "", "hinge"))),
      "joint of body 'a': unknown joint type 'hinge' (expected pin, slider, planar, gimbal, translation, "
      "spherical, ball or free)");
}

TEST(ModelErrors, FlexibleMatrices) {
  BodySpec b = Body("array");
  FlexSpec f;
  f.stiffness = Eigen::MatrixXd::Identity(2, 3);
  f.damping = Eigen::MatrixXd::Zero(2, 2);
  f.participation = Eigen::MatrixXd::Zero(6, 2);
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)), "body 'array': stiffness matrix is 2x3, expected 2x2");
  f.stiffness = Eigen::MatrixXd::Identity(2, 2);
  f.stiffness(0, 1) = 0.5;
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'array': stiffness matrix is not symmetric positive semidefinite");
  f.stiffness = Vec3(1.0, -1.0, 0).head<2>().asDiagonal();
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'array': stiffness matrix is not symmetric positive semidefinite");
  f.stiffness = Eigen::MatrixXd::Identity(2, 2);
  f.participation = Eigen::MatrixXd::Zero(3, 2);
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'array': participation matrix is 3x2, expected 6x2");
  f.participation = Eigen::MatrixXd::Zero(6, 2);
  f.participation(3, 0) = 5.0;  // more coupled mass than the body has
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)),
            "body 'array': participation matrix is too large for the mass: [inertia, participation; "
            "participation^T, modal mass] is not positive definite");
  f.participation(3, 0) = 0.1;
  b.flex = f;
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(b)), "<compiled>");
}

TEST(ModelErrors, Nodes) {
  NodeSpec n;
  n.name = "star_tracker";
  n.body = "bus2";
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("bus")).AddNode(n)),
            "node 'star_tracker': body 'bus2' is not a body of the model");
  n.body = "bus";
  n.translation_shapes = Eigen::MatrixXd::Ones(3, 1);
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("bus")).AddNode(n)),
            "node 'star_tracker': mode shapes given but body 'bus' is rigid");
  BodySpec arm = Body("arm", "bus", "pin");
  arm.joint.parent_node = "nowhere";
  EXPECT_EQ(CompileError(ModelBuilder().AddBody(Body("bus")).AddBody(arm)),
            "joint of body 'arm': node 'nowhere' is not a node of parent 'bus'");
}

// Error::key names the rejected spec by the order it was added, and its member: the data a caller
// maps onto its own input (a vehicle file's entries), the message unchanged.
std::string CompileKey(const ModelBuilder& mb) {
  auto r = mb.Compile();
  return r.ok() ? std::string("<compiled>") : r.error().key;
}

TEST(ModelErrors, KeyNamesTheSpecAndMember) {
  BodySpec bus = Body("bus");
  BodySpec bad = Body("arm", "bus", "pin");
  bad.mass = -1.0;
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(bad)), "bodies[1].mass");
  bad = Body("arm", "bus", "pin");
  bad.com = Vec3(0, std::nan(""), 0);
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(bad)), "bodies[1].com");
  bad = Body("arm", "bus", "pin");
  bad.inertia = Vec3(1.0, 1.0, 3.0).asDiagonal();
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(bad)), "bodies[1].inertia");
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(Body("a", "", "hinge"))), "bodies[0].joint.type");
  bad = Body("arm", "bus", "pin");
  bad.joint.T_BM.R = 2 * Mat3::Identity();
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(bad)), "bodies[1].joint");

  // Tree structure: the second root; the parent that is not a body; a cycle at its first body.
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(Body("a")).AddBody(Body("b"))), "bodies[1]");
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(Body("a")).AddBody(Body("b", "c", "pin"))), "bodies[1].parent");
  auto cycle =
      ModelBuilder().AddBody(Body("root")).AddBody(Body("a", "b", "pin")).AddBody(Body("b", "a", "pin"));
  auto r = cycle.Compile();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "bodies[1].parent");
  EXPECT_EQ(r.error().message, "bodies form a cycle: a -> b -> a");
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(Body("a")).AddBody(Body("a", "a", "pin"))), "bodies[1].name");
  EXPECT_EQ(CompileKey(ModelBuilder()), "bodies");

  // Flexible data: the matrix at fault.
  BodySpec array = Body("array", "bus", "pin");
  FlexSpec f;
  f.stiffness = Eigen::MatrixXd::Identity(2, 2);
  f.damping = Eigen::MatrixXd::Zero(2, 3);
  f.participation = Eigen::MatrixXd::Zero(6, 2);
  array.flex = f;
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(array)), "bodies[1].flex.damping");
  f.damping = Eigen::MatrixXd::Zero(2, 2);
  f.participation(3, 0) = 5.0;
  array.flex = f;
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(array).AddBody(Body("bus"))), "bodies[0].flex.participation");
  f.participation(3, 0) = 0.1;
  array.flex = f;

  // Nodes and the joints that name them.
  NodeSpec n;
  n.name = "star_tracker";
  n.body = "bus2";
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddNode(NodeSpec{"x", "bus", {}, {}, {}}).AddNode(n)),
            "nodes[1].body");
  n.body = "array";
  n.translation_shapes = Eigen::MatrixXd::Ones(3, 3);
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddBody(array).AddNode(n)), "nodes[0]");
  n.body = "bus";
  n.translation_shapes.resize(0, 0);
  n.rotation_shapes = Eigen::MatrixXd::Ones(3, 1);
  EXPECT_EQ(CompileKey(ModelBuilder().AddBody(bus).AddNode(n)), "nodes[0].rotation_shapes");
  BodySpec arm = Body("arm", "bus", "pin");
  arm.joint.parent_node = "nowhere";
  r = ModelBuilder().AddBody(arm).AddBody(bus).Compile();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().key, "bodies[0].joint.parent_node");
  EXPECT_EQ(r.error().message, "joint of body 'arm': node 'nowhere' is not a node of parent 'bus'");
}

TEST(Model, LayoutAndTopologicalOrder) {
  // Declared child first: compiled order puts the parent first.
  auto m = ModelBuilder()
               .AddBody(Body("wheel", "bus", "pin"))
               .AddBody(Body("bus", "ground", "free"))
               .AddBody(Body("mirror", "bus", "gimbal"))
               .Compile();
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->body(0).name, "bus");
  EXPECT_EQ(m->body(1).name, "wheel");
  EXPECT_EQ(m->nq(), 7 + 1 + 2);
  EXPECT_EQ(m->nu(), 6 + 1 + 2);
  EXPECT_EQ(m->body(2).q_index, 8);
  EXPECT_EQ(m->FindNode("wheel.inboard"), 0);
  EXPECT_EQ(m->ZeroQ()[0], 1.0);
}

}  // namespace
}  // namespace fast::dynamics
