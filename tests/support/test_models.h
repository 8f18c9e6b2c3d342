// Test support (tests/support, never installed; target FAST::dynamics_testing): models for the tests
// and benchmarks, random trees of every joint type, chains and simple bodies.
#pragma once

#include <cstdint>
#include <random>

#include "fast/dynamics/multibody.h"

namespace fast::dynamics::testing {

struct RandomTreeOptions {
  int bodies = 10;
  bool free_root = true;        // root joint free (else random type)
  bool flexible = true;         // some bodies flexible, children hung on flexible nodes
  bool all_joint_types = true;  // bodies 1..8 take each joint type in turn, then random
  int prescribed_body = -1;     // this body's joint is prescribed
};

// A random tree; valid by construction. Deterministic for a seed.
ModelBuilder RandomTree(std::uint32_t seed, const RandomTreeOptions& o);
// A random state (unit quaternions) and random loads on every node and coordinate.
State RandomState(const Model& m, std::mt19937& rng, double speed = 1.0);
Loads RandomLoads(const Model& m, std::mt19937& rng);
// Random mass properties satisfying the triangle inequality.
void RandomMass(std::mt19937& rng, BodySpec& b);
Transform RandomPose(std::mt19937& rng, double offset = 0.5);

// A chain of `links` pin links (1 m, 1 kg rods) hung from a root joint of the given type.
ModelBuilder Chain(JointType root, int links);

}  // namespace fast::dynamics::testing
