name: smoke_follow
description: >
  Short graph check (20 s): follow a lead at 54 km/h that brakes at 3 m/s^2 to 18 km/h and
  holds that speed. Used by the graph smoke test.
duration: 20.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 15.0}
vehicles:
  - id: 1
    gap: 30.5
    speed: [[0, 15.0], [5, 15.0], [8.33, 5.0], [20, 5.0]]
acc: {enabled: true, set_speed: 20.0, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  max_envelope_decel_ratio: 1.0 # [-]
  max_envelope_jerk_ratio: 1.0  # [-]
  max_takeover_time: 0.0        # [s]
