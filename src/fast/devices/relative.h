// Sensors of another spacecraft: a relative sensor (range and bearing to a node of
// another spacecraft, with noise and a field of view) and optical metrology (inter-spacecraft
// range along a line of sight at high rate, nanometre-class noise; the TPF-I optics role).
// Both read the other spacecraft through a RelativeStateSource only on their own sample ticks,
// so state is exchanged only when a sensor needs it. All spacecraft share one inertial frame.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "fast/devices/device.h"

namespace fast::devices {

// Pose and velocity of a node of another spacecraft, inertial frame.
struct RemoteNodeState {
  dynamics::Transform T_WN;
  Vec3 v_W = Vec3::Zero();
};

// Serves other spacecraft's node states (spacecraft::RelativeBoard, in process or over HYDRA).
class RelativeStateSource {
 public:
  virtual ~RelativeStateSource() = default;
  // The index of `node` on `spacecraft`, or an Error naming what is missing (at creation).
  virtual core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const = 0;
  // The state at time t; false if unavailable (then the sensor gives no output). No allocation.
  virtual bool Query(std::uint32_t spacecraft, int node, core::SimTime t, RemoteNodeState* out) = 0;
};

// Reads other spacecraft's systems in the same process.
class InProcessSource final : public RelativeStateSource {
 public:
  void Add(std::uint32_t spacecraft, const integrate::MultibodySystem* sys);
  core::Result<int> ResolveNode(std::uint32_t spacecraft, const std::string& node) const override;
  bool Query(std::uint32_t spacecraft, int node, core::SimTime t, RemoteNodeState* out) override;
  long queries() const { return queries_; }
  // Checkpoints: the query count (the systems are the spacecraft's own).
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  const integrate::MultibodySystem* Find(std::uint32_t spacecraft) const;
  std::vector<std::pair<std::uint32_t, const integrate::MultibodySystem*>> systems_;
  long queries_ = 0;
};

// ---- Relative sensor ----
// r = R_WN^T (p_target - p_node) in node axes; output when the angle between r and node +z is
// within the field of view and |r| within max range: range |r| + s_r w1, bearing r/|r| turned by a
// small rotation s_b (w2 e1 + w3 e2) about two axes e1, e2 normal to it.
struct RelativeSensorParams {
  DeviceConfig config;
  std::uint32_t target_spacecraft = 0;
  std::string target_node;
  // A fixed target instead (a beacon of the room or of the ground frame): the sensor measures to
  // target_point_m, inertial frame, and needs no source.
  bool fixed_target = false;
  Vec3 target_point_m = Vec3::Zero();
  double range_noise_m = 0;         // 1 sigma, >= 0
  double bearing_noise_rad = 0;     // 1 sigma per transverse axis, >= 0
  double fov_half_angle_deg = 180;  // cone about node +z, in (0, 180]
  double max_range_m = 0;           // 0: unlimited
};

class RelativeSensor final : public Device {
 public:
  static core::Result<std::shared_ptr<RelativeSensor>> Create(const dynamics::Model& m,
                                                              const RelativeSensorParams& p,
                                                              RelativeStateSource* source);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  // kDropout, kNoiseIncrease (both noises), kBiasStep (value[0]: range bias, m).
  core::Status ScheduleFault(const Fault& f) override;
  const RelativeSensorSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  RelativeSensor(const RelativeSensorParams& p, int node, int target_node, RelativeStateSource* source);
  std::string_view state_code() const override { return "RELS"; }
  DeviceKindState kind_state() const override { return s_; }
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<RelativeSensorState>(s); }
  RelativeSensorParams p_;
  int target_node_;
  double cos_fov_;
  RelativeStateSource* source_;
  RandomStream rng_;
  RelativeSensorState s_;
};

// ---- Optical metrology ----
// The path along the line of sight (node +z): d = (p_target - p_node) . z_W, plus bias and white
// noise; 1 kHz by default (rate divider 1).
struct OpticalMetrologyParams {
  DeviceConfig config;
  std::uint32_t target_spacecraft = 0;
  std::string target_node;
  double noise_nm = 0;  // 1 sigma, >= 0
  double bias_nm = 0;
};

class OpticalMetrology final : public Device {
 public:
  static core::Result<std::shared_ptr<OpticalMetrology>> Create(const dynamics::Model& m,
                                                                const OpticalMetrologyParams& p,
                                                                RelativeStateSource* source);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  // kDropout, kNoiseIncrease, kBiasStep (value[0], m), kSensorStuck (value[0], m).
  core::Status ScheduleFault(const Fault& f) override;
  const OpticalMetrologySample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  OpticalMetrology(const OpticalMetrologyParams& p, int node, int target_node, RelativeStateSource* source);
  std::string_view state_code() const override { return "OPTM"; }
  DeviceKindState kind_state() const override { return s_; }
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<OpticalMetrologyState>(s); }
  OpticalMetrologyParams p_;
  int target_node_;
  RelativeStateSource* source_;
  RandomStream rng_;
  OpticalMetrologyState s_;
};

}  // namespace fast::devices
