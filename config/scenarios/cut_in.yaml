name: cut_in
description: >
  Cruising at 90 km/h behind a far lead (80 m); at t = 6 s a car at 83 km/h cuts in 25 m ahead
  (a 1.0 s gap). The ACC takes the new target at once and falls back to its 1.8 s gap without
  hard braking.
duration: 30.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
vehicles:
  - id: 1
    gap: 80.0
    speed: [[0, 25.0], [30, 25.0]]
  - id: 2                       # in the next lane until t = 6 s, then 25 m ahead of the ego
    gap: 37.0                   # 25 m + 6 s x (25 - 23) m/s
    speed: [[0, 23.0], [30, 23.0]]
    in_lane: [6.0, 31.0]
acc: {enabled: true, set_speed: 25.0, time_gap: 1.8}
limits:
  min_gap: 15.0                 # [m]
  min_time_gap: 0.9             # [s] the cut-in's own 1.0 s, less what it closes
  min_ttc: 5.0                  # [s]
  max_envelope_decel_ratio: 1.0
  max_envelope_jerk_ratio: 1.0
  max_decel: 2.5                # [m/s^2] a 2 m/s closing speed needs no hard braking
  max_takeover_time: 0.0        # [s]
