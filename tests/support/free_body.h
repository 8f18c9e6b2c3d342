// Test support (tests/support, never installed): small models for the device and spacecraft tests.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fast/dynamics/multibody.h"
#include "fast/math/rotation.h"

namespace fast::devices::testing {

struct TestNode {
  const char* name;
  dynamics::Transform T_BN;
};

// One free body "bus" (mass kg, principal inertia about its centre of mass at the body origin)
// carrying the given nodes.
inline dynamics::Model FreeBody(double mass, const dynamics::Vec3& inertia,
                                const std::vector<TestNode>& nodes,
                                dynamics::Environment env = dynamics::Environment::None()) {
  dynamics::ModelBuilder mb;
  dynamics::BodySpec b;
  b.name = "bus";
  b.mass = mass;
  b.inertia = inertia.asDiagonal();
  b.joint.type = "free";
  mb.AddBody(b);
  for (const TestNode& n : nodes) {
    dynamics::NodeSpec s;
    s.name = n.name;
    s.body = "bus";
    s.T_BN = n.T_BN;
    mb.AddNode(s);
  }
  mb.SetEnvironment(env);
  auto r = mb.Compile();
  FAST_CHECK(r.ok(), "test model must compile");
  return std::move(r).value();
}

}  // namespace fast::devices::testing
