#include "sun_sensor_kind.h"

#include <memory>

#include "fast/scenario/device_spec.h"
#include "sun_sensor.h"

namespace example {

namespace sc = fast::scenario;

fast::core::Status RegisterSunSensorKind() {
  return sc::RegisterDeviceKind(kSunSensorKind, [](const sc::View& e) -> fast::core::Result<sc::DeviceMaker> {
    // The kind's own keys; an absent key keeps the default, a bad one is reported at its position.
    SunSensorParams p;
    e.Read("sun_direction_W", p.sun_direction_W);
    e.Read("fov_half_angle_deg", p.fov_half_angle_deg);
    e.Read("noise_deg", p.noise_deg);
    if (auto b = e.Get("bias_deg").Vector(2)) p.bias_deg = {(*b)[0], (*b)[1]};
    // Called at load (a.system == nullptr: validation against the vehicle's model) and by
    // CreateDevices for each spacecraft.
    return sc::DeviceMaker(
        [p](const sc::DeviceMakeArgs& a) -> fast::core::Result<std::shared_ptr<fast::devices::Device>> {
          SunSensorParams q = p;
          q.config = a.config;  // name, node, ids, rate, run seed
          auto d = SunSensor::Create(a.model, q);
          if (!d.ok()) return d.error();
          return std::shared_ptr<fast::devices::Device>(std::move(d).value());
        });
  });
}

}  // namespace example
