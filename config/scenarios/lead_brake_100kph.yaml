name: lead_brake_100kph
description: >
  Following at 100 km/h with the 1.8 s gap; the lead brakes at 3 m/s^2 to a standstill (ISO
  15622's worst case for ACC alone: 3 m/s^2 is within the 3.5 m/s^2 envelope, so ACC must
  manage it without a takeover request), stop and hold behind it.
duration: 24.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 27.78}
vehicles:
  - id: 1
    gap: 53.5                  # d_0 + tau v = 3.5 + 1.8 x 27.78
    speed: [[0, 27.78], [4, 27.78], [13.26, 0.0], [24, 0.0]]
acc: {enabled: true, set_speed: 27.78, time_gap: 1.8}
limits:
  min_gap: 2.0                  # [m]
  min_ttc: 2.5                  # [s] (lowest in the final roll-up to the stop point at <= 3 m/s)
  max_envelope_decel_ratio: 1.0 # [-] 2 s average deceleration within ISO D(v)
  max_envelope_jerk_ratio: 1.0  # [-] 1 s average jerk within ISO J(v)
  min_standstill_gap: 2.0       # [m] ISO 22179 2-5 m
  max_standstill_gap: 5.0       # [m]
  max_hold_drift: 0.05          # [m]
  max_takeover_time: 0.0        # [s] ACC has the authority: no takeover request
