# expect: FILE:4:13: key 'duration_s': expected at most 9e+09 s (simulated time counts nanoseconds in 64 bits), got 1e10
# Broken in one way: a duration simulated time cannot hold (64-bit nanoseconds reach 292 years);
# it used to overflow (undefined behaviour) and be reported as not a whole number of ms.
duration_s: 1e10
name: broken
spacecraft:
  - name: robot1
    vehicle: ../../../vehicles/fct_robot.yaml
