name: approach_slow_lead
description: >
  Cruising at 120 km/h; a lead at 60 km/h, 250 m ahead, comes into radar range (200 m) after
  3 s. The ACC acquires it and settles at 1.8 s behind it without overshooting the gap.
duration: 40.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 33.33}
vehicles:
  - id: 1
    gap: 250.0
    speed: [[0, 16.67], [40, 16.67]]
acc: {enabled: true, set_speed: 33.33, time_gap: 1.8}
limits:
  min_gap: 25.0                 # [m]
  min_time_gap: 1.5             # [s] no undershoot of the 1.8 s gap below 1.5 s
  max_envelope_decel_ratio: 1.0
  max_envelope_jerk_ratio: 1.0
  max_gap_error: 1.5            # [m] steady following (last 5 s)
  max_speed_error: 0.5          # [m/s] steady following
  max_takeover_time: 0.0        # [s]
