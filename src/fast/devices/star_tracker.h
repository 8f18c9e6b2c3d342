// Star tracker (and the FCT's celestial sensor): the attitude of its frame (the node frame;
// boresight = node +z) in the inertial frame, with separate cross-boresight and about-boresight
// noise, a fixed alignment bias, an output rate and outage windows (no output).
//   R_WS_measured = R_WN * RotFromVector(bias + [s_c w1, s_c w2, s_a w3])   (node axes)
// w from the device's counter-based stream at sample index = tick.
#pragma once

#include <array>
#include <vector>

#include "fast/devices/device.h"

namespace fast::devices {

struct OutageWindow {
  core::SimTime start, end;  // no output for samples in [start, end)
};

struct StarTrackerParams {
  DeviceConfig config;
  double cross_boresight_noise_arcsec = 0;  // 1 sigma about node x and y, >= 0
  double about_boresight_noise_arcsec = 0;  // 1 sigma about node z (boresight), >= 0
  Vec3 bias_arcsec = Vec3::Zero();          // fixed small rotation of the reported frame, node axes
  std::vector<OutageWindow> outages;        // each start < end
};

class StarTracker final : public Device {
 public:
  static core::Result<std::shared_ptr<StarTracker>> Create(const dynamics::Model& m,
                                                           const StarTrackerParams& p);
  bool Sample(const integrate::MultibodySystem& sys, std::int64_t tick) override;
  // kDropout, kNoiseIncrease (both noises * factor) and kBiasStep (value: rotation vector, rad).
  core::Status ScheduleFault(const Fault& f) override;
  const StarTrackerSample& sample() const { return s_.sample; }
  int telemetry_width() const override;
  void TelemetryNames(std::vector<std::string>& names) const override;
  void Telemetry(double* out) const override;

 private:
  StarTracker(const StarTrackerParams& p, int node);
  std::string_view state_code() const override { return "STRK"; }
  DeviceKindState kind_state() const override { return s_; }
  void TakeKindState(const DeviceKindState& s) override { s_ = std::get<StarTrackerState>(s); }
  StarTrackerParams p_;
  Vec3 sigma_rad_, bias_rad_;
  RandomStream rng_;
  StarTrackerState s_;
};

}  // namespace fast::devices
