# ACC planner (acc_planner): constant-time-gap law, ISO 15622 / 22179 envelope, stop and go.
# set_speed and time_gap can be changed at run time (ros2 param set ...); the node checks them
# as a whole set (time_gap must be one of time_gap_options). See src/acc_planner/README.md.
# The vehicle values are the planner's NOMINAL model (not config/plant.yaml).
acc_planner:
  ros__parameters:
    rate: 50.0                  # [Hz] planner cycle
    set_speed: 27.78            # [m/s] 100 km/h (range 0..41.67 m/s = 150 km/h)
    time_gap: 1.8               # [s]
    time_gap_options: [1.0, 1.4, 1.8, 2.2]  # [s] ISO 15622: smallest >= 0.8 s, one in 1.5-2.2 s
    standstill_distance: 3.5    # [m] ISO 22179 asks for 2-5 m at standstill
    k_gap: 0.23                 # [1/s^2] gap-error poles -0.25 / -0.91 1/s at tau = 1.8 s
    k_speed: 0.75               # [1/s]
    k_lead_accel: 0.3           # [-] part of the lead's acceleration fed forward
    lead_accel_time_constant: 0.5  # [s] low-pass of the (differentiated) lead acceleration
    k_cruise: 0.35              # [1/s]
    max_accel: 1.5              # [m/s^2]
    # The envelope of the command. ISO 15622 / 22179 bound the vehicle's deceleration (2 s
    # average) and jerk (1 s average): 5 m/s^2, 5 m/s^3 at <= 5 m/s; 3.5 m/s^2, 2.5 m/s^3 at
    # >= 20 m/s. The jerk limits keep 12 % in hand for the actuator's overshoot of a ramp.
    decel_low_speed: 5.0        # [m/s^2] ISO 22179 at <= 5 m/s
    decel_high_speed: 3.5       # [m/s^2] ISO 15622 at >= 20 m/s
    jerk_low_speed: 2.2         # [m/s^3] ISO: 5.0; comfort 2.5 in both directions (a passenger
                                #     feels a release as a lurch), with the same 12 % margin
    jerk_high_speed: 2.2        # [m/s^3] ISO: 2.5
    stop_decel: 1.0             # [m/s^2] comfort profile of the final stop at d_0
    k_stop: 1.0                 # [1/s]
    approach_speed: 3.0         # [m/s] roll up to the stop point at most this fast
    stop_jerk: 1.0              # [m/s^3] comfort stop: deceleration <= sqrt(2 j v), ~0.45 m/s^2 at
                                #     the 0.1 m/s standstill speed (comfort 2.5 m/s^3, margin)
    gap_accel_max: 0.6          # [m/s^2] close a large gap at most ~0.8 m/s faster than the lead
    gap_decel_max: 1.0          # [m/s^2] drop back from a cut-in at ~1.3 m/s (a_safe keeps d_0)
    approach_factor: 1.2        # [-] far approach: brake 1.2 x the kinematic need, not at the limit
    safe_decel_min: 1.0         # [m/s^2] the kinematic backstop a_safe binds above this need
    hold_deceleration: 2.0      # [m/s^2] the inverse model holds >= its hold_pressure too
    standstill_speed: 0.1       # [m/s]
    resume_gap: 0.5             # [m]
    resume_speed: 0.5           # [m/s]
    resume_exit_speed: 2.0      # [m/s]
    takeover_margin: 1.0        # [m]
    takeover_hold_time: 1.0     # [s]
    lost_hold_time: 3.0         # [s] after losing a followed lead: hold the speed, then cruise
    tracker:
      # Gains of the steady-state Kalman filter of [range, range rate] (constant-velocity model,
      # white relative acceleration sigma_a = 3 m/s^2: a lead's braking onset, Bar-Shalom, Li,
      # Kirubarajan 2001, ch. 6) measured by both radar channels of config/plant.yaml's sensors
      # (range 0.10 m, range rate 0.05 m/s 1-sigma, T = 0.05 s): K = [[0.0245, 0.0266],
      # [0.0066 1/s, 0.908]] (scipy.linalg.solve_discrete_are). The Doppler rate is 30x better
      # than a differenced range (0.1 m x sqrt(2) / 0.05 s = 2.8 m/s), so the rate comes from
      # it and the range is mostly the integrated rate. In this tracker's form (range gain
      # alpha, rate gain beta / T on the range residual, then rate_blend on the measured rate):
      # alpha = K_rr, rate_blend = K_vv, beta = K_vr T / (1 - K_vv); K_rv (~0.03) has no place.
      # Measured (tests/test_tracker_tuning.py; before: alpha-beta 0.5 / 0.1 / 0.5): on a steady
      # target rate noise 0.046 m/s (0.113), range 0.017 m (0.060); a lead braking at 5 m/s^2:
      # the rate's mean error over the first second 0.02 m/s (0.18), the range's largest 0.24 m
      # (0.13). full_speed_acc's ACC command, 2 Hz high-pass while braking (13-20 s): std 0.032
      # m/s^2 (0.063), peak-to-peak 0.17 m/s^2 (0.35).
      alpha: 0.0245             # [-]
      beta: 0.0036              # [-]
      rate_blend: 0.91          # [-]
      coast_time: 0.5           # [s] 10 radar samples
      confirm_samples: 2        # [-] 0.1 s at 20 Hz
      cut_in_margin: 5.0        # [m]
      max_range: 200.0          # [m]
    mass: 1750.0                # [kg] nominal
    wheel_radius: 0.31          # [m]
    rolling_resistance: 0.010   # [-]
    drag_area: 0.70             # [m^2]
    air_density: 1.2            # [kg/m^3]
