// FAST's forward dynamics against Simbody 3.7 on random trees of pin, slider, ball and free joints
// with random mass properties, joint frames, states, generalised forces and node wrenches.
//
// Error measures (per case, infinity norms):
//   udot:  max_k |udot_FAST[k] - udot_Simbody[k]| / max_k |udot_Simbody[k]|, both in FAST's convention
//          (and again in Simbody's), must be <= 1e-9.
//   body:  max over bodies and the 6 components of |A_FAST - A_Simbody| / max |A_Simbody|, where A is
//          each body's [angular acceleration; classical acceleration of the body origin] in ground,
//          must be <= 1e-9.
//   kinematics (sanity of the mirror): poses and ground velocities agree to 1e-12 relative.
// Every case also asserts it is not trivial (max |udot| > 1e-3); a 1e-6 change of one torque is shown
// to fail the 1e-9 bound by 10x, and the case mix is asserted (every joint type, branching, joints on nodes).
// OneRk4StepAgrees compares one 1 ms RK4 step of both engines (q and u, 1e-10 relative).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fast/core/time.h"
#include "fast/dynamics/model.h"
#include "fast/dynamics/multibody.h"
#include "fast/integrate/integrator.h"
#include "fast/integrate/multibody_system.h"
#include "fast/math/rotation.h"
#include "tests/simbody/simbody_mirror.h"

namespace fast::simbody_mirror {
namespace {

using dynamics::Frame;
using dynamics::Model;
using math::Mat3;
using math::Transform;
using math::Vec3;
using math::Vec6;

constexpr double kTol = 1e-9;
constexpr double kKinTol = 1e-12;

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double Uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen_); }
  int Int(int a, int b) { return std::uniform_int_distribution<int>(a, b)(gen_); }
  Vec3 Vec(double s) { return {Uniform(-s, s), Uniform(-s, s), Uniform(-s, s)}; }
  math::Vec4 Quat() {
    std::normal_distribution<double> n;
    math::Vec4 q(n(gen_), n(gen_), n(gen_), n(gen_));
    return q / q.norm();
  }
  Mat3 Rotation() { return math::QuatToRot(Quat()); }
  Transform Pose(double s) { return {Rotation(), Vec(s)}; }
  std::mt19937_64& gen() { return gen_; }

 private:
  std::mt19937_64 gen_;
};

struct CaseOptions {
  int n_bodies = 1;
  std::string root_joint = "free";  // "" picks at random among pin, slider, ball and free
  bool free_anywhere = false;       // free joints also below the root
  bool gravity = false;
};

struct Case {
  Model model;
  dynamics::State state;
  dynamics::Loads loads;
};

// Physical inertia: from principal second moments s_i > 0 of the mass distribution, so the moments
// s2+s3, s1+s3, s1+s2 satisfy the triangle inequality strictly; random principal axes.
Mat3 RandomInertia(Rng& rng, double mass) {
  const Vec3 s(rng.Uniform(0.05, 0.5) * mass, rng.Uniform(0.05, 0.5) * mass, rng.Uniform(0.05, 0.5) * mass);
  const Vec3 pm(s[1] + s[2], s[0] + s[2], s[0] + s[1]);
  const Mat3 R = rng.Rotation();
  const Mat3 I = R * pm.asDiagonal() * R.transpose();
  return 0.5 * (I + I.transpose());
}

Case MakeCase(std::uint64_t seed, const CaseOptions& opt) {
  Rng rng(seed);
  const int n = opt.n_bodies;
  const char* kTypes[] = {"pin", "slider", "ball", "free"};
  std::vector<dynamics::BodySpec> specs(n);
  std::vector<std::vector<std::string>> user_nodes(n);
  std::vector<dynamics::NodeSpec> nodes;
  for (int k = 0; k < n; ++k) {
    const int nn = rng.Int(0, 2);
    for (int j = 0; j < nn; ++j) {
      dynamics::NodeSpec nd;
      nd.name = "n" + std::to_string(k) + "_" + std::to_string(j);
      nd.body = "b" + std::to_string(k);
      nd.T_BN = rng.Pose(1.0);
      user_nodes[k].push_back(nd.name);
      nodes.push_back(nd);
    }
  }
  for (int k = 0; k < n; ++k) {
    dynamics::BodySpec& b = specs[k];
    b.name = "b" + std::to_string(k);
    b.mass = rng.Uniform(0.5, 5.0);
    b.com = rng.Vec(0.5);
    b.inertia = RandomInertia(rng, b.mass);
    if (k == 0) {
      b.parent = "ground";
      b.joint.type = opt.root_joint.empty() ? kTypes[rng.Int(0, 3)] : opt.root_joint;
      b.joint.T_PF = rng.Pose(1.0);
    } else {
      const int p = rng.Int(0, k - 1);  // any earlier body: a tree, not only a chain
      b.parent = "b" + std::to_string(p);
      b.joint.type = kTypes[rng.Int(0, opt.free_anywhere ? 3 : 2)];
      if (!user_nodes[p].empty() && rng.Uniform(0, 1) < 0.3) {
        b.joint.parent_node = user_nodes[p][rng.Int(0, static_cast<int>(user_nodes[p].size()) - 1)];
      } else {
        b.joint.T_PF = rng.Pose(1.0);
      }
    }
    b.joint.T_BM = rng.Pose(0.5);
  }
  // Declare bodies in a shuffled order: the builder sorts them topologically.
  std::vector<int> order(n);
  for (int k = 0; k < n; ++k) order[k] = k;
  std::shuffle(order.begin(), order.end(), rng.gen());
  dynamics::ModelBuilder builder;
  for (int k : order) builder.AddBody(specs[k]);
  for (const auto& nd : nodes) builder.AddNode(nd);
  if (opt.gravity) builder.SetEnvironment(dynamics::Environment::Uniform(rng.Vec(10.0)));
  auto compiled = builder.Compile();
  FAST_CHECK(compiled.ok(), compiled.ok() ? "" : compiled.error().message.c_str());
  Case c{std::move(compiled).value(), {}, {}};
  const Model& m = c.model;

  c.state = dynamics::State::Zero(m);
  for (const dynamics::Body& b : m.bodies()) {
    double* q = c.state.q.data() + b.q_index;
    switch (b.joint) {
      case dynamics::JointType::kPin:
        q[0] = rng.Uniform(-M_PI, M_PI);
        break;
      case dynamics::JointType::kSlider:
        q[0] = rng.Uniform(-1, 1);
        break;
      case dynamics::JointType::kBall:
      case dynamics::JointType::kFree: {
        const math::Vec4 quat = rng.Quat();
        for (int k = 0; k < 4; ++k) q[k] = quat[k];
        if (b.joint == dynamics::JointType::kFree) {
          const Vec3 p = rng.Vec(1.0);
          for (int k = 0; k < 3; ++k) q[4 + k] = p[k];
        }
        break;
      }
      default:
        FAST_CHECK(false, "unexpected joint");
    }
  }
  for (int k = 0; k < m.nu(); ++k) c.state.u[k] = rng.Uniform(-2, 2);

  c.loads = dynamics::Loads(m);
  for (int k = 0; k < m.nu(); ++k) c.loads.tau[k] = rng.Uniform(-3, 3);
  for (int k = 0; k < static_cast<int>(m.nodes().size()); ++k) {
    // User nodes and the joints' inboard nodes alike; each frame kind is exercised.
    for (Frame f : {Frame::kNode, Frame::kBody, Frame::kInertial}) {
      if (rng.Uniform(0, 1) < 0.5) c.loads.AddNodeWrench(k, f, rng.Vec(3.0), rng.Vec(3.0));
    }
  }
  return c;
}

struct Errors {
  double udot = 0, udot_simbody_convention = 0, body = 0, kin = 0, udot_scale = 0;
};

double MaxAbs(const Eigen::VectorXd& v) {
  return v.size() ? v.cwiseAbs().maxCoeff() : 0.0;
}

Errors Compare(const Case& c) {
  const Model& m = c.model;
  dynamics::Workspace ws(m);
  dynamics::ForwardDynamics(m, c.state, c.loads, ws);

  Mirror mirror(m);
  mirror.SetState(c.state);
  mirror.SetLoads(c.loads);
  mirror.RealizeAcceleration();

  Errors e;
  Eigen::VectorXd ud_s, ud_fs, ud_sim;
  mirror.UdotInFastConvention(c.state, ud_s);
  e.udot_scale = MaxAbs(ud_s);
  e.udot = MaxAbs(ws.udot - ud_s) / e.udot_scale;
  mirror.UdotSimbody(ud_sim);
  Mirror::FastUdotToSimbody(m, c.state, ws.udot, ud_fs);
  e.udot_simbody_convention = MaxAbs(ud_fs - ud_sim) / MaxAbs(ud_sim);

  double acc_err = 0, acc_scale = 0, kin_err = 0, kin_scale = 1.0;
  for (int i = 0; i < m.num_bodies(); ++i) {
    const dynamics::BodyScratch& w = ws.body[i];
    const Transform X = mirror.BodyPose(i);
    kin_err = std::max(kin_err, (w.T_WB.R - X.R).cwiseAbs().maxCoeff());
    kin_err = std::max(kin_err, (w.T_WB.p - X.p).cwiseAbs().maxCoeff());
    kin_scale = std::max(kin_scale, X.p.cwiseAbs().maxCoeff());
    // Velocity: FAST's is in body axes about the body origin; Simbody's in ground.
    const Vec3 wB = w.V.head<3>(), vB = w.V.tail<3>();
    const Vec6 Vs = mirror.BodyVelocity(i);
    kin_err = std::max(kin_err, (w.T_WB.R * wB - Vs.head<3>()).cwiseAbs().maxCoeff());
    kin_err = std::max(kin_err, (w.T_WB.R * vB - Vs.tail<3>()).cwiseAbs().maxCoeff());
    kin_scale = std::max(kin_scale, Vs.cwiseAbs().maxCoeff());
    // Acceleration: spatial (Featherstone) in body axes -> classical origin acceleration in ground.
    Vec6 A;
    A.head<3>() = w.T_WB.R * w.a.head<3>();
    A.tail<3>() = w.T_WB.R * (w.a.tail<3>() + wB.cross(vB));
    const Vec6 As = mirror.BodyAcceleration(i);
    acc_err = std::max(acc_err, (A - As).cwiseAbs().maxCoeff());
    acc_scale = std::max(acc_scale, As.cwiseAbs().maxCoeff());
  }
  e.body = acc_err / acc_scale;
  e.kin = kin_err / kin_scale;
  return e;
}

void ExpectAgree(const Case& c, const std::string& what, Errors* out = nullptr) {
  const Errors e = Compare(c);
  EXPECT_GT(e.udot_scale, 1e-3) << what << ": accelerations too small to compare";
  EXPECT_LE(e.kin, kKinTol) << what << ": kinematics of the mirror differ";
  EXPECT_LE(e.udot, kTol) << what << ": udot (FAST convention) relative error";
  EXPECT_LE(e.udot_simbody_convention, kTol) << what << ": udot (Simbody convention) relative error";
  EXPECT_LE(e.body, kTol) << what << ": body accelerations in ground, relative error";
  if (out) *out = e;
}

// One body on each joint type: the mirror's conventions, one at a time.
TEST(SimbodyCrosscheck, SingleBodyEachJoint) {
  for (const char* type : {"pin", "slider", "ball", "free"}) {
    for (int seed = 1; seed <= 5; ++seed) {
      for (bool gravity : {false, true}) {
        CaseOptions opt;
        opt.root_joint = type;
        opt.gravity = gravity;
        ExpectAgree(MakeCase(static_cast<std::uint64_t>(seed), opt),
                    std::string(type) + " seed " + std::to_string(seed) + (gravity ? " gravity" : ""));
      }
    }
  }
}

// Two bodies, every parent/child joint pair.
TEST(SimbodyCrosscheck, TwoBodiesEveryJointPair) {
  for (const char* root : {"pin", "slider", "ball", "free"}) {
    for (int seed = 1; seed <= 20; ++seed) {
      CaseOptions opt;
      opt.n_bodies = 2;
      opt.root_joint = root;
      opt.free_anywhere = true;
      ExpectAgree(MakeCase(100u + static_cast<std::uint64_t>(seed), opt),
                  std::string(root) + " root, seed " + std::to_string(seed));
    }
  }
}

// pin, slider, ball, free -> 0..3.
int JointSlot(dynamics::JointType t) {
  switch (t) {
    case dynamics::JointType::kPin:
      return 0;
    case dynamics::JointType::kSlider:
      return 1;
    case dynamics::JointType::kBall:
      return 2;
    default:
      return 3;
  }
}

// 200 random trees of 1..40 bodies (fixed seeds): free root, pin/slider/ball below; half with gravity.
TEST(SimbodyCrosscheck, RandomTrees) {
  Errors worst;
  int joints[4] = {0, 0, 0, 0}, deep_trees = 0, node_joints = 0;
  for (int k = 0; k < 200; ++k) {
    const std::uint64_t seed = 1000u + static_cast<std::uint64_t>(k);
    Rng pick(seed * 7919u);
    CaseOptions opt;
    opt.n_bodies = pick.Int(1, 40);
    opt.root_joint = k % 4 == 0 ? "" : "free";
    opt.gravity = k % 2 == 1;
    const Case c = MakeCase(seed, opt);
    // Coverage of what the cases exercise: joint types, branching, joints on user nodes.
    bool branched = false;
    for (const dynamics::Body& b : c.model.bodies()) {
      ++joints[JointSlot(b.joint)];
      branched = branched || b.children.size() > 1;
      if (b.parent >= 0 && c.model.node(b.parent_node).name.find(".inboard") == std::string::npos)
        ++node_joints;
    }
    deep_trees += branched ? 1 : 0;
    Errors e;
    ExpectAgree(c, "case " + std::to_string(k) + " (" + std::to_string(opt.n_bodies) + " bodies)", &e);
    worst.udot = std::max(worst.udot, e.udot);
    worst.body = std::max(worst.body, e.body);
    worst.kin = std::max(worst.kin, e.kin);
  }
  std::printf("RandomTrees worst relative errors: udot %.3g, body acceleration %.3g, kinematics %.3g\n",
              worst.udot, worst.body, worst.kin);
  std::printf(
      "RandomTrees coverage: pin %d, slider %d, ball %d, free %d joints; %d branched trees; "
      "%d joints on user nodes\n",
      joints[0], joints[1], joints[2], joints[3], deep_trees, node_joints);
  for (int j : joints) EXPECT_GT(j, 50);
  EXPECT_GT(deep_trees, 100);
  EXPECT_GT(node_joints, 100);
}

// Free joints anywhere in the tree (free-floating bodies hanging off others).
TEST(SimbodyCrosscheck, RandomTreesFreeAnywhere) {
  Errors worst;
  for (int k = 0; k < 50; ++k) {
    const std::uint64_t seed = 5000u + static_cast<std::uint64_t>(k);
    Rng pick(seed * 7919u);
    CaseOptions opt;
    opt.n_bodies = pick.Int(2, 40);
    opt.root_joint = "";
    opt.free_anywhere = true;
    opt.gravity = k % 2 == 0;
    Errors e;
    ExpectAgree(MakeCase(seed, opt), "case " + std::to_string(k), &e);
    worst.udot = std::max(worst.udot, e.udot);
    worst.body = std::max(worst.body, e.body);
  }
  std::printf("RandomTreesFreeAnywhere worst relative errors: udot %.3g, body acceleration %.3g\n",
              worst.udot, worst.body);
}

// The comparison is sharp: one generalised force off by 1e-6 of the largest shows.
TEST(SimbodyCrosscheck, DetectsASmallLoadError) {
  CaseOptions opt;
  opt.n_bodies = 12;
  Case c = MakeCase(42, opt);
  dynamics::Workspace ws(c.model);
  dynamics::Loads perturbed = c.loads;
  perturbed.tau[c.model.nu() - 1] += 1e-6 * MaxAbs(c.loads.tau);
  dynamics::ForwardDynamics(c.model, c.state, perturbed, ws);
  Mirror mirror(c.model);
  mirror.SetState(c.state);
  mirror.SetLoads(c.loads);
  mirror.RealizeAcceleration();
  Eigen::VectorXd ud_s;
  mirror.UdotInFastConvention(c.state, ud_s);
  EXPECT_GT(MaxAbs(ws.udot - ud_s) / MaxAbs(ud_s), 10 * kTol);
}

// One RK4 step of 1 ms: FAST's integrate::MultibodySystem + MakeIntegrator("rk4") against classical
// RK4 on Simbody's own equations. Loads are gravity and pin/slider torques only: those stay the same
// over the step in both (Simbody's stored body and ball/free mobility forces would not rotate with
// the body). The engines integrate different speeds (u in M vs in F), so the steps differ by the
// truncation error only (measured 6e-13); relative (infinity norm over q and u) <= 1e-10.
TEST(SimbodyCrosscheck, OneRk4StepAgrees) {
  double worst = 0;
  for (int k = 0; k < 40; ++k) {
    const std::uint64_t seed = 9000u + static_cast<std::uint64_t>(k);
    Rng pick(seed * 7919u);
    CaseOptions opt;
    opt.n_bodies = pick.Int(1, 12);
    opt.root_joint = "";
    opt.free_anywhere = k % 2 == 0;
    opt.gravity = true;
    Case c = MakeCase(seed, opt);
    c.loads.Clear();
    for (const dynamics::Body& b : c.model.bodies()) {
      if (b.joint == dynamics::JointType::kPin || b.joint == dynamics::JointType::kSlider) {
        c.loads.tau[b.u_index] = pick.Uniform(-3, 3);
      }
    }
    integrate::MultibodySystem sys(c.model);
    sys.SetState(c.state);
    sys.SetInputs(c.loads);
    integrate::IntegratorOptions io;
    io.method = "rk4";
    auto integ = integrate::MakeIntegrator(io);
    ASSERT_TRUE(integ.ok());
    ASSERT_TRUE(sys.Advance(**integ, core::SimTime::Milliseconds(1)).ok());

    Mirror mirror(c.model);
    mirror.SetState(c.state);
    mirror.SetLoads(c.loads);
    mirror.Rk4Step(1e-3);
    dynamics::State s = dynamics::State::Zero(c.model);
    mirror.GetState(s);

    const dynamics::State& f = sys.state();
    const double scale = std::max({1.0, MaxAbs(s.q), MaxAbs(s.u)});
    const double err = std::max(MaxAbs(f.q - s.q), MaxAbs(f.u - s.u)) / scale;
    // The step really moved the state (so agreement is not just the initial state twice).
    EXPECT_GT(std::max(MaxAbs(f.q - c.state.q), MaxAbs(f.u - c.state.u)), 1e-4) << "case " << k;
    EXPECT_LE(err, 1e-10) << "case " << k << " (" << opt.n_bodies << " bodies)";
    worst = std::max(worst, err);
  }
  std::printf("OneRk4StepAgrees worst relative difference %.3g\n", worst);
}

}  // namespace
}  // namespace fast::simbody_mirror
