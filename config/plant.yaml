# The plant's TRUE parameters: a passenger-car electronic brake booster (iBooster class) with an
# ESP-class HCU, on a 1.8 t front-wheel-drive car. Only the plant node reads this file; the
# controllers have their own nominal models (config/pressure_controller.yaml,
# config/inverse_model.yaml) that differ from these values as real parts do.
# Units SI unless named. Sources: [B] Breuer & Bill, Brake Technology Handbook (SAE, 2008);
# [R] Reif (ed.), Brakes, Brake Control and Driver Assistance Systems (Bosch, 2014);
# [P] the paper (Wu et al. 2018) for the structure; [E] engineering estimate, stated.
plant:
  ros__parameters:
    use_sim_time: false          # the plant is the clock: it stamps with its own sim time
    scenario: full_speed_acc     # config/scenarios/<name>.yaml, or a path
    real_time: true              # pace sim time to the wall clock (false: as fast as possible)
    real_time_factor: 1.0        # sim seconds per wall second when real_time is true
    exit_at_end: true            # the node exits when the scenario's duration is reached
    clock_period: 0.01           # [s] /clock at 100 Hz (lockstep: also at the ticks a peer is due)
    stats_file: ""               # JSON of the run's timing figures (benchmarks/bench_latency.py); "": none
    epoch: 0.0                   # [s] sim-time origin after the Unix epoch; 0: the wall clock at start
    lockstep_timeout: 20.0       # [s] lockstep: wall time a silent peer is waited for, then dropped
    motor:
      pole_pairs: 4              # [E] 8-pole surface PMSM, typical of 12 V EBB motors
      flux_linkage: 0.0055       # [Wb] -> K_t = 0.033 N m/A [E]
      resistance: 0.018          # [Ohm] phase, incl. harness share [E] (12 V, ~100 A class)
      inductance: 2.5e-05        # [H] L_d = L_q, electrical time constant 1.4 ms [E]
      rotor_inertia: 3.0e-05     # [kg m^2] [E]
      viscous_friction: 2.0e-06  # [N m s/rad] bearings [E]
      bus_voltage: 12.0          # [V] board net under load
      modulation_limit: 0.95     # [-] SVPWM linear range
      current_limit: 90.0        # [A] inverter limit -> 2.97 N m, ~190 bar at the MC [E]
      current_bandwidth: 800.0   # [Hz] d-q current loops at the 10 kHz plant step [E]
      watchdog_time: 0.01        # [s] drive zeroes its current 10 ms after the last command
    transmission:
      gear_ratio: 3.0            # [-] k_i pinion/gear [P structure, E value]
      screw_lead: 0.006          # [m] s, ball screw; N = 2 pi k_i / s = 3142 rad/m
      moving_mass: 0.6           # [kg] servo body, rods, primary piston [E]
      max_travel: 0.036          # [m] MC stroke limit [R]
      return_spring_rate: 3000.0    # [N/m] MC + booster return springs [R]
      return_spring_preload: 45.0   # [N] [R]
      coulomb_friction: 35.0     # [N] gear, screw and cup seals, load free [E]
      static_friction: 55.0      # [N] break-away [E]
      stribeck_velocity: 0.002   # [m/s] [E]
      load_friction: 0.09        # [-] per N of rod load: ball screw + gear efficiency ~0.91 [E]
      viscous_friction: 250.0    # [N s/m] [E]
    pedal:
      pedal_ratio: 4.0           # [-] [R] typical 3.5-4.5
      disc_area_ratio: 0.22      # [-] input rod / reaction disc area: boost ratio ~4.5 [R]
      disc_stiffness: 4.0e+05    # [N/m] rubber reaction disc [E]
      max_relative_travel: 0.0015  # [m] [E]
    hydraulics:
      fluid_density: 1050.0      # [kg/m^3] DOT 4 at 20 C
      mc_bore: 0.02381           # [m] 15/16 in tandem master cylinder [R]
      mc_dead_travel: 0.0015     # [m] compensation-port closing travel [R]
      port_close_travel: 0.0003  # [m] [E]
      port_area: 1.4e-06         # [m^2] [E] two ~0.95 mm compensation ports (primary + secondary chamber, one node here)
      mc_compliance: 1.0e-14     # [m^3/Pa] 0.1 cm^3 per 100 bar, MC chambers and seals [B]
      line_compliance: 1.0e-14   # [m^3/Pa] per circuit, steel lines [B]
      discharge_coefficient: 0.7 # [-] sharp-edged orifice
      laminar_pressure: 5000.0   # [Pa] [E]
      usv_area: 2.0e-06          # [m^2] change-over valve, ~1.6 mm [E]
      inlet_area: 5.0e-07        # [m^2] inlet valve, ~0.8 mm [R]
      outlet_area: 5.0e-07       # [m^2] outlet valve [R]
      check_area: 3.0e-07        # [m^2] check valves of the inlet valves and the USVs [E]
      pump_flow: 1.2e-05         # [m^3/s] 12 cm^3/s per circuit, ESP class (8-14 cm^3/s) [R]
      pump_stall_pressure: 2.0e+07  # [Pa] [E]
      accumulator_pressure: 2.0e+05 # [Pa] low-pressure accumulator spring [R]
      accumulator_capacity: 3.0e-06 # [m^3] 3 cm^3 [R]
      # Calipers: front 57 mm piston, rear 38 mm; ~2.0 / 0.85 cm^3 at 100 bar incl. hose [B]
      front_pv_soft_volume: 9.0e-07     # [m^3]
      front_pv_soft_pressure: 4.0e+05   # [Pa]
      front_pv_stiffness: 9.0e+12       # [Pa/m^3] -> 1.1 cm^3 per 100 bar above take-up
      rear_pv_soft_volume: 4.0e-07      # [m^3]
      rear_pv_soft_pressure: 3.5e+05    # [Pa]
      rear_pv_stiffness: 2.2e+13        # [Pa/m^3] -> 0.45 cm^3 per 100 bar
    brakes:
      front_pad_mu: 0.38         # [-] [B] 0.35-0.45
      rear_pad_mu: 0.36          # [-]
      front_effective_radius: 0.125  # [m] 320 mm disc [B]
      rear_effective_radius: 0.110   # [m] 280 mm disc
      front_piston_area: 0.002552    # [m^2] 57 mm piston
      rear_piston_area: 0.001134     # [m^2] 38 mm piston
      pushout_pressure: 50000.0  # [Pa] 0.5 bar [B]
    vehicle:
      mass: 1800.0               # [kg] mid-size car, two occupants
      wheelbase: 2.75            # [m]
      cg_to_front: 1.18          # [m] 57 % front static axle load
      cg_height: 0.55            # [m]
      wheel_radius: 0.31         # [m] 225/55 R17
      front_wheel_inertia: 1.3   # [kg m^2] wheel + brake + driveline share [E]
      rear_wheel_inertia: 0.9    # [kg m^2]
      rolling_resistance: 0.011  # [-] [B]
      drag_area: 0.68            # [m^2] C_d 0.29 x 2.35 m^2
      air_density: 1.2           # [kg/m^3]
      tyre_b: 10.0               # [-] magic formula, dry asphalt (Pacejka)
      tyre_c: 1.9                # [-]
      tyre_e: 0.97               # [-]
      slip_speed_floor: 0.1      # [m/s]
      drive_torque_max: 3500.0   # [N m] at the wheels
      drive_time_constant: 0.25  # [s] powertrain torque response
      length: 4.7                # [m]
    abs:
      period: 0.001              # [s]
      min_speed: 2.0             # [m/s]
      slip_hold: 0.10            # [-]
      slip_dump: 0.18            # [-]
      slip_reapply: 0.06         # [-]
      wheel_decel_hold: 30.0     # [m/s^2] at the rim
      reapply_open_time: 0.003   # [s]
      reapply_closed_time: 0.007 # [s]
      reapply_pulses: 8          # [-]
      pump_run_on: 0.5           # [s]
      handback_tolerance: 1.0e+05  # [Pa] 1 bar, 0..10 bar: USV opens at p_mc >= p_circuit - this [E]
      # Qualification before the hand-back (hcu.py): the backup keeps the brake, the drive's
      # output off, until the drive's commands have come every <= qualify_gap and served a
      # pressure target within qualify_tolerance of the request for qualify_time on end [E]
      qualify_time: 0.3          # [s] 0..2: covers a restarted node's starved first ~0.2 s
      qualify_gap: 0.008         # [s] 1..10 ms: stricter than the 10 ms watchdog; runs of late answers reset it
      qualify_tolerance: 2.0e+05 # [Pa] 2 bar, 0..10 bar: both units agree on the brake
      # Probation from the qualification on: a command gap over probation_gap puts the brake
      # back with the backup at once (a stale current held into the approach is the risk) [E]
      probation_time: 0.5        # [s] 0..5: the hand-back (<= 0.1 s) and its settling
      probation_gap: 0.008       # [s] 1..10 ms: as qualify_gap
    sensors:
      seed: 1
      pressure_noise: 3000.0     # [Pa] 0.03 bar, 1 sigma (250 bar sensor, 0.25 % FS class)
      pressure_resolution: 6100.0  # [Pa] 12 bit over 250 bar
      angle_counts_per_rev: 4096 # [-] 12-bit rotor position sensor
      current_noise: 0.2         # [A]
      current_resolution: 0.05   # [A]
      travel_noise: 5.0e-06      # [m]
      # Calibration offsets of the booster's sensors (0: calibrated; the campaigns' spread
      # sets them, config/campaigns/): added to every reading after the noise [E]
      pressure_offset: 0.0       # [Pa] -5..5 bar
      travel_offset: 0.0         # [m] rod travel, -1..1 mm
      wheel_speed_noise: 0.02    # [rad/s]
      accel_noise: 0.02          # [m/s^2]
      delay_samples: 1           # [-] one 1 ms sample late
      radar_max_range: 200.0     # [m] long-range ACC radar
      radar_range_noise: 0.10    # [m]
      radar_rate_noise: 0.05     # [m/s]
      radar_dropout: 0.02        # [-]
    sim:
      step: 1.0e-04              # [s] 10 kHz: current loop, rod mechanics, hydraulics
      vehicle_step: 1.0e-03      # [s] 1 kHz: vehicle body, wheels, tyres, other cars
      state_period: 0.001        # [s] /ebooster/state and /plant/truth at 1 kHz
      vehicle_period: 0.01       # [s] /vehicle/state at 100 Hz
      radar_period: 0.05         # [s] /vehicle/radar at 20 Hz
