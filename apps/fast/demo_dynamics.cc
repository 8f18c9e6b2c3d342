#include "demo_dynamics.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "fast/integrate/multibody_system.h"
#include "fast/math/rotation.h"

namespace fast::apps {
namespace {

using dynamics::BodySpec;
using dynamics::FlexSpec;
using dynamics::ModelBuilder;
using dynamics::NodeSpec;
using math::Vec3;

// Solar array: 30 kg, 2 modes (out-of-plane bending 0.6 Hz, torsion 1.1 Hz), 0.5% damping.
BodySpec Array(const std::string& name, double side) {
  BodySpec b;
  b.name = name;
  b.parent = "bus";
  b.mass = 30.0;
  b.com = Vec3(0, side * 3.0, 0);
  b.inertia = Vec3(90.0, 10.0, 99.0).asDiagonal();
  b.joint.type = "pin";  // the array drive, about the array's long axis
  b.joint.T_PF.p = Vec3(0, side * 1.2, 0);
  b.joint.T_PF.R = math::RotX(-side * M_PI / 2);  // F.z along +-y of the bus
  b.joint.T_BM.R = math::RotX(-side * M_PI / 2);
  FlexSpec f;
  const double w1 = 2 * M_PI * 0.6, w2 = 2 * M_PI * 1.1, z = 0.005;
  f.modal_mass = Eigen::Matrix2d::Identity();
  f.stiffness = Eigen::Vector2d(w1 * w1, w2 * w2).asDiagonal();
  f.damping = Eigen::Vector2d(2 * z * w1, 2 * z * w2).asDiagonal();
  // Mass-normalised modes: bending moves mass along z (linear) and about x (angular); torsion about y.
  f.participation = Eigen::MatrixXd::Zero(6, 2);
  f.participation(5, 0) = 3.0;          // linear momentum along z per unit bending rate, kg^0.5
  f.participation(0, 0) = side * 11.0;  // angular momentum about x, kg^0.5 m
  f.participation(1, 1) = 1.5;          // torsion: angular momentum about y
  b.flex = f;
  return b;
}

ModelBuilder DemoSpacecraft() {
  ModelBuilder mb;
  BodySpec bus;
  bus.name = "bus";
  bus.mass = 500.0;
  bus.inertia = Vec3(400.0, 420.0, 380.0).asDiagonal();
  bus.joint.type = "free";
  mb.AddBody(bus);
  mb.AddBody(Array("array_left", 1.0));
  mb.AddBody(Array("array_right", -1.0));
  for (const char* a : {"array_left", "array_right"}) {
    NodeSpec tip;
    tip.name = std::string(a) + ".tip";
    tip.body = a;
    const double side = a[6] == 'l' ? 1.0 : -1.0;
    tip.T_BN.p = Vec3(0, side * 6.0, 0);
    tip.translation_shapes = Eigen::MatrixXd(3, 2);
    tip.translation_shapes << 0, 0.3, 0, 0, 0.55, 0;  // bending lifts the tip along z
    tip.rotation_shapes = Eigen::MatrixXd(3, 2);
    tip.rotation_shapes << side * 0.12, 0, 0, 0.4, 0, 0;
    mb.AddNode(tip);
  }
  auto body = [&](const char* name, const char* parent, const char* joint, double mass, const Vec3& at) {
    BodySpec b;
    b.name = name;
    b.parent = parent;
    b.mass = mass;
    b.com = Vec3(0, 0, 0.1);
    b.inertia = Vec3(0.2, 0.25, 0.3).asDiagonal() * mass;
    b.joint.type = joint;
    b.joint.T_PF.p = at;
    mb.AddBody(b);
  };
  body("antenna", "bus", "gimbal", 12.0, Vec3(0, 0, 1.1));     // two-axis pointing
  body("arm_shoulder", "bus", "pin", 8.0, Vec3(1.0, 0, 0.5));  // robotic arm
  body("arm_elbow", "arm_shoulder", "pin", 6.0, Vec3(0, 0, 0.8));
  body("arm_wrist", "arm_elbow", "ball", 2.0, Vec3(0, 0, 0.7));
  body("boom", "bus", "slider", 4.0, Vec3(-1.0, 0, 0));              // deployable boom
  body("slosh", "bus", "spherical", 25.0, Vec3(0, 0, -0.3));         // propellant pendulum
  body("proof_mass", "bus", "translation", 0.5, Vec3(0.2, 0.2, 0));  // drag-free test mass
  body("turntable", "bus", "planar", 3.0, Vec3(0, 0.5, -0.9));       // instrument stage
  body("probe", "boom", "free", 1.0, Vec3(0, 0, 0.5));               // tethered-free subsatellite
  return mb;
}

struct DemoOptions {
  double duration = 60.0;
  int step_us = 1000;
};

int RunDemo(const DemoOptions& opt) {
  auto compiled = DemoSpacecraft().Compile();
  if (!compiled.ok()) {
    std::fprintf(stderr, "fast demo: %s\n", compiled.error().message.c_str());
    return 1;
  }
  const dynamics::Model& m = *compiled;
  std::printf("FAST dynamics demo: a spacecraft of %d bodies (every joint type, 2 flexible arrays),\n",
              m.num_bodies());
  std::printf("%d coordinates, %d speeds; torque-free, %.0f s at %d us steps.\n\n", m.nq(), m.nu(),
              opt.duration, opt.step_us);
  for (const auto& b : m.bodies()) {
    std::printf("  %-13s %-11s parent %-12s %5.1f kg%s\n", b.name.c_str(), dynamics::JointTypeName(b.joint),
                b.parent < 0 ? "ground" : m.body(b.parent).name.c_str(), b.mass,
                b.n_modes ? fmt::format(", {} modes", b.n_modes).c_str() : "");
  }
  dynamics::State s0 = dynamics::State::Zero(m);
  s0.u.head<3>() = Vec3(0.02, -0.01, 0.03);                             // bus tumbling slowly
  for (int i = 6; i < m.nu(); ++i) s0.u[i] = 0.05 * std::sin(1.7 * i);  // every joint moving
  std::printf("\n%-8s %14s %14s %16s %14s %12s\n", "method", "energy drift", "momentum drift",
              "tip deflection", "bus rate", "us/step");
  for (const char* method : {"euler", "rk4", "cvode"}) {
    integrate::IntegratorOptions o;
    o.method = method;
    o.rtol = 1e-10;
    o.atol = 1e-12;
    auto integ = integrate::MakeIntegrator(o);
    integrate::MultibodySystem sys(m);
    sys.SetState(s0);
    const auto& ws = sys.workspace();
    const double E0 =
        dynamics::KineticEnergy(m, sys.state(), ws) + dynamics::PotentialEnergy(m, sys.state(), ws);
    const dynamics::Vec6 h0 = dynamics::Momentum(m, sys.state(), ws);
    const int tip = m.FindNode("array_left.tip");
    const double tip0 = 0.0;  // the tip node sits at z = 0 of the undeformed array
    double max_tip = 0;
    const auto dt = core::SimTime::Microseconds(opt.step_us);
    const long steps = std::lround(opt.duration * 1e6 / opt.step_us);
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < steps; ++k) {
      if (auto st = sys.Advance(**integ, dt); !st.ok()) {
        std::fprintf(stderr, "fast demo: %s\n", st.message().c_str());
        return 1;
      }
      // Deflection of the tip in the array's own frame.
      const auto& bw = ws.body[m.FindBody("array_left")];
      const Vec3 p_B = bw.T_WB.Inverse().Apply(dynamics::NodePose(m, ws, sys.state(), tip).p);
      max_tip = std::max(max_tip, std::abs(p_B.z() - tip0));
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double E =
        dynamics::KineticEnergy(m, sys.state(), ws) + dynamics::PotentialEnergy(m, sys.state(), ws);
    const dynamics::Vec6 h = dynamics::Momentum(m, sys.state(), ws);
    std::printf("%-8s %14.3e %14.3e %13.3f mm %10.4f r/s %12.2f\n", method, (E - E0) / E0,
                (h - h0).norm() / h0.norm(), max_tip * 1e3, sys.state().u.head<3>().norm(),
                wall * 1e6 / static_cast<double>(steps));
  }
  std::printf(
      "\n(energy includes modal strain energy; the arrays are 0.5%% damped, so energy falls slowly\n"
      " while momentum, which no internal force changes, is conserved to the integrator's accuracy)\n");
  return 0;
}

}  // namespace

void AddDemoCommand(CLI::App& app) {
  auto opt = std::make_shared<DemoOptions>();
  CLI::App* demo =
      app.add_subcommand("demo", "Dynamics demo: a spacecraft with every joint type and flexible arrays");
  demo->add_option("--duration", opt->duration, "Simulated seconds")->check(CLI::PositiveNumber);
  demo->add_option("--step-us", opt->step_us, "Step in microseconds")->check(CLI::Range(1, 100000));
  demo->callback([opt] { std::exit(RunDemo(*opt)); });
}

}  // namespace fast::apps
