// Tests of the scenario layer: the strict reader's messages, vehicle files (the three shipped ones
// and a test vehicle with every joint and device kind), scenario files, the resolved-YAML round
// trip and a custom device kind.
#include "fast/scenario/scenario.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>

#include "fast/dynamics/multibody.h"
#include "fast/scenario/device_internal.h"
#include "fast/scenario/internal.h"
#include "fast/scenario/vehicle.h"
#include "fast/scenario/vehicle_internal.h"
#include "fast/scenario/wiring.h"
#include "fast/spacecraft/isc_links.h"

namespace fast::scenario {
namespace {

const std::string kRoot = FAST_SOURCE_DIR;
const std::string kData = kRoot + "/src/fast/scenario/testdata";

// The error of a vehicle (file name v.yaml) or a scenario (in testdata, so probe.yaml resolves).
std::string VehicleError(const std::string& text) {
  auto v = ParseVehicle(text, "v.yaml");
  return v.ok() ? "OK" : v.error().message;
}
std::string ScenarioError(const std::string& text) {
  auto v = ParseScenario(text, kData + "/s.yaml");
  return v.ok() ? "OK" : v.error().message;
}
const std::string kS = kData + "/s.yaml";

const std::string kBus = R"(vehicle: v
bodies:
  - name: bus
    mass_kg: 10
    inertia_kg_m2: [1, 1, 1]
)";
const std::string kBusImu = kBus + "nodes:\n  - {name: imu, body: bus}\ndevices:\n";
const std::string kTwo =
    "name: x\nduration_s: 10\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n  - {name: b, vehicle: "
    "probe.yaml}\n";

// ---- The reader ----

TEST(Reader, EditDistanceAndSuggestions) {
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(EditDistance("", "abc"), 3);
  const std::vector<std::string> keys = {"mass_kg", "com_m", "inertia_kg_m2"};
  EXPECT_EQ(Suggest("mass_gk", keys), "mass_kg");  // distance 2
  EXPECT_EQ(Suggest("mass", keys), "mass_kg");     // the unit suffix left out
  EXPECT_EQ(Suggest("colour", keys), "");
}

TEST(Reader, UnknownKeyWithSuggestion) {
  EXPECT_EQ(VehicleError(kBus + "    inertia_kg_m: [1, 1, 1]\n"),
            "v.yaml:6:5: key 'bodies[0].inertia_kg_m': unknown key (did you mean 'inertia_kg_m2'?)");
  EXPECT_EQ(VehicleError(kBus + "    mass: 3\n"),
            "v.yaml:6:5: key 'bodies[0].mass': unknown key (did you mean 'mass_kg'?)");
}

TEST(Reader, UnknownKeyWithoutSuggestionListsTheKeys) {
  EXPECT_EQ(VehicleError(kBus + "    colour: red\n"),
            "v.yaml:6:5: key 'bodies[0].colour': unknown key (expected one of: name, parent, mass_kg, parts, "
            "com_m, "
            "inertia_kg_m2, joint, flex)");
}

TEST(Reader, WrongType) {
  EXPECT_EQ(
      VehicleError("vehicle: v\nbodies:\n  - name: bus\n    mass_kg: ten\n    inertia_kg_m2: [1, 1, 1]\n"),
      "v.yaml:4:14: key 'bodies[0].mass_kg': expected a number, got 'ten'");
  // A quoted number is a string.
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: t, kind: thruster, node: imu, thrust_N: \"1\", isp_s: 200}\n"),
            "v.yaml:9:52: key 'devices[0].thrust_N': expected a number, got the string '1'");
  EXPECT_EQ(VehicleError(kBus + "    com_m: [1, 2]\n"),
            "v.yaml:6:12: key 'bodies[0].com_m': expected a list of 3 numbers, got 2");
  EXPECT_EQ(VehicleError(kBus + "    joint: {type: pin, prescribed: yes}\n"),
            "v.yaml:6:36: key 'bodies[0].joint.prescribed': expected true or false, got 'yes'");
}

TEST(Reader, MissingKey) {
  EXPECT_EQ(VehicleError("vehicle: v\nbodies:\n  - name: bus\n    inertia_kg_m2: [1, 1, 1]\n"),
            "v.yaml:3:5: key 'bodies[0]': missing required key: one of 'mass_kg' or 'parts'");
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: t, kind: thruster, node: imu, thrust_N: 1}\n"),
            "v.yaml:9:5: key 'devices[0].isp_s': missing required key");
  EXPECT_EQ(VehicleError("bodies: []\n"),
            "v.yaml:1:1: key 'vehicle': missing required key\n"
            "v.yaml:1:9: key 'bodies': expected at least one body");
}

TEST(Reader, BadRate) {
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imu, rate_hz: 300}\n"),
      "v.yaml:9:47: key 'devices[0].rate_hz': expected a rate whose period is a whole number of 1 ms ticks "
      "(1000 / hz an integer: 1000, 500, 250, 200, 100, 50, ... Hz), got 300");
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imu, rate_hz: 100, rate_divider: 10}\n"),
            "v.yaml:9:5: key 'devices[0]': give one of 'rate_hz' or 'rate_divider', not several");
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imu, rate_divider: 4, rate_phase: 4}\n"),
      "v.yaml:9:67: key 'devices[0].rate_phase': expected a phase in [0, 4) ticks (the divider), got 4");
  auto v =
      ParseVehicle(kBusImu + "  - {name: g, kind: gyro, node: imu, rate_hz: 250, rate_phase: 3}\n", "v.yaml");
  ASSERT_TRUE(v.ok()) << v.error().message;
  EXPECT_EQ(v->devices[0].config.rate.divider, 4);
  EXPECT_EQ(v->devices[0].config.rate.phase, 3);
}

TEST(Reader, SyntaxErrorAndDuplicateKey) {
  EXPECT_EQ(VehicleError("vehicle: v\nbodies: [\n"),
            "v.yaml:3:1: syntax error: end of sequence flow not found");
  EXPECT_EQ(VehicleError(kBus + "    mass_kg: 3\n"), "v.yaml:6:5: key 'bodies[0].mass_kg': duplicate key");
  EXPECT_EQ(VehicleError(""), "v.yaml:1:1: the file is empty (expected a mapping)");
}

TEST(Reader, ReportsEveryErrorOfAFileInFileOrder) {
  EXPECT_EQ(
      VehicleError(kBus + "  - name: arm\n    parent: buss\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                          "    joint: {type: hinge}\n"),
      "v.yaml:7:13: key 'bodies[1].parent': unknown body 'buss' (did you mean 'bus'?)\n"
      "v.yaml:10:19: key 'bodies[1].joint.type': expected one of pin, slider, planar, gimbal, translation, "
      "spherical, ball or free, got 'hinge'");
}

TEST(Reader, TreeKeepsFreeFormParameters) {
  auto doc = Document::Parse("p: {a: 1, b: [x, \"2\"], c: {d: ~}}\n", "t.yaml");
  ASSERT_TRUE(doc.ok());
  const Tree t = ToTree(doc->root().Get("p"));
  ASSERT_TRUE(doc->Finish().ok());
  ASSERT_EQ(t.kind, Tree::Kind::kMap);
  EXPECT_EQ(t.Find("a")->scalar, "1");
  EXPECT_TRUE(t.Find("b")->items[1].quoted);
  EXPECT_EQ(t.Find("c")->Find("d")->kind, Tree::Kind::kNull);
  EXPECT_EQ(t.Find("b")->line, 1);
}

// ---- Vehicle files ----

TEST(Vehicles, ModelBuilderErrorIsMappedToItsLine) {
  EXPECT_EQ(
      VehicleError("vehicle: v\nbodies:\n  - name: bus\n    mass_kg: 10\n    inertia_kg_m2: [1, 1, 3]\n"),
      "v.yaml:5:20: key 'bodies[0].inertia_kg_m2': body 'bus': inertia breaks the triangle inequality "
      "(principal moments 1, 1, 3)");
  EXPECT_EQ(
      VehicleError("vehicle: v\nbodies:\n  - name: bus\n    mass_kg: -1\n    inertia_kg_m2: [1, 1, 1]\n"),
      "v.yaml:4:14: key 'bodies[0].mass_kg': body 'bus': mass must be positive and finite (got -1)");
  EXPECT_EQ(VehicleError(kBus + "  - name: b2\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"),
            "v.yaml:6:5: key 'bodies[1]': bodies 'bus' and 'b2' both attach to ground: a model has exactly "
            "one root");
  EXPECT_EQ(
      VehicleError(kBus +
                   "  - name: panel\n    parent: bus\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                   "    flex: {stiffness: [[1, 0], [0, -1]], participation: [[0, 0], [0, 0], [0, 0], [0, 0], "
                   "[0, 0], [0, 0]]}\n"),
      "v.yaml:10:23: key 'bodies[1].flex.stiffness': body 'panel': stiffness matrix is not symmetric "
      "positive "
      "semidefinite");
}

TEST(Vehicles, ReferencesAreResolved) {
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imux}\n"),
            "v.yaml:9:33: key 'devices[0].node': unknown node 'imux' (did you mean 'imu'?)");
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: g, kind: gyroo, node: imu}\n"),
      "v.yaml:9:21: key 'devices[0].kind': unknown device kind 'gyroo' (did you mean 'gyro'?) (known kinds: "
      "gyro, accelerometer, imu, star_tracker, relative_sensor, optical_metrology, reaction_wheel, "
      "thruster)");
  EXPECT_EQ(VehicleError(kBus +
                         "  - name: arm\n    parent: bus\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                         "    joint: {type: pin, parent_node: hing}\nnodes:\n  - {name: hinge, body: bus}\n"),
            "v.yaml:10:37: key 'bodies[1].joint.parent_node': unknown node 'hing' (did you mean 'hinge'?)");
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imu}\n  - {name: g, kind: gyro, node: imu}\n"),
      "v.yaml:10:12: key 'devices[1].name': device 'g' is defined twice");
}

TEST(Vehicles, DeviceParameterErrorIsMappedToItsKey) {
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: g, kind: gyro, node: imu, noise: {arw_deg_per_rth: -1}}\n"),
      "v.yaml:9:63: key 'devices[0].noise.arw_deg_per_rth': gyro 'g': noise.arw_deg_per_rth must be >= 0 "
      "(got -1)");
  EXPECT_EQ(
      VehicleError(kBusImu + "  - {name: i, kind: imu, node: imu, accelerometer: {range_m_s2: -1}}\n"),
      "v.yaml:9:65: key 'devices[0].accelerometer.range_m_s2': imu: accelerometer 'i': range_m_s2 must be "
      ">= 0 (got -1)");
  EXPECT_EQ(VehicleError(kBusImu +
                         "  - {name: s, kind: star_tracker, node: imu, outages: [{from_s: 2, to_s: 1}]}\n"),
            "v.yaml:9:56: key 'devices[0].outages[0]': expected from_s < to_s");
}

struct Totals {
  double mass = 0;
  Vec3 first_moment = Vec3::Zero();
  Mat3 inertia_origin = Mat3::Zero();  // about the world origin
  void Add(double m, const Vec3& c, const Mat3& I_c) {
    mass += m;
    first_moment += m * c;
    inertia_origin += I_c + m * (c.squaredNorm() * Mat3::Identity() - c * c.transpose());
  }
  Vec3 com() const { return first_moment / mass; }
  Mat3 InertiaAboutCom() const {
    const Vec3 c = com();
    return inertia_origin - mass * (c.squaredNorm() * Mat3::Identity() - c * c.transpose());
  }
};

// Independently of the loader: the part list of each body of the FCT file, summed with the
// formulas of a box and a cylinder, against the compiled model.
TEST(Vehicles, FctRobotMassAndInertiaAddUpToTheFile) {
  auto v = LoadVehicle(kRoot + "/vehicles/fct_robot.yaml");
  ASSERT_TRUE(v.ok()) << v.error().message;
  const dynamics::Model& m = v->model;
  ASSERT_EQ(m.num_bodies(), 3);
  EXPECT_EQ(v->devices.size(), 23u);
  int thrusters = 0, wheels = 0;
  for (const auto& d : v->devices) {
    thrusters += d.kind == "thruster";
    wheels += d.kind == "reaction_wheel";
  }
  EXPECT_EQ(thrusters, 16);
  EXPECT_EQ(wheels, 3);
  EXPECT_EQ(v->FindJoint("floor")->type, dynamics::JointType::kPlanar);
  EXPECT_EQ(v->FindJoint("lift")->type, dynamics::JointType::kSlider);
  EXPECT_EQ(v->FindJoint("bearing")->type, dynamics::JointType::kSpherical);

  const YAML::Node file = YAML::LoadFile(kRoot + "/vehicles/fct_robot.yaml");
  // Body origins in the world at q = 0, as the file places them: stage on the floor, lift column
  // 0.6 m up, bearing seat 0.4 m above it.
  const std::map<std::string, Vec3> origin = {
      {"translation_stage", {0, 0, 0}}, {"vertical_stage", {0, 0, 0.6}}, {"attitude_platform", {0, 0, 1.0}}};
  Totals all;
  for (const auto& body : file["bodies"]) {
    const std::string name = body["name"].as<std::string>();
    Totals t;
    for (const auto& p : body["parts"]) {
      const double mass = p["mass_kg"].as<double>();
      const Vec3 c(p["com_m"][0].as<double>(), p["com_m"][1].as<double>(), p["com_m"][2].as<double>());
      Mat3 I = Mat3::Zero();
      if (p["box_m"]) {
        const double a = p["box_m"][0].as<double>(), b = p["box_m"][1].as<double>(),
                     h = p["box_m"][2].as<double>();
        I.diagonal() << mass * (b * b + h * h) / 12, mass * (a * a + h * h) / 12, mass * (a * a + b * b) / 12;
      } else {
        const double r = p["cylinder"]["radius_m"].as<double>(), l = p["cylinder"]["length_m"].as<double>();
        const int axis = p["cylinder"]["axis"].as<std::string>()[0] - 'x';
        I.diagonal().setConstant(mass * (3 * r * r + l * l) / 12);
        I(axis, axis) = mass * r * r / 2;
      }
      t.Add(mass, c, I);
      all.Add(mass, c + origin.at(name), I);
    }
    const dynamics::Body& b = m.body(m.FindBody(name));
    EXPECT_NEAR(b.mass, t.mass, 1e-12) << name;
    EXPECT_LT((b.com - t.com()).norm(), 1e-12) << name;
    EXPECT_LT((b.inertia_com - t.InertiaAboutCom()).norm(), 1e-9) << name;
  }
  // What the file's header says.
  EXPECT_NEAR(m.body(m.FindBody("translation_stage")).mass, 218, 1e-9);
  EXPECT_NEAR(m.body(m.FindBody("vertical_stage")).mass, 35, 1e-9);
  EXPECT_NEAR(m.body(m.FindBody("attitude_platform")).mass, 167.45, 1e-9);
  EXPECT_LT(m.body(m.FindBody("attitude_platform")).com.norm(), 1e-12);  // balanced on the bearing
  EXPECT_NEAR(all.mass, 420.45, 1e-9);

  // The compiled tree at q = 0 puts the bodies where the file says: composite inertia about the
  // robot's centre of mass from the model's poses equals the independent sum.
  dynamics::State s = dynamics::State::Zero(m);
  dynamics::Workspace ws(m);
  dynamics::ForwardKinematics(m, s, ws);
  Totals model;
  for (int i = 0; i < m.num_bodies(); ++i) {
    const auto& T = ws.body[static_cast<size_t>(i)].T_WB;
    const dynamics::Body& b = m.body(i);
    model.Add(b.mass, T.Apply(b.com), T.R * b.inertia_com * T.R.transpose());
  }
  EXPECT_NEAR(model.mass, all.mass, 1e-9);
  EXPECT_LT((model.com() - all.com()).norm(), 1e-12);
  EXPECT_LT((model.InertiaAboutCom() - all.InertiaAboutCom()).norm(), 1e-9);
}

TEST(Vehicles, TpfVehiclesLoadAndCompile) {
  for (const char* name : {"tpf_collector", "tpf_combiner"}) {
    auto v = LoadVehicle(kRoot + "/vehicles/" + name + ".yaml");
    ASSERT_TRUE(v.ok()) << v.error().message;
    int thrusters = 0, wheels = 0, trackers = 0;
    for (const auto& d : v->devices) {
      thrusters += d.kind == "thruster";
      wheels += d.kind == "reaction_wheel";
      trackers += d.kind == "star_tracker";
    }
    EXPECT_EQ(thrusters, 16) << name;
    EXPECT_EQ(wheels, 4) << name;
    EXPECT_EQ(trackers, 2) << name;
    EXPECT_EQ(v->model.body(v->model.FindBody("sunshade")).n_modes, 3) << name;
    auto env = CompileModel(*v, dynamics::Environment::CentralBody(1.327e20));
    EXPECT_TRUE(env.ok()) << name;
  }
}

TEST(Vehicles, ProbeHasEveryJointTypeAndDeviceKind) {
  auto v = LoadVehicle(kData + "/probe.yaml");
  ASSERT_TRUE(v.ok()) << v.error().message;
  std::set<dynamics::JointType> types;
  for (const auto& j : v->joints) types.insert(j.type);
  EXPECT_EQ(types.size(), 8u);
  std::set<std::string> kinds;
  for (const auto& d : v->devices) kinds.insert(d.kind);
  EXPECT_EQ(kinds.size(), StockDeviceKinds().size());
  const dynamics::Model& m = v->model;
  EXPECT_EQ(m.body(m.FindBody("array")).n_modes, 2);
  EXPECT_EQ(m.body(m.FindBody("shade")).n_modes, 1);
  const auto& array = m.body(m.FindBody("array"));
  EXPECT_NEAR(array.K(0, 0), std::pow(2 * std::numbers::pi * 0.8, 2), 1e-12);
  EXPECT_NEAR(array.D(1, 1), 2 * 0.01 * 2 * std::numbers::pi * 2.0, 1e-12);
  EXPECT_TRUE(m.node(m.FindNode("array_tip")).flexible);
  const auto& g = std::get<devices::GyroParams>(v->FindDevice("gyro")->params);
  EXPECT_EQ(g.noise.bias_correlation_time_s, 200);
  EXPECT_EQ(g.misalignment_rad(0, 1), 1e-4);
  EXPECT_EQ(v->FindDevice("gyro")->config.rate.divider, 10);
  EXPECT_EQ(v->FindDevice("accel")->config.device_id, 2u);
  const auto& st = std::get<devices::StarTrackerParams>(v->FindDevice("tracker")->params);
  ASSERT_EQ(st.outages.size(), 1u);
  EXPECT_EQ(st.outages[0].end, core::SimTime::Milliseconds(12500));

  // Devices created on a system: actuators attach their states; disabled ones are skipped.
  integrate::MultibodySystem sys(m);
  devices::DeviceSet set;
  auto made = CreateDevices(*v, sys, 7, 3, set);
  ASSERT_TRUE(made.ok()) << made.error().message;
  EXPECT_EQ(set.size(), 6);
  EXPECT_EQ(sys.size(), m.nq() + m.nu() + 2);  // the wheel's momentum and the thruster's tank
  EXPECT_EQ(set.at(0).config().spacecraft_id, 3u);
  EXPECT_EQ(set.at(0).config().run_seed, 7u);
}

// ---- A user's own device kind ----

class Beacon final : public devices::Device {
 public:
  Beacon(const devices::DeviceConfig& c, int node, double power) : Device(c, node), power_(power) {}
  bool Sample(const integrate::MultibodySystem&, std::int64_t) override { return true; }
  core::Status ScheduleFault(const devices::Fault&) override { return core::Error{"beacon: no faults"}; }
  double power() const { return power_; }

 private:
  double power_;
};

core::Result<DeviceMaker> BeaconFactory(const View& e) {
  double power = 0;
  e.Require("power_W");
  if (!e.Read("power_W", power)) return core::Error{""};  // already reported
  if (power > 100) return core::Error{fmt::format("beacon power above 100 W (got {})", power)};
  return DeviceMaker([power](const DeviceMakeArgs& a) -> core::Result<std::shared_ptr<devices::Device>> {
    auto node = devices::ResolveConfig("beacon", a.config, a.model);
    if (!node.ok()) return node.error();
    return std::shared_ptr<devices::Device>(std::make_shared<Beacon>(a.config, *node, power));
  });
}

TEST(CustomDevice, RegisteredKindIsCreatedFromAVehicleFile) {
  ASSERT_TRUE(RegisterDeviceKind("beacon", BeaconFactory).ok());
  EXPECT_EQ(RegisterDeviceKind("beacon", BeaconFactory).message(),
            "device kind 'beacon' is already registered");
  EXPECT_EQ(RegisterDeviceKind("gyro", BeaconFactory).message(), "device kind 'gyro' is a stock kind");
  EXPECT_TRUE(IsDeviceKind("beacon"));

  auto v =
      ParseVehicle(kBusImu + "  - {name: b, kind: beacon, node: imu, power_W: 12.5, rate_hz: 1}\n", "v.yaml");
  ASSERT_TRUE(v.ok()) << v.error().message;
  ASSERT_TRUE(std::holds_alternative<CustomDeviceParams>(v->devices[0].params));
  integrate::MultibodySystem sys(v->model);
  devices::DeviceSet set;
  auto made = CreateDevices(*v, sys, 1, 0, set);
  ASSERT_TRUE(made.ok()) << made.error().message;
  ASSERT_EQ(set.size(), 1);
  auto* b = dynamic_cast<Beacon*>(&set.at(0));
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->power(), 12.5);
  EXPECT_EQ(b->rate().divider, 1000);

  // The factory's reads go through the strict reader: its missing, unknown and bad keys have
  // positions, and its own refusal is reported at the entry.
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: b, kind: beacon, node: imu, power_w: 12}\n"),
            "v.yaml:9:5: key 'devices[0].power_W': missing required key\n"
            "v.yaml:9:40: key 'devices[0].power_w': unknown key (did you mean 'power_W'?)");
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: b, kind: beacon, node: imu, power_W: 500}\n"),
            "v.yaml:9:5: key 'devices[0]': beacon power above 100 W (got 500)");
  EXPECT_EQ(VehicleError(kBusImu + "  - {name: b, kind: beacon, node: imu, power_W: high}\n"),
            "v.yaml:9:49: key 'devices[0].power_W': expected a number, got 'high'");
}

// ---- Scenario files ----

TEST(Scenario, TestFormationLoads) {
  auto s = LoadScenario(kData + "/formation.yaml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->name, "test-formation");
  EXPECT_EQ(s->seed, 42u);
  EXPECT_EQ(s->duration_s, 12.5);
  EXPECT_EQ(s->timing.timing, TimingSpec::Timing::kLocal);
  EXPECT_EQ(s->timing.rti_divider, 10);
  ASSERT_EQ(s->spacecraft.size(), 3u);
  const SpacecraftSpec& a = s->spacecraft[0];
  const SpacecraftSpec& b = s->spacecraft[1];
  const SpacecraftSpec& r = s->spacecraft[2];
  EXPECT_EQ(b.id, 1u);
  EXPECT_EQ(a.vehicle, b.vehicle);  // one vehicle file, loaded once
  // Free root: quaternion then position; the inertial velocity in body axes (yaw 90 deg).
  EXPECT_NEAR(a.q0[0], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(a.q0[3], std::sqrt(0.5), 1e-15);
  EXPECT_EQ(a.q0.segment<3>(4), Vec3(1, 2, 3));
  EXPECT_LT((a.u0.segment<3>(3) - Vec3(0, -0.1, 0)).norm(), 1e-15);
  EXPECT_EQ(a.u0[2], 0.01);
  const auto& hinge = a.model->body(a.model->FindBody("boom"));
  EXPECT_EQ(a.q0[hinge.q_index], 0.1);
  EXPECT_EQ(a.u0[hinge.u_index], 0.01);
  // Planar root: x, y, yaw.
  EXPECT_EQ(r.q0[0], 2);
  EXPECT_EQ(r.q0[1], 3);
  EXPECT_NEAR(r.q0[2], std::numbers::pi / 6, 1e-15);
  const auto& bearing = r.model->body(r.model->FindBody("attitude_platform"));
  EXPECT_EQ(r.q0[bearing.q_index + 2], 0.2);
  // Overrides: only on alpha; targets resolved to ids.
  EXPECT_EQ(std::get<devices::GyroParams>(a.FindDevice("gyro")->params).noise.arw_deg_per_rth, 0.02);
  EXPECT_EQ(std::get<devices::GyroParams>(b.FindDevice("gyro")->params).noise.arw_deg_per_rth, 0.01);
  EXPECT_EQ(std::get<devices::GyroParams>(a.FindDevice("gyro")->params).noise.bias_correlation_time_s, 200);
  EXPECT_TRUE(a.FindDevice("ranging")->enabled);
  EXPECT_FALSE(b.FindDevice("ranging")->enabled);
  EXPECT_EQ(a.FindDevice("ranging")->config.rate.divider, 50);
  EXPECT_EQ(std::get<devices::RelativeSensorParams>(a.FindDevice("ranging")->params).target_spacecraft, 1u);
  EXPECT_EQ(std::get<devices::OpticalMetrologyParams>(a.FindDevice("metrology")->params).target_node,
            "tracker");
  // Clock, flight software.
  const sclk::SclkParams clock = a.clock.ToSclkParams();
  EXPECT_EQ(clock.offset, core::SimTime::Milliseconds(10));
  EXPECT_EQ(clock.drift_ppm, -80);
  EXPECT_EQ(clock.jitter_rms, core::SimTime::Microseconds(5));
  ASSERT_EQ(clock.steps.size(), 1u);
  EXPECT_EQ(clock.steps[0].delta, core::SimTime::Milliseconds(2));
  EXPECT_EQ(a.fsw.arch, FswSpec::Arch::kPpc);
  EXPECT_EQ(a.fsw.rate_dividers.at("attitude"), 10);
  EXPECT_EQ(a.fsw.rate_dividers.at("formation"), 1000);
  EXPECT_EQ(a.fsw.parameters.Find("gains")->Find("kp")->scalar, "0.5");
  EXPECT_TRUE(a.fsw.parameters.Find("name")->quoted);
  // Links and faults.
  ASSERT_EQ(s->isc.size(), 2u);
  EXPECT_TRUE(s->isc[0].Covers("alpha", "robot"));
  EXPECT_FALSE(s->isc[0].Covers("beta", "robot"));
  EXPECT_EQ(s->isc[1].gilbert_elliott.loss_bad, 0.9);
  ASSERT_EQ(s->faults.size(), 4u);
  const devices::Fault f = s->faults[0].ToFault();
  EXPECT_EQ(f.kind, devices::FaultKind::kBiasStep);
  EXPECT_EQ(f.start, core::SimTime::Seconds(3));
  EXPECT_EQ(f.end, core::SimTime::Seconds(6));
  EXPECT_TRUE(s->faults[2].accelerometer);
  EXPECT_EQ(s->faults[3].spacecraft_index, 2);
  EXPECT_EQ(s->telemetry.rate_divider, 20);

  // Devices and faults onto a spacecraft: the wiring in four calls.
  integrate::MultibodySystem sys(*a.model);
  devices::DeviceSet set;
  devices::InProcessSource source;
  integrate::MultibodySystem other(*b.model);
  source.Add(1, &other);
  auto made = CreateDevices(a.devices, sys, s->seed, a.id, set, &source);
  ASSERT_TRUE(made.ok()) << made.error().message;
  EXPECT_EQ(set.size(), 8);
  EXPECT_TRUE(ScheduleFaults(*s, 0, *made).ok());
}

TEST(Scenario, ResolvedYamlRoundTrip) {
  auto s = LoadScenario(kData + "/formation.yaml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  const std::string text = WriteResolved(*s);
  auto back = ParseScenario(text, "/tmp/elsewhere/scenario.resolved.yaml");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == *s);
  EXPECT_EQ(WriteResolved(*back), text);
  // A change anywhere is seen.
  FormationSpec changed = *back;
  std::get<devices::ThrusterParams>(changed.spacecraft[2].devices[4].params).thrust_N = 2.5;
  EXPECT_FALSE(changed == *s);
}

TEST(Scenario, DefaultsAreFilledIn) {
  auto s = ParseScenario("name: x\nduration_s: 60\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n", kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->seed, 1u);
  EXPECT_EQ(s->timing.mode, TimingSpec::Mode::kLockstep);
  EXPECT_EQ(s->telemetry.rate_divider, 10);
  const std::string text = WriteResolved(*s);
  for (const char* line :
       {"seed: 1\n", "  mode: lockstep\n", "  timing: global\n", "  tick_ms: 1\n", "  rti_rate_hz: 1000\n",
        "    period_s: 1\n", "  kind: none\n", "  rate_hz: 100\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  auto back = ParseScenario(text, kS);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == *s);
}

// The formation plan: slots for every spacecraft, manoeuvres in order without overlap.
TEST(Scenario, FormationPlanErrors) {
  const std::string head =
      "name: x\nduration_s: 1\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n  - {name: b, vehicle: "
      "probe.yaml}\n";
  EXPECT_EQ(ScenarioError(head + "formation:\n  leader: a\n  slots: {a: [0, 0, 0]}\n"),
            kS + ":8:10: key 'formation.slots': expected a slot for every spacecraft: 'b' has none");
  EXPECT_EQ(ScenarioError(head + "formation:\n  leader: c\n  slots: {a: [0, 0, 0], b: [1, 0, 0]}\n"),
            kS + ":7:11: key 'formation.leader': unknown spacecraft 'c' (did you mean 'a'?)");
  EXPECT_EQ(
      ScenarioError(head + "formation:\n  leader: a\n  slots: {a: [0, 0, 0], b: [1, 0, 0]}\n  manoeuvres:\n"
                           "    - {kind: rotate, at_s: 10, duration_s: 5, angle_deg: 30}\n"
                           "    - {kind: rotate, at_s: 12, duration_s: 5, angle_deg: 30}\n"),
      kS + ":11:28: key 'formation.manoeuvres[1].at_s': expected a start at or after the previous "
           "manoeuvre's end (15 s), got 12");
  EXPECT_EQ(
      ScenarioError(head + "formation:\n  leader: a\n  slots: {a: [0, 0, 0], b: [1, 0, 0]}\n  manoeuvres:\n"
                           "    - {kind: spin, at_s: 10, duration_s: 5}\n"),
      kS + ":10:14: key 'formation.manoeuvres[0].kind': expected one of rotate or reconfigure, got 'spin'");
  // The reference: a quarter turn then a reconfiguration, against the definition.
  auto s = ParseScenario(
      head +
          "formation:\n  leader: a\n  centre_m: [1, 2, 0]\n  slots: {a: [0, 0, 0], b: [2, 0, 0]}\n"
          "  manoeuvres:\n    - {kind: rotate, at_s: 10, duration_s: 4, angle_deg: 90}\n"
          "    - {kind: reconfigure, at_s: 20, duration_s: 2, slots: {a: [0, 0, 0], b: [0, 4, 0]}}\n",
      kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const auto& f = s->formation;
  EXPECT_TRUE((f.Reference(5)[1] - Vec3(3, 2, 0)).norm() < 1e-15);
  // Half way through the turn: s(0.5) = 0.5, 45 degrees.
  EXPECT_TRUE((f.Reference(12)[1] - Vec3(1 + std::sqrt(2.0), 2 + std::sqrt(2.0), 0)).norm() < 1e-12);
  EXPECT_TRUE((f.Reference(15)[1] - Vec3(1, 4, 0)).norm() < 1e-12);
  // Half way through the reconfiguration: slot (1, 2, 0), turned a quarter: (-2, 1, 0).
  EXPECT_TRUE((f.Reference(21)[1] - Vec3(-1, 3, 0)).norm() < 1e-12);
  EXPECT_TRUE((f.Reference(30)[1] - Vec3(-3, 2, 0)).norm() < 1e-12);
  auto back = ParseScenario(WriteResolved(*s), kS);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == *s);
}

// The integrator of the run: parsed, refused with its key, passed to every spacecraft's options.
TEST(Scenario, IntegratorChoice) {
  const std::string head = "name: x\nduration_s: 1\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n";
  EXPECT_EQ(ScenarioError(head + "integrator: {method: rk5}\n"),
            kS + ":5:22: key 'integrator.method': expected one of euler, rk4 or cvode, got 'rk5' (did you "
                 "mean 'rk4'?)");
  EXPECT_EQ(ScenarioError(head + "integrator: {method: cvode, rtol: 0}\n"),
            kS + ":5:35: key 'integrator.rtol': expected a positive tolerance, got 0");
  auto s = ParseScenario(
      head + "integrator: {method: cvode, cvode_method: bdf, rtol: 1.0e-8, atol: 1.0e-9}\n", kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const auto o = SpacecraftOptionsFor(*s, s->spacecraft[0]);
  EXPECT_EQ(o.integrator.method, "cvode");
  EXPECT_EQ(o.integrator.cvode_method, "bdf");
  EXPECT_EQ(o.integrator.rtol, 1e-8);
  EXPECT_EQ(o.integrator.atol, 1e-9);
  auto back = ParseScenario(WriteResolved(*s), kS);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == *s);
  auto d = ParseScenario(head, kS);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(SpacecraftOptionsFor(*d, d->spacecraft[0]).integrator.method, "rk4");
}

TEST(Scenario, EnvironmentKinds) {
  auto s = ParseScenario(
      "name: x\nduration_s: 1\nenvironment: {kind: central_body, mu_m3_s2: 1.327e20, j2: 0}\n"
      "spacecraft:\n  - {name: a, vehicle: probe.yaml}\n",
      kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->spacecraft[0].model->environment().kind, dynamics::Environment::Kind::kCentralBody);
  EXPECT_EQ(s->spacecraft[0].model->environment().mu, 1.327e20);
  EXPECT_EQ(
      ScenarioError("name: x\nduration_s: 1\nenvironment: {kind: uniform, mu_m3_s2: 1}\n"
                    "spacecraft:\n  - {name: a, vehicle: probe.yaml}\n"),
      kS + ":3:30: key 'environment.mu_m3_s2': unknown key (expected one of: kind, g_m_s2, wall_radius_m)");
}

TEST(ScenarioErrors, UnknownSpacecraft) {
  EXPECT_EQ(ScenarioError(kTwo + "isc:\n  - {from: a, to: bb}\n"),
            kS + ":7:19: key 'isc[0].to': unknown spacecraft 'bb' (did you mean 'b'?)");
  EXPECT_EQ(ScenarioError(kTwo + "faults:\n  - {at_s: 1, spacecraft: c, device: gyro, kind: dropout}\n"),
            kS + ":7:27: key 'faults[0].spacecraft': unknown spacecraft 'c' (did you mean 'a'?)");
  EXPECT_EQ(ScenarioError(kTwo + "isc:\n  - {from: a, to: all}\n  - {from: all, to: b}\n"),
            kS + ":8:5: key 'isc[1]': the link from 'a' to 'b' is already given by isc[0]");
}

TEST(Scenario, IscDelayBurstsAreReadAndResolved) {
  auto s = ParseScenario(kTwo +
                             "isc:\n  - {from: all, to: all, delay_ms: 5, delay_bursts: [{from_s: 100, to_s: "
                             "102.5, extra_ms: 100}, {from_s: 300, to_s: 301, extra_ms: 0.25}]}\n",
                         kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->isc[0].delay_bursts.size(), 2u);
  EXPECT_EQ(s->isc[0].delay_bursts[0], (DelayBurstSpec{100, 102.5, 100}));
  EXPECT_EQ(s->isc[0].delay_bursts[1], (DelayBurstSpec{300, 301, 0.25}));
  auto back = ParseScenario(WriteResolved(*s), "/tmp/elsewhere/scenario.resolved.yaml");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->isc[0].delay_bursts, s->isc[0].delay_bursts);
  EXPECT_EQ(ScenarioError(kTwo +
                          "isc:\n  - {from: a, to: b, delay_bursts: [{from_s: 1, to_s: 2, extra_ms: -1}]}\n"),
            kS + ":7:68: key 'isc[0].delay_bursts[0].extra_ms': expected a number >= 0, got -1");
  EXPECT_EQ(ScenarioError(kTwo + "isc:\n  - {from: a, to: b, delay_bursts: [{from_s: 1, to_s: 2}]}\n"),
            kS + ":7:37: key 'isc[0].delay_bursts[0].extra_ms': missing required key");
}

TEST(Scenario, IscDataRateIsReadAndResolved) {
  // TPF-I's UHF link (2.0 Mbps) with framing and a 4 KiB transmit queue; a link without a rate.
  auto s = ParseScenario(
      kTwo +
          "isc:\n  - {from: a, to: b, delay_ms: 50, data_rate_bps: 2.0e6, frame_overhead_bytes: 34, "
          "queue_bytes: 4096}\n  - {from: b, to: a}\n",
      kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->isc[0].data_rate_bps, 2e6);
  EXPECT_EQ(s->isc[0].frame_overhead_bytes, 34);
  EXPECT_EQ(s->isc[0].queue_bytes, 4096);
  EXPECT_EQ(s->isc[1].data_rate_bps, 0);  // the defaults: unlimited, as without the keys
  EXPECT_EQ(s->isc[1].frame_overhead_bytes, 0);
  EXPECT_EQ(s->isc[1].queue_bytes, 0);
  const std::string resolved = WriteResolved(*s);
  EXPECT_NE(resolved.find("data_rate_bps: 2000000"), std::string::npos) << resolved;
  auto back = ParseScenario(resolved, "/tmp/elsewhere/scenario.resolved.yaml");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->isc, s->isc);
  EXPECT_EQ(WriteResolved(*back), resolved);
  // The link model gets whole bits per second.
  const isc::LinkParams p = spacecraft::IscLinks::ToLinkParams(s->isc[0]);
  EXPECT_EQ(p.data_rate_bps, 2'000'000);
  EXPECT_EQ(p.frame_overhead_bytes, 34);
  EXPECT_EQ(p.queue_bytes, 4096);
}

TEST(ScenarioErrors, IscDataRateValuesAreAtTheirKeys) {
  const std::string isc = "isc:\n  - {from: a, to: b, ";
  EXPECT_EQ(ScenarioError(kTwo + isc + "data_rate_bps: -9600}\n"),
            kS + ":7:37: key 'isc[0].data_rate_bps': expected a number >= 0, got -9600");
  EXPECT_EQ(
      ScenarioError(kTwo + isc + "data_rate_bps: 9600.5}\n"),
      kS + ":7:37: key 'isc[0].data_rate_bps': expected a whole number of bits per second in [0, 1e12], got "
           "9600.5");
  EXPECT_EQ(
      ScenarioError(kTwo + isc + "data_rate_bps: 2e12}\n"),
      kS + ":7:37: key 'isc[0].data_rate_bps': expected a whole number of bits per second in [0, 1e12], got "
           "2e12");
  EXPECT_EQ(ScenarioError(kTwo + isc + "data_rate_bps: .nan}\n"),
            kS + ":7:37: key 'isc[0].data_rate_bps': expected a number, got '.nan'");
  EXPECT_EQ(ScenarioError(kTwo + isc + "data_rate_bps: 9600, queue_bytes: -1}\n"),
            kS + ":7:56: key 'isc[0].queue_bytes': expected an integer in [0, 2147483647], got -1");
  EXPECT_EQ(ScenarioError(kTwo + isc + "data_rate_bps: 9600, frame_overhead_bytes: 70000}\n"),
            kS + ":7:65: key 'isc[0].frame_overhead_bytes': expected an integer in [0, 65536], got 70000");
}

TEST(ScenarioErrors, UnknownDevice) {
  EXPECT_EQ(
      ScenarioError(kTwo + "faults:\n  - {at_s: 1, spacecraft: a, device: gyr, kind: dropout}\n"),
      kS + ":7:38: key 'faults[0].device': unknown device 'gyr' of spacecraft 'a' (did you mean 'gyro'?)");
  EXPECT_EQ(
      ScenarioError(
          "name: x\nduration_s: 10\nspacecraft:\n  - {name: a, vehicle: probe.yaml, devices: {gyroo: {}}}\n"),
      kS + ":4:53: key 'spacecraft[0].devices.gyroo': unknown device 'gyroo' of vehicle 'probe' (did you "
           "mean 'gyro'?)");
}

TEST(ScenarioErrors, UnknownJoint) {
  EXPECT_EQ(
      ScenarioError("name: x\nduration_s: 10\nspacecraft:\n"
                    "  - {name: a, vehicle: probe.yaml, initial: {joints: {boom: {q: [1]}}}}\n"),
      kS + ":4:61: key 'spacecraft[0].initial.joints.boom': unknown joint 'boom' of vehicle 'probe' (did you "
           "mean 'boom_hinge'?)");
  EXPECT_EQ(
      ScenarioError("name: x\nduration_s: 10\nspacecraft:\n"
                    "  - {name: a, vehicle: probe.yaml, initial: {joints: {boom_hinge: {q: [1, 2]}}}}\n"),
      kS +
          ":4:71: key 'spacecraft[0].initial.joints.boom_hinge.q': expected 1 values for a pin joint, got 2");
}

TEST(ScenarioErrors, Faults) {
  EXPECT_EQ(
      ScenarioError(kTwo + "faults:\n  - {at_s: 1, spacecraft: a, device: gyro, kind: thrust_degraded}\n"),
      kS + ":7:50: key 'faults[0].kind': fault thrust_degraded does not apply to a gyro (expected one of: "
           "sensor_stuck, bias_step, noise_increase, dropout)");
  EXPECT_EQ(
      ScenarioError(
          kTwo +
          "faults:\n  - {at_s: 1, spacecraft: a, device: thruster, kind: thrust_degraded, factor: 2}\n"),
      kS + ":7:79: key 'faults[0].factor': thruster 'thruster': fault thrust_degraded factor must be in [0, "
           "1] "
           "(got 2)");
  EXPECT_EQ(
      ScenarioError(kTwo + "faults:\n  - {at_s: 1, spacecraft: a, device: gyro, kind: drop_out}\n"),
      kS + ":7:50: key 'faults[0].kind': expected one of sensor_stuck, bias_step, noise_increase, dropout, "
           "thruster_stuck_on, thruster_stuck_off, thrust_degraded, wheel_failed or wheel_friction, got "
           "'drop_out' (did you mean 'dropout'?)");
  EXPECT_EQ(ScenarioError(kTwo +
                          "faults:\n  - {at_s: 2, until_s: 1, spacecraft: a, device: gyro, kind: dropout}\n"),
            kS + ":7:24: key 'faults[0].until_s': expected a time after at_s = 2, got 1");
}

TEST(ScenarioErrors, RelativeSensorTargets) {
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 10\nspacecraft:\n"
                          "  - {name: a, vehicle: probe.yaml, devices: {ranging: {enabled: true}}}\n"),
            kS + ":4:55: key 'spacecraft[0].devices.ranging': device 'ranging' (relative_sensor) needs a "
                 "target: set "
                 "devices.ranging.target_spacecraft and target_node for this spacecraft (or enabled: false)");
  EXPECT_EQ(
      ScenarioError(
          "name: x\nduration_s: 10\nspacecraft:\n"
          "  - {name: a, vehicle: probe.yaml, devices: {ranging: {enabled: true, target_spacecraft: b, "
          "target_node: trackr}}}\n  - {name: b, vehicle: probe.yaml}\n"),
      kS + ":4:106: key 'spacecraft[0].devices.ranging.target_node': unknown node 'trackr' of spacecraft 'b' "
           "(did you mean 'tracker'?)");
}

TEST(ScenarioErrors, OverridesAreCheckedWhereTheyAreWritten) {
  EXPECT_EQ(
      ScenarioError(
          "name: x\nduration_s: 10\nspacecraft:\n"
          "  - {name: a, vehicle: probe.yaml, devices: {gyro: {noise: {arw_deg_per_rth: -2, colour: 1}}}}\n"),
      kS +
          ":4:78: key 'spacecraft[0].devices.gyro.noise.arw_deg_per_rth': gyro 'gyro': noise.arw_deg_per_rth "
          "must be >= 0 (got -2)\n" +
          kS +
          ":4:82: key 'spacecraft[0].devices.gyro.noise.colour': unknown key (expected one of: "
          "arw_deg_per_rth, bias_instability_deg_per_h, bias_correlation_time_s, rrw_deg_per_h_rth)");
  EXPECT_EQ(
      ScenarioError("name: x\nduration_s: 10\nspacecraft:\n"
                    "  - {name: a, vehicle: probe.yaml, devices: {gyro: {kind: imu}}}\n"),
      kS + ":4:59: key 'spacecraft[0].devices.gyro.kind': a device's kind is fixed by its vehicle file");
}

TEST(ScenarioErrors, TimingAndRates) {
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 10.0005\ntiming: {tick_ms: 2, mode: lock}\nspacecraft:\n"
                          "  - {name: a, vehicle: probe.yaml, fsw: {program: p, rates_hz: {att: 300}}}\n"),
            kS + ":2:13: key 'duration_s': expected a whole number of 1 ms ticks, got 10.0005\n" + kS +
                ":3:19: key 'timing.tick_ms': expected 1 (the tick is fixed at 1 ms), got 2\n" + kS +
                ":3:28: key 'timing.mode': expected one of lockstep or realtime, got 'lock'\n" + kS +
                ":5:70: key 'spacecraft[0].fsw.rates_hz.att': expected a rate whose period is a whole number "
                "of 1 ms "
                "ticks (1000 / hz an integer: 1000, 500, 250, 200, 100, 50, ... Hz), got 300");
}

TEST(ScenarioErrors, ATimeBeyondWhatSimulatedTimeHoldsNamesItsKey) {
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 1e10\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n"),
            kS + ":2:13: key 'duration_s': expected at most 9e+09 s (simulated time counts nanoseconds in 64 "
                 "bits), got 1e10");
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 8.9e9\nspacecraft:\n  - {name: a, vehicle: probe.yaml}\n"),
            "OK");
}

TEST(ScenarioErrors, AFileThatIsNotOursIsNotRepeatedInTheMessage) {
  // As `vehicle: /etc/passwd` would be: a text file of many lines, one long scalar to YAML.
  const std::string file =
      (std::filesystem::path(::testing::TempDir()) / ("not_a_vehicle_" + std::to_string(::getpid()) + ".txt"))
          .string();
  {
    std::ofstream f(file);
    for (int i = 0; i < 50; ++i) f << "user" << i << ":x:" << i << ":" << i << "::/home/user:/bin/sh\n";
  }
  EXPECT_EQ(
      ScenarioError("name: x\nduration_s: 10\nspacecraft:\n  - {name: a, vehicle: " + file + "}\n"),
      file +
          ":1:1: expected a mapping at the top, got 'user0:x:0:0::/home/user:/bin/sh user1:x:'... (1719 "
          "characters)\n" +
          file + ":1:1: key 'vehicle': missing required key\n" + file +
          ":1:1: key 'bodies': missing required key\n" + kS +
          ":4:24: key 'spacecraft[0].vehicle': vehicle file '" + file + "' has errors");
  std::remove(file.c_str());
}

TEST(ScenarioErrors, RootJointInitialState) {
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 10\nspacecraft:\n  - name: a\n"
                          "    vehicle: ../../../../vehicles/fct_robot.yaml\n"
                          "    initial: {position_m: [1, 2, 3], attitude_euler_deg: [10, 0, 0]}\n"),
            kS +
                ":6:27: key 'spacecraft[0].initial.position_m': the root joint 'floor' is planar (x, y in "
                "the floor "
                "plane): z must be 0\n" +
                kS +
                ":6:58: key 'spacecraft[0].initial.attitude_euler_deg': the root joint 'floor' is planar "
                "(rotation about z only)");
}

TEST(ScenarioErrors, VehicleFileProblemsAreReportedInTheirOwnFile) {
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 10\nspacecraft:\n  - {name: a, vehicle: nothere.yaml}\n"),
            kS + ":4:24: key 'spacecraft[0].vehicle': cannot read vehicle file '" + kData +
                "/nothere.yaml': " + kData + "/nothere.yaml: cannot open the file");
  EXPECT_EQ(ScenarioError("name: x\nduration_s: 10\nspacecraft:\n  - {name: a, vehicle: bad_vehicle.yaml}\n"),
            kData + "/bad_vehicle.yaml:6:5: key 'bodies[0].mas_kg': unknown key (did you mean 'mass_kg'?)\n" +
                kS + ":4:24: key 'spacecraft[0].vehicle': vehicle file '" + kData +
                "/bad_vehicle.yaml' has errors");
}

// ---- Errors as data: a load's Error carries every diagnostic as fields ----

// The only diagnostic of a load that must fail.
core::Error OnlyDetail(const core::Result<FormationSpec>& r) {
  EXPECT_FALSE(r.ok());
  if (r.ok()) return {};
  EXPECT_EQ(r.error().details.size(), 1u) << r.error().message;
  return r.error().details.empty() ? core::Error{} : r.error().details[0];
}
core::Error OnlyDetail(const core::Result<VehicleSpec>& r) {
  EXPECT_FALSE(r.ok());
  if (r.ok()) return {};
  EXPECT_EQ(r.error().details.size(), 1u) << r.error().message;
  return r.error().details.empty() ? core::Error{} : r.error().details[0];
}
// "FILE:LINE:COL: key 'K': MESSAGE" of one detail: the text the load's message has for it.
std::string Text(const core::Error& e) {
  return fmt::format("{}:{}:{}: key '{}': {}", e.file, e.line, e.column, e.key, e.message);
}

TEST(ErrorsAsData, IscLinkCombinationsAreAtTheirKeys) {
  // What only the link model refuses (LinkParams::Check), reported at the key it names.
  auto r = ParseScenario(kTwo + "isc:\n  - {from: a, to: b, delay_ms: 5, queue_bytes: 4096}\n", kS);
  core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.key, "isc[0].queue_bytes");
  EXPECT_EQ(d.line, 7);
  EXPECT_EQ(d.column, 48);
  EXPECT_EQ(d.message, "queue_bytes needs a data_rate_bps (without one nothing is on the air or waits)");
  EXPECT_EQ(r.error().message, Text(d));
  // 8 x (65536 + 65536) bits at 1 bit/s: 1.05e6 s on the air; at 2 bit/s half that passes.
  const std::string slow =
      "isc:\n  - {from: a, to: b, data_rate_bps: 1, max_bytes: 65536, frame_overhead_bytes: 65536}\n";
  r = ParseScenario(kTwo + slow, kS);
  d = OnlyDetail(r);
  EXPECT_EQ(d.key, "isc[0].data_rate_bps");
  EXPECT_EQ(d.column, 37);
  EXPECT_EQ(d.message,
            "data_rate_bps 1 is too low: a message of max_bytes (65536) would be on the air for 1.05e+06 s "
            "(at most "
            "1e6 s)");
  std::string fast_enough = slow;
  fast_enough.replace(fast_enough.find("data_rate_bps: 1"), 16, "data_rate_bps: 2");
  EXPECT_EQ(ScenarioError(kTwo + fast_enough), "OK");
}

TEST(ErrorsAsData, IscKeysMapOntoTheLinkEntry) {
  EXPECT_EQ(detail::IscKey("delay"), "delay_ms");
  EXPECT_EQ(detail::IscKey("jitter"), "jitter_ms");
  EXPECT_EQ(detail::IscKey("delay_bursts[2].extra"), "delay_bursts[2].extra_ms");
  EXPECT_EQ(detail::IscKey("dropouts[1]"), "dropouts[1]");
  EXPECT_EQ(detail::IscKey("gilbert_elliott.loss_bad"), "gilbert_elliott.loss_bad");
  for (const char* same :
       {"data_rate_bps", "frame_overhead_bytes", "queue_bytes", "max_bytes", "max_rate_hz"})
    EXPECT_EQ(detail::IscKey(same), same);
  EXPECT_EQ(detail::IscKey("jitter_truncation_sigma"), "");  // no scenario key: the entry
  EXPECT_EQ(detail::IscKey("late_after"), "");
}

TEST(ErrorsAsData, ClockDriftIsAtItsKey) {
  auto r = ParseScenario(
      "name: x\nduration_s: 10\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {drift_ppm: 2e6}}\n",
      kS);
  const core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.file, kS);
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(d.column, 55);
  EXPECT_EQ(d.key, "spacecraft[0].clock.drift_ppm");
  EXPECT_EQ(d.message, "clock: drift_ppm must be within +-10000 (got 2000000)");
  EXPECT_TRUE(d.details.empty());
  EXPECT_EQ(r.error().message, Text(d));
  // The list itself is about no one key or place.
  EXPECT_EQ(r.error().key, "");
  EXPECT_EQ(r.error().file, "");
  EXPECT_EQ(r.error().line, 0);
}

TEST(ErrorsAsData, ClockJitterIsAtItsKey) {
  auto r = ParseScenario(
      "name: x\nduration_s: 10\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {jitter_us: 20}}\n",
      kS);
  const core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.key, "spacecraft[0].clock.jitter_us");
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(d.column, 55);
  EXPECT_EQ(d.message, "clock: jitter rms must be in [0, tick/64] = [0, 15625 ns] (got 20000 ns)");
  EXPECT_EQ(r.error().message, Text(d));
}

TEST(Scenario, AClockOnItsHostIsReadWrittenAndReadBack) {
  auto s = ParseScenario(
      "name: x\nduration_s: 10\ntiming: {timing: local}\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {drift_ppm: 50, source: host, timebase: monotonic_raw, "
      "ntp_compensation: true}}\n"
      "  - {name: b, vehicle: probe.yaml}\n",
      kS);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const sclk::HostSource& h = s->spacecraft[0].clock.host;
  EXPECT_TRUE(h.on);
  EXPECT_EQ(h.timebase, sclk::HostTimebase::kMonotonicRaw);
  EXPECT_TRUE(h.ntp_compensation);
  EXPECT_FALSE(s->spacecraft[1].clock.host.on);
  const std::string text = WriteResolved(*s);
  EXPECT_NE(text.find("      source: host\n      timebase: monotonic_raw\n      ntp_compensation: true\n"),
            std::string::npos)
      << text;
  auto back = ParseScenario(text, "/tmp/elsewhere/scenario.resolved.yaml");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(*back == *s);
  // A synthetic clock writes none of the host keys (resolved files of existing scenarios unchanged).
  EXPECT_EQ(text.find("source:"), text.rfind("source:"));
}

TEST(ErrorsAsData, HostClockKeysAreCheckedAtTheirKeys) {
  auto r = ParseScenario(
      "name: x\nduration_s: 10\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {timebase: realtime}}\n",
      kS);
  core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.key, "spacecraft[0].clock.timebase");
  EXPECT_EQ(d.message, "applies only to a clock with source: host");
  r = ParseScenario(
      "name: x\nduration_s: 10\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {source: host, ntp_compensation: true}}\n",
      kS);
  d = OnlyDetail(r);
  EXPECT_EQ(d.key, "spacecraft[0].clock.ntp_compensation");
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(
      d.message,
      "needs timebase: monotonic_raw (the kernel already slews CLOCK_MONOTONIC and CLOCK_REALTIME by NTP's "
      "frequency correction)");
  r = ParseScenario(
      "name: x\nduration_s: 10\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml, clock: {source: atomic}}\n",
      kS);
  d = OnlyDetail(r);
  EXPECT_EQ(d.key, "spacecraft[0].clock.source");
}

// A clock step before time 0 and the tick are refused by the scenario's own reading (at_s >= 0) or
// set by no key, so no file reaches Sclk::Create with them: their mapping is checked directly.
TEST(ErrorsAsData, ClockKeysMapOntoTheClockMapping) {
  EXPECT_EQ(detail::ClockKey("drift_ppm"), "drift_ppm");
  EXPECT_EQ(detail::ClockKey("jitter_rms"), "jitter_us");
  EXPECT_EQ(detail::ClockKey("offset"), "offset_ms");
  EXPECT_EQ(detail::ClockKey("steps[1].at"), "steps[1].at_s");
  EXPECT_EQ(detail::ClockKey("steps[1].delta"), "steps[1].delta_ms");
  EXPECT_EQ(detail::ClockKey("tick"), "");
  auto doc = Document::Parse("clock: {offset_ms: 1, steps: [{at_s: 1, delta_ms: 2}]}\n", "c.yaml");
  ASSERT_TRUE(doc.ok());
  const View c = doc->root().Get("clock");
  EXPECT_EQ(c.Find(detail::ClockKey("steps[0].at")).path(), "clock.steps[0].at_s");
  EXPECT_EQ(c.Find(detail::ClockKey("steps[0].at")).location(), "c.yaml:1:38");
  EXPECT_EQ(c.Find(detail::ClockKey("steps[3].at")).path(), "clock.steps");  // the nearest present
  EXPECT_EQ(c.Find(detail::ClockKey("tick")).path(), "clock");
}

TEST(ErrorsAsData, FaultFactorIsAtItsKey) {
  auto r = ParseScenario(
      kTwo + "faults:\n  - {at_s: 1, spacecraft: a, device: thruster, kind: thrust_degraded, factor: 2}\n",
      kS);
  core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.key, "faults[0].factor");
  EXPECT_EQ(d.line, 7);
  EXPECT_EQ(d.column, 79);
  EXPECT_EQ(d.message, "thruster 'thruster': fault thrust_degraded factor must be in [0, 1] (got 2)");
  r = ParseScenario(
      kTwo + "faults:\n  - {at_s: 1, spacecraft: a, device: gyro, kind: noise_increase, factor: -1}\n", kS);
  d = OnlyDetail(r);
  EXPECT_EQ(d.key, "faults[0].factor");
  EXPECT_EQ(d.line, 7);
  EXPECT_EQ(d.column, 74);
  EXPECT_EQ(d.message, "gyro 'gyro': fault noise_increase factor must be >= 0 (got -1)");
  EXPECT_EQ(r.error().message, Text(d));
}

// A fault's value is a finite number by the reader's rules, and its window and kind are checked by
// the scenario first: their mapping is checked directly.
TEST(ErrorsAsData, FaultKeysMapOntoTheFaultEntry) {
  EXPECT_EQ(detail::FaultKey("value"), "value");
  EXPECT_EQ(detail::FaultKey("factor"), "factor");
  EXPECT_EQ(detail::FaultKey("kind"), "kind");
  EXPECT_EQ(detail::FaultKey("start"), "at_s");
  EXPECT_EQ(detail::FaultKey("end"), "until_s");
  EXPECT_EQ(detail::FaultKey("other"), "");
  auto doc = Document::Parse("faults:\n  - {at_s: 1, kind: bias_step, value: [1, 2, 3]}\n", "f.yaml");
  ASSERT_TRUE(doc.ok());
  const View f = doc->root().Get("faults").Items()[0];
  EXPECT_EQ(f.Find(detail::FaultKey("value")).path(), "faults[0].value");
  EXPECT_EQ(f.Find(detail::FaultKey("value")).location(), "f.yaml:2:39");
  EXPECT_EQ(f.Find(detail::FaultKey("end")).path(), "faults[0]");  // no until_s: the entry
}

TEST(ErrorsAsData, DeviceParameterIsAtItsKey) {
  auto r = ParseVehicle(kBusImu + "  - {name: g, kind: gyro, node: imu, noise: {arw_deg_per_rth: -1}}\n",
                        "v.yaml");
  core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.file, "v.yaml");
  EXPECT_EQ(d.line, 9);
  EXPECT_EQ(d.column, 63);
  EXPECT_EQ(d.key, "devices[0].noise.arw_deg_per_rth");
  EXPECT_EQ(d.message, "gyro 'g': noise.arw_deg_per_rth must be >= 0 (got -1)");
  EXPECT_EQ(r.error().message, Text(d));
}

TEST(ErrorsAsData, ImuGyroParameterIsAtItsKey) {
  auto r = ParseVehicle(
      kBusImu + "  - {name: i, kind: imu, node: imu, gyro: {noise: {arw_deg_per_rth: -1}}}\n", "v.yaml");
  const core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.line, 9);
  EXPECT_EQ(d.column, 69);
  EXPECT_EQ(d.key, "devices[0].gyro.noise.arw_deg_per_rth");
  EXPECT_EQ(d.message, "imu: gyro 'i': noise.arw_deg_per_rth must be >= 0 (got -1)");
}

TEST(ErrorsAsData, ImuAccelerometerParameterIsAtItsKey) {
  auto r = ParseVehicle(kBusImu + "  - {name: i, kind: imu, node: imu, accelerometer: {range_m_s2: -1}}\n",
                        "v.yaml");
  const core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.line, 9);
  EXPECT_EQ(d.column, 65);
  EXPECT_EQ(d.key, "devices[0].accelerometer.range_m_s2");
  EXPECT_EQ(d.message, "imu: accelerometer 'i': range_m_s2 must be >= 0 (got -1)");
}

// The config's members are checked by the reader before any Create (nodes, rates): their mapping is
// checked directly.
TEST(ErrorsAsData, DeviceConfigKeysMapOntoTheEntry) {
  auto doc =
      Document::Parse("d: {name: g, node: imu, rate_hz: 100}\ne: {name: g, rate_divider: 4}\n", "d.yaml");
  ASSERT_TRUE(doc.ok());
  const View d = doc->root().Get("d"), e = doc->root().Get("e");
  EXPECT_EQ(detail::EntryKey(d, "config.node"), "node");
  EXPECT_EQ(detail::EntryKey(d, "config.rate.divider"), "rate_hz");
  EXPECT_EQ(detail::EntryKey(e, "config.rate.divider"), "rate_divider");
  EXPECT_EQ(detail::EntryKey(e, "config.rate.phase"), "rate_phase");
  EXPECT_EQ(detail::EntryKey(e, "config.spacecraft_id"), "");
  EXPECT_EQ(detail::EntryKey(e, "noise.arw_deg_per_rth"), "noise.arw_deg_per_rth");
  EXPECT_EQ(d.Find(detail::EntryKey(d, "config.rate.divider")).location(), "d.yaml:1:34");
  EXPECT_EQ(e.Find(detail::EntryKey(e, "config.rate.phase")).path(), "e");  // absent: the entry
}

TEST(ErrorsAsData, BodyCycleIsAtTheParentOfItsFirstBody) {
  auto r = ParseVehicle(kBus +
                            "  - name: a\n    parent: b\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                            "  - name: b\n    parent: a\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n",
                        "v.yaml");
  const core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.file, "v.yaml");
  EXPECT_EQ(d.line, 7);
  EXPECT_EQ(d.column, 13);
  EXPECT_EQ(d.key, "bodies[1].parent");
  EXPECT_EQ(d.message, "bodies form a cycle: a -> b -> a");
  EXPECT_EQ(r.error().message, Text(d));
}

TEST(ErrorsAsData, BodyMassAndSecondRootAreAtTheirKeys) {
  auto r = ParseVehicle("vehicle: v\nbodies:\n  - name: bus\n    mass_kg: -1\n    inertia_kg_m2: [1, 1, 1]\n",
                        "v.yaml");
  core::Error d = OnlyDetail(r);
  EXPECT_EQ(d.key, "bodies[0].mass_kg");
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(d.column, 14);
  EXPECT_EQ(d.message, "body 'bus': mass must be positive and finite (got -1)");
  r = ParseVehicle(kBus + "  - name: b2\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n", "v.yaml");
  d = OnlyDetail(r);
  EXPECT_EQ(d.key, "bodies[1]");
  EXPECT_EQ(d.line, 6);
  EXPECT_EQ(d.column, 5);
  EXPECT_EQ(d.message, "bodies 'bus' and 'b2' both attach to ground: a model has exactly one root");
}

// Joint and node refusals of the builder are caught by the vehicle reader's own checks first
// (unknown or misplaced nodes, shapes of the wrong size): their mapping is checked directly.
TEST(ErrorsAsData, JointAndNodeKeysMapOntoTheirEntries) {
  auto doc =
      Document::Parse(kBus +
                          "  - name: arm\n    parent: bus\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                          "    joint: {type: pin, parent_node: hinge}\n"
                          "  - name: flap\n    parent: bus\n    mass_kg: 1\n    inertia_kg_m2: [1, 1, 1]\n"
                          "nodes:\n  - {name: hinge, body: bus}\n",
                      "v.yaml");
  ASSERT_TRUE(doc.ok());
  const View root = doc->root();
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[1].joint.parent_node").path(), "bodies[1].joint.parent_node");
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[1].joint.parent_node").location(), "v.yaml:10:37");
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[1].joint").path(), "bodies[1].joint");
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[2].joint").path(), "bodies[2]");  // no joint mapping
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[1].inertia").path(), "bodies[1].inertia_kg_m2");
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies[2].flex.stiffness").path(), "bodies[2]");
  EXPECT_EQ(detail::ModelErrorAt(root, "nodes[0].body").path(), "nodes[0].body");
  EXPECT_EQ(detail::ModelErrorAt(root, "nodes[0]").location(), "v.yaml:16:5");
  EXPECT_EQ(detail::ModelErrorAt(root, "nodes[4].body").path(), "nodes");
  EXPECT_EQ(detail::ModelErrorAt(root, "bodies").path(), "bodies");
  EXPECT_EQ(detail::ModelErrorAt(root, "").path(), "bodies");
}

TEST(ErrorsAsData, EveryDiagnosticIsADetailInOrder) {
  auto r = ParseScenario(
      "name: x\nduration_s: 10.0005\ntiming: {tick_ms: 2, mode: lock}\nspacecraft:\n"
      "  - {name: a, vehicle: probe.yaml}\n",
      kS);
  ASSERT_FALSE(r.ok());
  const auto& d = r.error().details;
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].key, "duration_s");
  EXPECT_EQ(d[1].key, "timing.tick_ms");
  EXPECT_EQ(d[2].key, "timing.mode");
  EXPECT_EQ(d[2].line, 3);
  EXPECT_EQ(d[2].column, 28);
  EXPECT_EQ(d[2].message, "expected one of lockstep or realtime, got 'lock'");
  EXPECT_EQ(r.error().message, Text(d[0]) + "\n" + Text(d[1]) + "\n" + Text(d[2]));
}

TEST(ErrorsAsData, SyntaxAndMissingFileAreOneDetail) {
  auto r = ParseScenario("name: x\nspacecraft: [\n", kS);
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.error().details.size(), 1u);
  const core::Error& d = r.error().details[0];
  EXPECT_EQ(d.file, kS);
  EXPECT_GT(d.line, 0);
  EXPECT_EQ(r.error().file, kS);
  EXPECT_EQ(r.error().line, d.line);
  EXPECT_EQ(r.error().column, d.column);
  EXPECT_EQ(r.error().message, fmt::format("{}:{}:{}: {}", kS, d.line, d.column, d.message));
  EXPECT_EQ(d.message.rfind("syntax error: ", 0), 0u) << d.message;
  auto m = LoadScenario(kData + "/nothere.yaml");
  ASSERT_FALSE(m.ok());
  ASSERT_EQ(m.error().details.size(), 1u);
  EXPECT_EQ(m.error().details[0].file, kData + "/nothere.yaml");
  EXPECT_EQ(m.error().details[0].line, 0);
  EXPECT_EQ(m.error().details[0].message, "cannot open the file");
  EXPECT_EQ(m.error().message, kData + "/nothere.yaml: cannot open the file");
}

}  // namespace
}  // namespace fast::scenario
