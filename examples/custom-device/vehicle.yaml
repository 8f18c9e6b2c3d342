# The custom-device example's vehicle: a 150 kg bus carrying the user's sun sensor (kind sun_sensor,
# registered by the example's program, sun_sensor_kind.cc) and a stock gyro.
vehicle: sun_probe
description: examples/custom-device (a device of one's own, named by a vehicle file)
bodies:
  - name: bus                      # on a free joint to ground (the default)
    mass_kg: 150
    inertia_kg_m2: [40, 50, 60]    # principal axes: a spin about one of them is steady
nodes:
  - name: sun_sensor
    body: bus
    position_m: [0.5, 0, 0.4]      # node axes = body axes: boresight along body +z
  - name: imu
    body: bus
devices:
  - name: fss
    kind: sun_sensor               # the user's kind
    node: sun_sensor
    device_id: 7
    rate_hz: 20
    sun_direction_W: [0, 0, 1]     # towards the Sun, inertial axes
    fov_half_angle_deg: 57
    noise_deg: 0.05                # 1 sigma per angle
  - name: gyro
    kind: gyro                     # a stock kind
    node: imu
    device_id: 8
    rate_hz: 100
    noise: {arw_deg_per_rth: 0.05}
