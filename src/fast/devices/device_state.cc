#include "fast/devices/device_state.h"

#include <span>
#include <string>
#include <type_traits>

namespace fast::devices {

// The samples go to checkpoints as their bytes: no padding in them.
static_assert(sizeof(GyroSample) == 5 * 8 && sizeof(AccelerometerSample) == 5 * 8 &&
              sizeof(ImuSample) == 8 * 8 && sizeof(StarTrackerSample) == 6 * 8 &&
              sizeof(RelativeSensorSample) == 9 * 8 && sizeof(OpticalMetrologySample) == 3 * 8 &&
              sizeof(ReactionWheelSample) == 5 * 8 && sizeof(ThrusterSample) == 4 * 8);

namespace {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};

void PutVec(core::StateWriter& w, const math::Vec3& v) {
  for (int i = 0; i < 3; ++i) w.Put(v[i]);
}
void GetVec(core::StateReader& r, math::Vec3& v) {
  for (int i = 0; i < 3; ++i) v[i] = r.Get<double>();
}
void PutTriad(core::StateWriter& w, const TriadState& s) {
  PutVec(w, s.gm_bias);
  PutVec(w, s.rw_bias);
  w.Put<std::uint8_t>(s.started ? 1 : 0);
}
void GetTriad(core::StateReader& r, TriadState& s) {
  GetVec(r, s.gm_bias);
  GetVec(r, s.rw_bias);
  s.started = r.Get<std::uint8_t>() != 0;
}

}  // namespace

const char* KindName(const DeviceKindState& s) {
  return std::visit(Overloaded{
                        [](const NoState&) { return "device without state"; },
                        [](const GyroState&) { return "gyro"; },
                        [](const AccelerometerState&) { return "accelerometer"; },
                        [](const ImuState&) { return "imu"; },
                        [](const StarTrackerState&) { return "star tracker"; },
                        [](const RelativeSensorState&) { return "relative sensor"; },
                        [](const OpticalMetrologyState&) { return "optical metrology"; },
                        [](const ReactionWheelState&) { return "reaction wheel"; },
                        [](const ThrusterState&) { return "thruster"; },
                        [](const ValuesState&) { return "values"; },
                    },
                    s);
}

void SaveKindState(core::StateWriter& w, const DeviceKindState& s) {
  std::visit(Overloaded{
                 [](const NoState&) {},
                 [&](const GyroState& g) {
                   PutTriad(w, g.triad);
                   w.Put(g.sample);
                 },
                 [&](const AccelerometerState& a) {
                   PutTriad(w, a.triad);
                   w.Put(a.sample);
                 },
                 [&](const ImuState& i) {
                   SaveFaultState(w, i.accelerometer_faults);
                   PutTriad(w, i.gyro);
                   PutTriad(w, i.accelerometer);
                   w.Put(i.sample);
                 },
                 [&](const StarTrackerState& t) { w.Put(t.sample); },
                 [&](const RelativeSensorState& t) { w.Put(t.sample); },
                 [&](const OpticalMetrologyState& t) { w.Put(t.sample); },
                 [&](const ReactionWheelState& rw) {
                   w.Put(rw.command);
                   w.Put(rw.applied);
                   w.Put<std::uint8_t>(rw.motor_failed ? 1 : 0);
                   w.Put(rw.friction_factor);
                   w.Put(rw.sample);
                 },
                 [&](const ThrusterState& t) {
                   w.Put(t.open_ns);
                   w.Put(t.close_ns);
                   w.Put(t.duty);
                   w.Put(t.sample);
                 },
                 [&](const ValuesState& v) { w.PutVector(v.values); },
             },
             s);
}

void LoadKindState(core::StateReader& r, DeviceKindState& s, std::string_view who) {
  std::visit(
      Overloaded{
          [](NoState&) {},
          [&](GyroState& g) {
            GetTriad(r, g.triad);
            r.Get(g.sample);
          },
          [&](AccelerometerState& a) {
            GetTriad(r, a.triad);
            r.Get(a.sample);
          },
          [&](ImuState& i) {
            LoadFaultState(r, i.accelerometer_faults, who);
            GetTriad(r, i.gyro);
            GetTriad(r, i.accelerometer);
            r.Get(i.sample);
          },
          [&](StarTrackerState& t) { r.Get(t.sample); },
          [&](RelativeSensorState& t) { r.Get(t.sample); },
          [&](OpticalMetrologyState& t) { r.Get(t.sample); },
          [&](ReactionWheelState& rw) {
            r.Get(rw.command);
            r.Get(rw.applied);
            rw.motor_failed = r.Get<std::uint8_t>() != 0;
            r.Get(rw.friction_factor);
            r.Get(rw.sample);
          },
          [&](ThrusterState& t) {
            r.Get(t.open_ns);
            r.Get(t.close_ns);
            r.Get(t.duty);
            r.Get(t.sample);
          },
          [&](ValuesState& v) { r.GetSpan(std::span<double>(v.values), std::string(who) + " values"); },
      },
      s);
}

}  // namespace fast::devices
