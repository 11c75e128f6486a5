name: full_speed_acc
description: >
  Full-speed-range ACC: follow a lead car at 100 km/h; the lead brakes at 3 m/s^2 to a
  standstill, waits 8 s and drives off again to 50 km/h.
duration: 60.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 27.78}
vehicles:
  - id: 1
    gap: 52.0
    speed: [[0, 27.78], [12, 27.78], [21.26, 0.0], [29.26, 0.0], [36.2, 13.89], [60, 13.89]]
acc: {enabled: true, set_speed: 27.78, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  max_decel: 5.0                # [m/s^2]
  max_envelope_decel_ratio: 1.0 # [-] ISO 15622 D(v), 2 s average
  max_envelope_jerk_ratio: 1.0  # [-] ISO 15622 J(v), 1 s average
  min_standstill_gap: 2.0       # [m] ISO 22179 2-5 m
  max_standstill_gap: 5.0       # [m]
  max_hold_drift: 0.05          # [m]
  max_resume_time: 2.5          # [s]
  max_takeover_time: 0.0        # [s]
