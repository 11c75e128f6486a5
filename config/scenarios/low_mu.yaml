name: low_mu
description: >
  Snow (mu 0.3): following at 80 km/h, the lead brakes at 2 m/s^2 to a standstill. The road
  gives at most ~2.9 m/s^2, less than the ACC envelope; the inverse model assumes a dry road,
  so ABS in the HCU keeps the wheels from locking. Stop and hold behind the lead.
duration: 25.0
road: {mu: 0.3, grade: 0.0}
ego: {speed: 22.22}
vehicles:
  - id: 1
    gap: 43.5
    speed: [[0, 22.22], [3, 22.22], [14.11, 0.0], [25, 0.0]]
acc: {enabled: true, set_speed: 22.22, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  max_decel: 3.0                # [m/s^2] what mu 0.3 can give
  min_standstill_gap: 2.0       # [m]
  max_standstill_gap: 5.0       # [m]
  max_hold_drift: 0.05          # [m]
