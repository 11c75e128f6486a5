name: urban_highway_drive
description: >
  A 10-minute drive behind a lead car: urban traffic at 30-50 km/h with eight stops (braking
  at 2 m/s^2, 10 s at standstill, driving off at 1.8 m/s^2), a highway stretch at 80-110 km/h
  with slow-downs at 1.5 and 2.5 m/s^2, a jam at the exit (3 m/s^2 to a stop from 110 km/h),
  and urban traffic again. ACC at 120 km/h, 1.8 s; the actuator's quietness and energy over a
  long mixed drive (ebooster_tools.actuator_metrics).
duration: 610.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 13.89}
vehicles:
  - id: 1
    gap: 30.0
    speed: [[0.0, 13.89], [20.0, 13.89], [26.95, 0.0], [36.95, 0.0], [44.67, 13.89],
            [64.67, 8.33], [68.84, 0.0], [78.84, 0.0], [83.47, 8.33], [103.47, 13.89],
            [110.42, 0.0], [120.42, 0.0], [128.14, 13.89], [148.14, 11.11], [153.69, 0.0],
            [163.69, 0.0], [169.86, 11.11], [189.86, 13.89], [196.81, 0.0], [206.81, 0.0],
            [214.53, 13.89], [228.42, 27.78], [288.42, 27.78], [292.13, 22.22],
            [322.13, 22.22], [324.35, 16.67], [344.35, 16.67], [358.24, 30.56],
            [408.24, 30.56], [418.43, 0.0], [430.43, 0.0], [437.38, 13.89], [457.38, 13.89],
            [464.33, 0.0], [474.33, 0.0], [482.05, 13.89], [502.05, 8.33], [506.22, 0.0],
            [516.22, 0.0], [520.85, 8.33], [540.85, 13.89], [547.8, 0.0], [557.8, 0.0],
            [565.52, 13.89], [585.52, 13.89], [592.47, 0.0], [610.0, 0.0]]
acc: {enabled: true, set_speed: 33.33, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  min_time_gap: 0.8             # [s] ISO 15622 smallest selectable gap
  max_envelope_decel_ratio: 1.0 # [-] ISO 15622 D(v), 2 s average
  max_envelope_jerk_ratio: 1.0  # [-] ISO 15622 J(v), 1 s average
  min_standstill_gap: 2.0       # [m] ISO 22179 2-5 m
  max_standstill_gap: 5.0       # [m]
  max_hold_drift: 0.05          # [m]
  max_resume_time: 2.5          # [s]
  max_takeover_time: 0.0        # [s]
