# Pressure controller (ebooster_control): its NOMINAL model of the booster, the cascade's gains
# and limits. These are the controller's beliefs, deliberately not the plant's truth
# (config/plant.yaml): K_t -6 %, rotor inertia +10 %, friction -15 % / -22 % (load part),
# PV curve from an end-of-line fit with 7 % more volume and 0.1 mm less dead travel.
pressure_controller:
  ros__parameters:
    # No pressure target for this long: hold the last one and count it on /diagnostics
    # (20 missed targets of the inverse model's 100 Hz; the inverse model owns the loss policy)
    target_timeout: 0.2          # [s]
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
      static_friction: 45.0      # [N] break-away, load free: 1.5 x the Coulomb level [E]
      stribeck_speed: 8.0        # [rad/s] at the motor (2.5 mm/s at the rod) [E]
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
      pressure_kp: 1.0           # [-] travel = kp * compliance * pressure error (+ I, D)
      pressure_ti: 0.015         # [s]
      pressure_td: 0.0           # [s]
      pressure_trim: 0.005       # [m] nominal-vs-real offset ~1.3 mm + stiffness spread ~1.5 mm
      pressure_deadband: 3000.0  # [Pa] ~ sensor noise (0.03 bar 1 sigma), half a 12-bit step
      pv_adaptation: 1.0         # [-] learn the PV offset at the measured travel while lagging
      estimate_time_constant: 0.05  # [s] fused estimate (pressure_estimate.py): the sensor's noise averaged over 50 ms, the travel's PV pressure in between
      estimate_band: 1.0e+04     # [Pa] 0.1 bar (3 sigma of the sensor): larger residual changes are followed within ms
      estimate_current_margin: 5.0e+05  # [Pa] 5 bar beyond the friction band: the current disagrees (confidence only)
      feedforward_lead: 0.0015   # [s] the I* transport delay (1 sample) + the rod's lag behind it
      max_compliance: 5.0e-09    # [m/Pa] 0.5 mm/bar: the curve's slope from ~2 bar up
      baseline_compliance_pressure: 3.0e+06  # [Pa] compliance point when not scheduling
      position_kp: 40.0          # [1/s] ~6 Hz position loop
      position_band: 5.0e-06     # [m] 10 angle counts: at rest the rod holds by friction within +-5 um (<= 0.01 bar above 5 bar)
      speed_kp: 0.16             # [A s/rad] ~29 Hz speed loop (K_t/J): margins 41 deg, 8.7 dB over ~3 ms of delay
      speed_ki: 9.6              # [A/rad] PI zero at 60 rad/s, a third of the crossover
      tracking_time: 0.01        # [s]
      schedule_pressure: [0.0, 1.0e+06, 3.0e+06, 8.0e+06, 1.5e+07]   # [Pa]
      schedule_position: [1.6, 1.3, 1.0, 0.8, 0.7]                     # [-]
      schedule_speed: [0.8, 1.0, 1.0, 1.1, 1.2]                        # [-]
    limits:
      current: 85.0              # [A] below the drive's 90 A
      speed: 320.0               # [rad/s] the plant reaches ~330 at 12 V (ebooster_plant.limits)
      acceleration: 6000.0       # [rad/s^2] feed-forward trajectory braking / release
      build_acceleration: 30000.0  # [rad/s^2] speeding up in a build (i_qc1 ~32 A; I* 72 A on 50->120 bar)
      approach_time: 0.01        # [s] the request's stream period: goals within ~0.4 mm are approached first-order in 10 ms
      approach_ramp: 5.0e+06     # [Pa/s] 50 bar/s: above the ACC's shaped ramps (2.2 m/s^3, <= ~40 bar/s); a 1 Hz 10-50 bar sine reaches 125
      port_travel: 0.0019        # [m] nominal dead travel 1.4 mm + port closing + margin
      port_speed: 100.0          # [rad/s] through the ports after a take-over (-> 32 mm/s at the rod)
      build_port_speed: 200.0    # [rad/s] through the ports in a build (63 mm/s at the rod; README)
      port_open_travel: 0.0006   # [m] nominal dead travel 1.4 mm - port closing 0.3 - margin 0.5: wide open below
      pressure_max: 1.6e+07      # [Pa] 160 bar
      pressure_rate_up: 1.2e+08  # [Pa/s] 1200 bar/s
      pressure_rate_down: 1.5e+08  # [Pa/s]
      rest_current: 2.0          # [A]
      rest_travel: 0.0005        # [m]
      friction_speed: 10.0       # [rad/s] 5: +-1.5 bar limit cycle at 20 bar, stiff low-friction plant
      breakaway_speed: 2.0       # [rad/s] at rest: ~20 um of travel error at 40 bar
      reference_time_constant: 0.001  # [s] one sample: the feed-forward trajectory bounds the rest
      target_hold_max: 0.015     # [s] the 100 Hz request stream (+50 %); 1 kHz and steps pass
    passive:
      pedal_threshold: 0.0005    # [m]
      relative_travel_gain: 2.0e+09  # [Pa/m] 1 mm of disc deflection asks for 20 bar more
      relative_travel_target: 0.0    # [m] keep the disc at its jump-in point
    # Plausibility monitor (ebooster_control/monitor.py, docs/reliability.md): thresholds sized
    # from the sensors' noise in config/plant.yaml's class (travel 5 um, pressure 0.03 bar,
    # current 0.2 A, 1 sigma) and the nominal-vs-real PV spread; detection goal 20 ms.
    monitor:
      enabled: true
      angle_travel_mismatch: 5.0e-05  # [m] 0.05 mm: 10 sigma of the travel sensor
      angle_debounce: 0.002           # [s]
      current_ratio: 0.8              # [-] a lost phase leaves about half the current
      current_min: 10.0               # [A]
      current_filter: 0.003           # [s]
      current_debounce: 0.005         # [s]
      current_window: 0.013           # [s] watchdog 10 ms + 1 sample sensor delay + 2 ms
      static_speed: 60.0              # [rad/s] ~0.35 of the no-load speed: no voltage limit
      dropout_pressure: 1.0e+05       # [Pa] 1 bar
      dropout_travel_pressure: 1.0e+06  # [Pa] 10 bar
      dropout_debounce: 0.0           # [s] one sample: a live sensor never reads < 1 bar at 10 bar
      stuck_samples: 10               # [-] 10 ms of bit-identical readings
      stuck_pressure_change: 5.0e+04  # [Pa] while the rod moved 0.5 bar's worth (8 LSB)
      pv_band: 3.0e-04                # [m] noise and transients at one level (+-0.03 mm measured); the shape error: pv_model_sigmas
      pv_min_pressure: 5.0e+05        # [Pa] 5 bar
      pv_level_band: 1.2e-04          # [m] at the level the rod rests at: 4 x the noise and hysteresis there (+-0.03 mm measured)
      pv_debounce: 0.02               # [s]
      pv_learn_time: 0.3              # [s] of quasi-static braking to learn the offset
      pv_learn_fast: 0.05             # [s]
      pv_learn_slow: 60.0             # [s] a drift must not be learned away
      pv_offset_max: 4.0e-03          # [m]
      pv_model_sigmas: 2.0            # [-] + 2 sigma of the checks' curve between the levels (first brake: 0.225 x the travel; a +15 % stiff
                                      #     plant is 19 % off the nominal shape, the nominal one 7 %; 1.0 trips the stiff one's 10->100 bar)
      pv_level_settle: 0.05           # [s] a level's own residual is taken after 50 ms at rest on a constant target
      port_margin: 3.0e-04            # [m] the ports' closing travel is known to +-0.3 mm (the nominal curve's first point, 1.40 mm, is an end-of-line fit)
      takeover_tolerance: 2.0e+05     # [Pa] 2 bar (0..10 bar): after a backup phase the travel offset is learned up to here
      # Online adaptation of the cascade's PV model (ebooster_control/pv_adaptation.py):
      # y(p) = y_0 + offset + scale (PV_nom^-1(p) - y_0), a Kalman filter on quasi-static samples.
      adaptation:
        enabled: true
        period: 0.01                # [s] one update per 10 samples (the model error is slow)
        min_pressure: 1.0e+06       # [Pa] 10 bar: ports shut, pads' take-up done (the knee below: ~0.1 mm errors)
        quasi_static_speed: 40.0    # [rad/s] 13 mm/s at the rod: ~0.1 bar MC-to-wheel drop
        settle_time: 0.2            # [s] after ABS / backup / take-over (the monitor's ABS_SETTLE)
        travel_noise: 3.0e-05       # [m] travel 5 um + 0.03 bar x 0.5 mm/bar + build/release hysteresis
        scale_sigma: 0.15           # [-] start-up: the +-15 % stiffness spread of a fleet
        offset_sigma: 5.0e-04       # [m] start-up: dead travel and the fluid the ports trap (~0.65 mm)
        offset_brake_sigma: 1.0e-04  # [m] the trapped fluid from one brake to the next (0.05 mm measured)
        scale_drift: 0.002          # [1/sqrt(s)] per qualified second (wear, temperature)
        offset_drift: 2.0e-06       # [m/sqrt(s)]
        gate: 4.0                   # [-] sigma: a larger innovation is a transient or a fault
        scale_min: 0.75             # [-]
        scale_max: 1.3              # [-]
        offset_max: 1.5e-03         # [m] nominal-vs-real ~1.3 mm
        initial_scale: 1.0          # [-] the stored value at start-up (1: end-of-line curve)
        initial_offset: 0.0         # [m]
        store: ""                   # file of the learned model across restarts ("": none; scripts/start_graph.sh sets it from EBOOSTER_NVM_DIR)
