# expect: FILE:12:13: key 'spacecraft': expected at least one spacecraft
# Broken in one way: an empty spacecraft list.
name: broken
duration_s: 1
seed: 11
environment: {kind: uniform}
timing:
  mode: lockstep
  timing: local
  rti_rate_hz: 100
  pps: {enabled: true, period_s: 1}
spacecraft: []
telemetry: {rate_hz: 100}
