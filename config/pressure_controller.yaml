# Pressure controller (ebooster_control): its NOMINAL model of the booster, the cascade's gains
# and limits. These are the controller's beliefs, deliberately not the plant's truth
# (config/plant.yaml): K_t -6 %, rotor inertia +10 %, friction -15 % / -22 % (load part),
# PV curve from an end-of-line fit with 7 % more volume and 0.1 mm less dead travel.
pressure_controller:
  ros__parameters:
    features:
      feedforward: true
      friction_compensation: true
      load_compensation: true
      inertia_compensation: true
      gain_scheduling: true
    nominal:
      torque_constant: 0.031     # [N m/A] data-sheet K_t
      gear_ratio: 3.0            # [-] geometry, exact
      screw_lead: 0.006          # [m]
      rotor_inertia: 3.3e-05     # [kg m^2]
      moving_mass: 0.6           # [kg]
      piston_area: 0.0004453     # [m^2] 23.81 mm bore
      coulomb_friction: 30.0     # [N]
      load_friction: 0.07        # [-]
      spring_rate: 3000.0        # [N/m]
      spring_preload: 45.0       # [N]
      # PV curve at the output rod: travel [m] -> MC pressure [Pa] (0..200 bar)
      pv_travel: [0.00140, 0.00292, 0.00410, 0.00577, 0.00721, 0.00801, 0.00876, 0.00926,
                  0.01012, 0.01095, 0.01177, 0.01260, 0.01424, 0.01589, 0.01837, 0.02084,
                  0.02414]
      pv_pressure: [0.0, 1.0e+05, 2.0e+05, 4.0e+05, 7.0e+05, 1.0e+06, 1.5e+06, 2.0e+06,
                    3.0e+06, 4.0e+06, 5.0e+06, 6.0e+06, 8.0e+06, 1.0e+07, 1.3e+07, 1.6e+07,
                    2.0e+07]
    gains:
      pressure_kp: 0.6           # [-] travel = kp * compliance * pressure error (+ I, D)
      pressure_ti: 0.03          # [s]
      pressure_td: 0.0           # [s]
      pressure_trim: 0.003       # [m]
      baseline_compliance_pressure: 3.0e+06  # [Pa] compliance point when not scheduling
      position_kp: 40.0          # [1/s] ~6 Hz position loop
      speed_kp: 0.2              # [A s/rad] ~40 Hz speed loop on the rotor + rod inertia
      speed_ki: 12.0             # [A/rad]
      tracking_time: 0.01        # [s]
      schedule_pressure: [0.0, 1.0e+06, 3.0e+06, 8.0e+06, 1.5e+07]   # [Pa]
      schedule_position: [1.6, 1.3, 1.0, 0.8, 0.7]                     # [-]
      schedule_speed: [0.8, 1.0, 1.0, 1.1, 1.2]                        # [-]
    limits:
      current: 85.0              # [A] below the drive's 90 A
      speed: 280.0               # [rad/s] near the no-load speed at 12 V
      pressure_max: 1.6e+07      # [Pa] 160 bar
      pressure_rate_up: 1.2e+08  # [Pa/s] 1200 bar/s
      pressure_rate_down: 1.5e+08  # [Pa/s]
      rest_current: 2.0          # [A]
      rest_travel: 0.0005        # [m]
      friction_speed: 5.0        # [rad/s]
      reference_time_constant: 0.01  # [s] smooths the 100 Hz request steps
    passive:
      pedal_threshold: 0.0005    # [m]
      relative_travel_gain: 2.0e+09  # [Pa/m] 1 mm of disc deflection asks for 20 bar more
      relative_travel_target: 0.0    # [m] keep the disc at its jump-in point
