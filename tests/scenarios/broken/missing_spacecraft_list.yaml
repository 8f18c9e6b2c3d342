# expect: FILE:3:1: key 'spacecraft': missing required key
# Broken in one way: no spacecraft list at all.
name: broken
duration_s: 1
seed: 11
environment: {kind: uniform}
timing:
  mode: lockstep
  timing: local
  rti_rate_hz: 100
  pps: {enabled: true, period_s: 1}
telemetry: {rate_hz: 100}
