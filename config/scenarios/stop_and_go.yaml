name: stop_and_go
description: >
  Stop-and-go traffic: held at standstill behind a stopped lead, which twice drives off to
  50 km/h (2 m/s^2), cruises 3 s, brakes at 2.5 m/s^2 to a stop and waits 8 s. The ego resumes,
  follows at 1.4 s, stops 2-5 m behind it and holds each time.
duration: 51.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 0.0}
vehicles:
  - id: 1
    gap: 4.0
    speed: [[0, 0.0], [2, 0.0], [8.95, 13.89], [11.95, 13.89], [17.5, 0.0], [25.5, 0.0],
            [32.45, 13.89], [35.45, 13.89], [41.0, 0.0], [51.0, 0.0]]
acc: {enabled: true, set_speed: 13.89, time_gap: 1.4}
limits:
  min_gap: 2.0                  # [m]
  min_time_gap: 0.8             # [s] ISO 15622 smallest selectable gap
  max_envelope_decel_ratio: 1.0
  max_envelope_jerk_ratio: 1.0
  min_standstill_gap: 2.0       # [m]
  max_standstill_gap: 5.0       # [m]
  max_resume_time: 2.5          # [s] lead drives off -> ego moves
  max_hold_drift: 0.05          # [m]
  max_takeover_time: 0.0        # [s]
