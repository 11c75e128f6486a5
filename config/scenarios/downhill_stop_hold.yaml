name: downhill_stop_hold
description: >
  8 % downhill (atan 0.08 = 0.0798 rad): following at 60 km/h, the lead brakes at 2.5 m/s^2 to a
  stop; the ego stops behind it and holds the car on the slope for 12 s (brake pressure held
  against 1.4 kN of downhill force), then follows the lead as it drives off.
duration: 30.0
road: {mu: 1.0, grade: -0.0798}
ego: {speed: 16.67}
vehicles:
  - id: 1
    gap: 33.5
    speed: [[0, 16.67], [3, 16.67], [9.67, 0.0], [22, 0.0], [27.33, 8.0], [30, 8.0]]
acc: {enabled: true, set_speed: 16.67, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  max_envelope_decel_ratio: 1.0
  max_envelope_jerk_ratio: 1.0
  min_standstill_gap: 2.0       # [m]
  max_standstill_gap: 5.0       # [m]
  max_hold_drift: 0.05          # [m] held on the slope
  max_resume_time: 2.5          # [s]
  max_takeover_time: 0.0        # [s]
