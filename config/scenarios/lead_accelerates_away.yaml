name: lead_accelerates_away
description: >
  Following a lead at 54 km/h; the lead accelerates at 2 m/s^2 to 120 km/h and pulls away. The
  ego follows as its 1.5 m/s^2 drive limit allows, then holds its 100 km/h set speed once the
  lead is faster than that.
duration: 35.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 15.0}
vehicles:
  - id: 1
    gap: 30.5
    speed: [[0, 15.0], [3, 15.0], [12.17, 33.33], [35, 33.33]]
acc: {enabled: true, set_speed: 27.78, time_gap: 1.8}
limits:
  min_gap: 20.0                 # [m]
  min_end_speed: 27.28          # [m/s] set speed - 0.5
  max_end_speed: 28.28          # [m/s] set speed + 0.5
  max_speed_error: 0.5          # [m/s] steady cruise at the set speed
  max_takeover_time: 0.0        # [s]
