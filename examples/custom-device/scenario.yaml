# The custom-device example's scenario: two spacecraft of the sun_probe vehicle spinning about
# their body y axes in deep space, each on its own drifting SCLK (local timing, PPS-disciplined),
# with faults on the user's sun sensor. custom_device_demo checks the run against the analytic motion.
name: custom-device
duration_s: 10
seed: 20240611
environment: {kind: none}
timing:
  mode: lockstep
  timing: local                    # each spacecraft ticks on its own SCLK
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: probe1
    vehicle: vehicle.yaml
    initial: {angular_rate_rad_s: [0, 0.13962634015954636, 0]}    # 8 deg/s
    clock: {offset_ms: 5, drift_ppm: 100}
  - name: probe2
    vehicle: vehicle.yaml
    initial: {angular_rate_rad_s: [0, -0.12217304763960307, 0]}   # -7 deg/s
    clock: {drift_ppm: -50}
    devices:
      gyro: {noise: {arw_deg_per_rth: 0.1}}
faults:
  - {spacecraft: probe1, device: fss, kind: dropout, at_s: 2, until_s: 3}
  - {spacecraft: probe1, device: fss, kind: bias_step, at_s: 5, value: [0.008726646259971648, 0, 0]}   # 0.5 deg on alpha
  - {spacecraft: probe2, device: fss, kind: noise_increase, at_s: 6, factor: 4}
