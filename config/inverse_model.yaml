# Inverse brake model (ebooster_control): the NOMINAL vehicle it inverts eq. (8)-(12) with, and
# the arbitration of braking requests. Nominal values are what a calibration engineer would
# enter: curb-weight-plus-driver mass (the plant carries 1800 kg), pad mu from the data sheet.
# The estimation section learns what these miss (mass and pad mu together) while braking.
# Sources: [B] Breuer & Bill, Brake Technology Handbook (SAE, 2008); [L] Ljung & Soederstroem,
# Theory and Practice of Recursive Identification (MIT Press, 1983), RLS with forgetting.
inverse_model:
  ros__parameters:
    default_grade: 0.0          # [rad] until /vehicle/state arrives
    use_measured_grade: true
    feedback:                   # deceleration feedback on top of eq. (12), see inverse_model.py
      integral_gain: 8.0        # [1/s] ~8 rad/s loop (brake lag ~0.1 s: ~45 deg margin)
      max_correction: 3.0       # [m/s^2]
      min_deceleration: 0.3     # [m/s^2] below: rolling resistance and drag dominate
      measurement_time_constant: 0.05  # [s] accelerometer low-pass
      reference_lag: 0.03       # [s] residual lag of the nominal brake (tuned offline)
      slip_freeze: 0.08         # [-] tyres peak near 0.1-0.15 slip; ABS acts from ~0.1
      full_correction_deceleration: 2.0  # [m/s^2] lighter requests get d/2.0 of the correction
      dead_band: 0.02           # [m/s^2] soft: errors below it integrate at |e|/(|e|+0.02) of k_I
    estimation:                 # brake effectiveness theta (decel per bar / nominal), inverse_model.py
      enabled: true
      prior_std: 0.15           # [-] payload +40 % and pad mu +-20 % [B]: theta 0.57-1.2, ~3 sigma (0.3: the first
                                #     samples of the first build, still lagging, pulled the target 2 bar up and back)
      measurement_std: 0.05     # [m/s^2] accelerometer ~0.02 (sensor class) + road-load and lag model error
      lag_uncertainty: 0.03     # [s] the 30 ms lag is right to about its own size (60 ms on spread plants)
      forgetting_time: 30.0     # [s] [L] of valid braking: mass is constant while driving, pad mu fades over stops
      min_brake_deceleration: 0.5  # [m/s^2] below, the road-load error (~0.04) would weigh > 10 %
      min_speed: 2.0            # [m/s] the stop itself (tyres unwinding, pads static) is not learned
      onset_time: 0.25          # [s] the first build lags the model by ~0.1 s (measured); drive torque decays (0.25 s)
      max_drive_deceleration: 0.05  # [m/s^2] ~28 N m at the wheels: a decaying drive torque (0.25 s) is not taken for weak brakes
      min_effectiveness: 0.4    # [-] +60 % load with pad mu -30 % (fade) is 0.44; lower is a fault, not a car
      max_effectiveness: 1.6    # [-]
      standstill_relearn_time: 30.0  # [s] a stop that long may have changed the load: variance back to the prior
    vehicle:
      mass: 1720.0              # [kg]
      rotating_mass_factor: 1.03  # [-]
      wheel_radius: 0.31        # [m]
      wheelbase: 2.75           # [m]
      cg_to_front: 1.20         # [m]
      cg_height: 0.55           # [m]
      front_brake_factor: 2.31e-04  # [N m/Pa] 2 x 0.36 x 0.125 m x 25.5 cm^2
      rear_brake_factor: 8.98e-05   # [N m/Pa] 2 x 0.36 x 0.110 m x 11.3 cm^2
      pushout_pressure: 50000.0 # [Pa]
      rolling_resistance: 0.010 # [-]
      drag_area: 0.70           # [m^2]
      air_density: 1.2          # [kg/m^3]
      road_mu: 1.0              # [-]
    arbitration:
      source_timeout: 0.3       # [s] ACC (50 Hz): dropped after 15 missed commands
      timeout_external: 0.5     # [s] external stacks may send at only 10 Hz: 5 missed commands
      timeout_emergency: 0.2    # [s] emergency functions send at >= 50 Hz; then the fallback holds
      max_age: 0.5              # [s]
      max_future: 0.1           # [s]
      max_deceleration: 10.0    # [m/s^2] larger requests are rejected, not clamped
      jerk_external: 10.0       # [m/s^3]
      jerk_acc: 10.0            # [m/s^3] the ACC limits its own jerk to the ISO envelope
      jerk_emergency: 50.0      # [m/s^3]
      release_jerk: 10.0        # [m/s^3]
      command_spread_max: 0.025 # [s] a 50 Hz stream (20 ms) ramps through its steps; slower: held
      fallback_hold_time: 1.0   # [s] hold the last request 1 s after the last source expired
      fallback_jerk: 2.5        # [m/s^3] then ramp out at the ISO comfort jerk
      standstill_speed: 0.1     # [m/s]
      hold_pressure: 1.5e+06    # [Pa] 15 bar holds the car on 8 % with margin
      hold_pressure_rate: 5.0e+05  # [Pa/s] 5 bar/s from the stop's pressure (~0.5 m/s^3 of request
                                   #     while the car still rolls; 15 bar within 2-3 s of a stop)
      shaping_time: 0.03        # [s] x 2 stages: the ACC's command-to-command noise (+-0.03 m/s^2) shaped out, 60 ms lag on a ramp
      allowed_sources: "acc,aeb,external,accel_cmd,cli,replay,scenario"
