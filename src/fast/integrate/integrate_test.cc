// Analytic solutions, conservation laws and convergence orders of the integrated dynamics.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fast/integrate/multibody_system.h"
#include "fast/math/rotation.h"
#include "test_models.h"

namespace fast::integrate {
namespace {

using core::SimTime;
using dynamics::BodySpec;
using dynamics::Environment;
using dynamics::FlexSpec;
using dynamics::Model;
using dynamics::ModelBuilder;
using dynamics::State;
using math::Vec3;

std::unique_ptr<Integrator> Make(const std::string& method, double rtol = 1e-10, double atol = 1e-12,
                                 const std::string& lmm = "adams") {
  IntegratorOptions o;
  o.method = method;
  o.rtol = rtol;
  o.atol = atol;
  o.cvode_method = lmm;
  auto r = MakeIntegrator(o);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return std::move(r).value();
}

Model Compile(const ModelBuilder& mb) {
  auto r = mb.Compile();
  EXPECT_TRUE(r.ok()) << r.error().message;
  return std::move(r).value();
}

// Time of the k-th upward zero crossing of a sampled signal, linearly interpolated.
std::vector<double> UpCrossings(const std::vector<double>& t, const std::vector<double>& x) {
  std::vector<double> out;
  for (size_t i = 1; i < x.size(); ++i) {
    if (x[i - 1] < 0 && x[i] >= 0)
      out.push_back(t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]));
  }
  return out;
}

TEST(Analytic, SmallAnglePendulumPeriod) {
  // Pin about the inertial z axis, gravity along -y, centre of mass 0.8 m below the pivot.
  const double m = 2.0, l = 0.8, ic = 0.01, g = 9.81;
  ModelBuilder mb;
  BodySpec b;
  b.name = "bob";
  b.mass = m;
  b.com = Vec3(0, -l, 0);
  b.inertia = Vec3(ic, ic, ic).asDiagonal();
  b.joint.type = "pin";
  mb.AddBody(b).SetEnvironment(Environment::Uniform(Vec3(0, -g, 0)));
  const Model model = Compile(mb);
  MultibodySystem sys(model);
  State s = State::Zero(model);
  const double amp = 1e-3;
  s.u[0] = amp * std::sqrt(m * g * l / (ic + m * l * l));  // start at the bottom, moving
  sys.SetState(s);
  auto rk4 = Make("rk4");
  std::vector<double> t, x;
  for (int i = 0; i < 10000; ++i) {
    ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
    t.push_back(sys.time().seconds());
    x.push_back(sys.state().q[0]);
  }
  const auto c = UpCrossings(t, x);
  ASSERT_GE(c.size(), 4u);
  const double period = (c.back() - c.front()) / static_cast<double>(c.size() - 1);
  const double expected = 2 * std::numbers::pi * std::sqrt((ic + m * l * l) / (m * g * l));
  EXPECT_NEAR(period / expected, 1.0, 1e-6);  // finite amplitude correction is 6e-8
}

TEST(Analytic, TorqueFreeAxisymmetricPrecession) {
  const double I1 = 3.0, I3 = 5.0, w1 = 0.4, w3 = 3.0;
  ModelBuilder mb;
  BodySpec b;
  b.name = "spinner";
  b.mass = 10.0;
  b.inertia = Vec3(I1, I1, I3).asDiagonal();
  mb.AddBody(b);
  const Model model = Compile(mb);
  for (const char* method : {"rk4", "cvode"}) {
    MultibodySystem sys(model);
    State s = State::Zero(model);
    s.u.head<3>() = Vec3(w1, 0, w3);
    sys.SetState(s);
    auto integ = Make(method, 1e-12, 1e-14);
    for (int i = 0; i < 10000; ++i) ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok());
    // Body-frame angular velocity precesses about the symmetry axis at (I3 - I1)/I1 * w3.
    const double wp = (I3 - I1) / I1 * w3, t = sys.time().seconds();
    const Vec3 w = sys.state().u.head<3>();
    EXPECT_NEAR(w.x(), w1 * std::cos(wp * t), 1e-9) << method;
    EXPECT_NEAR(w.y(), w1 * std::sin(wp * t), 1e-9) << method;
    EXPECT_NEAR(w.z(), w3, 1e-12) << method;
  }
}

TEST(Analytic, FreeFall) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "ball";
  b.joint.type = "free";
  mb.AddBody(b).SetEnvironment(Environment::Uniform(Vec3(0, 0, -9.80665)));
  const Model model = Compile(mb);
  MultibodySystem sys(model);
  State s = State::Zero(model);
  s.q.tail<3>() = Vec3(0, 0, 100);
  s.u.tail<3>() = Vec3(1, 0, 5);
  sys.SetState(s);
  auto rk4 = Make("rk4");
  for (int i = 0; i < 3000; ++i) ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
  const double t = 3.0;
  const Vec3 p = sys.state().q.tail<3>();
  EXPECT_NEAR(p.x(), t, 1e-11);
  EXPECT_NEAR(p.z(), 100 + 5 * t - 0.5 * 9.80665 * t * t, 1e-10);
}

// A spring on a joint coordinate, applied through the continuous-model load path.
class JointSpring final : public ContinuousModel {
 public:
  JointSpring(int u_index, double k) : u_(u_index), k_(k) {}
  std::string name() const override { return "spring"; }
  int num_states() const override { return 0; }
  void InitialState(std::span<double>) const override {}
  void AddLoads(const ModelContext& ctx, dynamics::Loads& loads) const override {
    loads.tau[u_] -= k_ * ctx.state.q[u_];
  }
  void Derivatives(const ModelContext&, std::span<double>) const override {}

 private:
  int u_;
  double k_;
};

TEST(Analytic, SliderSpringFrequency) {
  const double m = 3.0, k = 120.0;
  ModelBuilder mb;
  BodySpec b;
  b.name = "cart";
  b.mass = m;
  b.joint.type = "slider";
  mb.AddBody(b);
  const Model model = Compile(mb);
  MultibodySystem sys(model);
  sys.AddContinuousModel(std::make_shared<JointSpring>(0, k));
  State s = State::Zero(model);
  s.u[0] = 0.1;
  sys.SetState(s);
  auto rk4 = Make("rk4");
  std::vector<double> t, x;
  for (int i = 0; i < 5000; ++i) {
    ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
    t.push_back(sys.time().seconds());
    x.push_back(sys.state().q[0]);
  }
  const auto c = UpCrossings(t, x);
  const double period = (c.back() - c.front()) / static_cast<double>(c.size() - 1);
  EXPECT_NEAR(period / (2 * std::numbers::pi * std::sqrt(m / k)), 1.0, 1e-7);
}

// One mode of natural frequency wn and damping ratio zeta on a body held fixed (prescribed) or free.
Model FlexBody(bool fixed, double wn, double zeta, double coupling) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "panel";
  b.mass = 5.0;
  b.inertia = Vec3(1, 2, 2.5).asDiagonal();
  b.joint.type = fixed ? "slider" : "free";
  b.joint.prescribed = fixed;
  FlexSpec f;
  f.modal_mass = Eigen::MatrixXd::Identity(1, 1);
  f.stiffness = Eigen::MatrixXd::Constant(1, 1, wn * wn);
  f.damping = Eigen::MatrixXd::Constant(1, 1, 2 * zeta * wn);
  f.participation = Eigen::MatrixXd::Zero(6, 1);
  f.participation(4, 0) = coupling;        // linear momentum along y
  f.participation(2, 0) = 0.5 * coupling;  // angular momentum about z
  b.flex = f;
  mb.AddBody(b);
  return Compile(mb);
}

TEST(Analytic, FlexibleModeRingsAtItsFrequencyAndDecaysAtItsDamping) {
  const double wn = 2 * std::numbers::pi * 1.5, zeta = 0.02;
  const Model model = FlexBody(true, wn, zeta, 1.0);
  MultibodySystem sys(model);
  State s = State::Zero(model);
  const int eta = model.body(0).q_modes;
  s.q[eta] = 0.01;
  sys.SetState(s);
  auto rk4 = Make("rk4");
  std::vector<double> t, x, peaks_t, peaks;
  for (int i = 0; i < 8000; ++i) {
    ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
    t.push_back(sys.time().seconds());
    x.push_back(sys.state().q[eta]);
  }
  for (size_t i = 1; i + 1 < x.size(); ++i) {
    if (x[i] > x[i - 1] && x[i] >= x[i + 1]) {
      peaks.push_back(x[i]);
      peaks_t.push_back(t[i]);
    }
  }
  const auto c = UpCrossings(t, x);
  const double wd = 2 * std::numbers::pi * static_cast<double>(c.size() - 1) / (c.back() - c.front());
  EXPECT_NEAR(wd / (wn * std::sqrt(1 - zeta * zeta)), 1.0, 1e-6);
  // Decay: peaks fall as exp(-zeta wn t).
  const double rate = std::log(peaks.front() / peaks.back()) / (peaks_t.back() - peaks_t.front());
  EXPECT_NEAR(rate / (zeta * wn), 1.0, 2e-3);  // peaks sampled at 1 ms
}

TEST(Analytic, FreeFreeModeIsStiffenedByRigidCoupling) {
  // A free body: the mode's effective mass is Mee - L^T I^-1 L, so it rings faster than wn.
  const double wn = 3.0, cpl = 1.2;
  const Model model = FlexBody(false, wn, 0.0, cpl);
  const auto& b = model.body(0);
  const double meff = (b.Mee - b.L.transpose() * b.I_B.inverse() * b.L)(0, 0);
  MultibodySystem sys(model);
  State s = State::Zero(model);
  s.u[b.u_modes] = 0.01;
  sys.SetState(s);
  auto cv = Make("cvode", 1e-11, 1e-13);
  std::vector<double> t, x;
  for (int i = 0; i < 20000; ++i) {
    ASSERT_TRUE(sys.Advance(*cv, core::kTick).ok());
    t.push_back(sys.time().seconds());
    x.push_back(sys.state().q[b.q_modes]);
  }
  const auto c = UpCrossings(t, x);
  const double w = 2 * std::numbers::pi * static_cast<double>(c.size() - 1) / (c.back() - c.front());
  EXPECT_NEAR(w / std::sqrt(wn * wn / meff), 1.0, 1e-6);
  EXPECT_GT(w, wn * 1.05);
}

TEST(Analytic, CircularOrbitPeriod) {
  const double mu = 3.986004418e14, r = 7.0e6;
  ModelBuilder mb;
  BodySpec b;
  b.name = "sat";
  b.mass = 100;
  b.inertia = Vec3(10, 12, 14).asDiagonal();
  mb.AddBody(b).SetEnvironment(Environment::CentralBody(mu));
  const Model model = Compile(mb);
  MultibodySystem sys(model);
  State s = State::Zero(model);
  s.q.tail<3>() = Vec3(r, 0, 0);
  s.u.tail<3>() = Vec3(0, std::sqrt(mu / r), 0);
  sys.SetState(s);
  const double T = 2 * std::numbers::pi * std::sqrt(r * r * r / mu);
  auto rk4 = Make("rk4");
  const SimTime step = SimTime::FromSeconds(T / 5000);
  for (int i = 0; i < 5000; ++i) ASSERT_TRUE(sys.Advance(*rk4, step).ok());
  const double th = std::sqrt(mu / (r * r * r)) * sys.time().seconds();  // elapsed time in whole ns
  EXPECT_LT((sys.state().q.tail<3>() - r * Vec3(std::cos(th), std::sin(th), 0)).norm(), 1e-3);  // 1 mm
}

}  // namespace
}  // namespace fast::integrate

namespace fast::integrate {
namespace {

// A force whose command the caller changes between steps, as a wheel's torque command.
class CommandedForce final : public ContinuousModel {
 public:
  explicit CommandedForce(std::shared_ptr<double> command) : command_(std::move(command)) {}
  std::string name() const override { return "commanded"; }
  int num_states() const override { return 0; }
  void InitialState(std::span<double>) const override {}
  void AddLoads(const ModelContext&, dynamics::Loads& loads) const override { loads.tau[0] += *command_; }
  void Derivatives(const ModelContext&, std::span<double>) const override {}

 private:
  std::shared_ptr<double> command_;
};

TEST(MultibodySystem, ModelCommandChangeRecomputesTheDerivativeAndRestartsCvode) {
  ModelBuilder mb;
  BodySpec b;
  b.name = "cart";
  b.joint.type = "slider";
  mb.AddBody(b);
  const Model model = Compile(mb);
  auto cmd = std::make_shared<double>(0.0);
  MultibodySystem sys(model);
  sys.AddContinuousModel(std::make_shared<CommandedForce>(cmd));
  auto rk4 = Make("rk4");
  ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
  *cmd = 2.0;
  sys.NotifyInputsChanged();
  EXPECT_DOUBLE_EQ(sys.workspace().udot[0], 2.0);  // accelerations at the current state, new command
  ASSERT_TRUE(sys.Advance(*rk4, core::kTick).ok());
  // Constant force over the second step from rest-after-zero-force: x = 1/2 a t^2 exactly.
  EXPECT_NEAR(sys.state().q[0], 0.5 * 2.0 * 1e-6, 1e-18);
  EXPECT_NEAR(sys.state().u[0], 2.0 * 1e-3, 1e-16);
  auto cv = Make("cvode", 1e-10, 1e-14);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(sys.Advance(*cv, core::kTick).ok());
  EXPECT_EQ(cv->stats().reinits, 1);
  *cmd = -1.0;
  sys.NotifyInputsChanged();
  ASSERT_TRUE(sys.Advance(*cv, core::kTick).ok());
  EXPECT_EQ(cv->stats().reinits, 2);
}

}  // namespace
}  // namespace fast::integrate
