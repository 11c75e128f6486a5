# Emergency brake (acc_planner, node emergency_brake): an AEB-style source that may brake beyond
# the ACC envelope (source EMERGENCY on /ebooster/decel_cmd). Started only when a scenario sets
# emergency: {enabled: true}. Thresholds: the staged AEB design of Euro NCAP test descriptions
# (warning ~2.6 s TTC, braking ~1.6 s, full braking ~0.9 s). See src/acc_planner/README.md.
emergency_brake:
  ros__parameters:
    rate: 50.0                  # [Hz]
    ttc_warning: 2.6            # [s]
    ttc_brake: 1.6              # [s]
    ttc_full: 0.9               # [s]
    trigger_decel: 4.0          # [m/s^2] above the ACC's 3.5-5 m/s^2 envelope mid-range
    gain: 1.3                   # [-] 30 % margin on the constant-lead-speed kinematics
    partial_decel: 5.0          # [m/s^2]
    full_decel: 9.0             # [m/s^2] dry road; the inverse model caps by adhesion
    margin: 2.0                 # [m]
    jerk_limit: 30.0            # [m/s^3] fast, but below the inverse model's 50 m/s^3 default
    min_speed: 1.0              # [m/s]
    standstill_speed: 0.1       # [m/s]
    standstill_hold_time: 2.0   # [s] then the ACC (or the driver) holds the car
    release_time: 0.2           # [s]
    tracker:
      alpha: 0.5                # [-]
      beta: 0.1                 # [-]
      rate_blend: 0.5           # [-]
      coast_time: 0.3           # [s] shorter than the ACC: a stale target must not brake hard
      confirm_samples: 2        # [-]
      cut_in_margin: 5.0        # [m]
      max_range: 120.0          # [m]
