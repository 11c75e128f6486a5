# ACC planner (acc_planner): constant-time-gap law, ISO 15622 / 22179 envelope, stop and go.
# set_speed and time_gap can be changed at run time (ros2 param set ...); the node checks them.
acc_planner:
  ros__parameters:
    rate: 50.0                  # [Hz] planner cycle
    set_speed: 27.78            # [m/s] 100 km/h
    time_gap: 1.8               # [s]
    time_gap_options: [1.0, 1.4, 1.8, 2.2]  # [s] ISO 15622: smallest >= 0.8 s, one in 1.5-2.2 s
    standstill_distance: 3.5    # [m]
    k_gap: 0.23                 # [1/s^2]
    k_speed: 0.75               # [1/s]
    k_lead_accel: 0.0           # [-]
    k_cruise: 0.35              # [1/s]
    max_accel: 1.5              # [m/s^2]
    decel_low_speed: 5.0        # [m/s^2] ISO 22179 at <= 5 m/s
    decel_high_speed: 3.5       # [m/s^2] ISO 15622 at >= 20 m/s
    jerk_low_speed: 5.0         # [m/s^3]
    jerk_high_speed: 2.5        # [m/s^3]
    hold_deceleration: 2.0      # [m/s^2]
    standstill_speed: 0.1       # [m/s]
    resume_gap: 1.0             # [m]
    resume_speed: 0.5           # [m/s]
    track_alpha: 0.5            # [-]
    track_beta: 0.1             # [-]
    track_coast_time: 0.5       # [s]
    max_range: 200.0            # [m]
    mass: 1750.0                # [kg] nominal
    wheel_radius: 0.31          # [m]
    rolling_resistance: 0.010   # [-]
    drag_area: 0.70             # [m^2]
    air_density: 1.2            # [kg/m^3]
