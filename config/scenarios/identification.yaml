name: identification
description: >
  The excitation run for ebooster_tools.identify, as a bench engineer would drive it on a closed
  track (open-loop deceleration requests, no ACC, nothing ahead). While driving from 90 km/h:
  a coast, three brake levels held 1-1.5 s (1, 2.5, 4 m/s^2) with a coast between them, then a
  2 m/s^2 stop (brake effectiveness against speed and road load). At standstill (from ~16 s),
  held by the brake: a slow 3 m/s^3 ramp to 9 m/s^2 (~80 bar) and back (the PV curve and the
  friction quasi-static, building and releasing, at every load), jerk-limited steps between
  2 and 8 m/s^2 (inertia, the current-to-pressure dead time), a 1 Hz sine between 2 and
  6 m/s^2, short pulses to 1.5-4 m/s^2 from release and a 2 Hz sine between 1 and 3 m/s^2
  (the rod sliding over a range of speeds at low load: viscous against Coulomb friction). Requests stay within the external source's 10 m/s^3 jerk.
duration: 50.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
commands: [[0.0, 0.0], [1.0, 0.0], [1.2, 1.0], [3.0, 1.0], [3.3, 2.5], [4.5, 2.5], [4.8, 4.0],
           [5.8, 4.0], [6.3, 0.0], [7.3, 0.0], [7.6, 3.0], [9.0, 3.0], [9.4, 0.0],
           [10.0, 0.0], [10.2, 2.0], [16.0, 2.0],
           # standstill: the slow ramp up and down
           [17.0, 0.5], [20.0, 9.0], [20.5, 9.0], [23.5, 0.5], [23.6, 0.0], [24.0, 0.0],
           # steps
           [24.6, 6.0], [25.1, 6.0], [25.5, 2.0], [26.0, 2.0], [26.6, 8.0], [27.1, 8.0],
           [27.7, 2.0], [28.2, 2.0], [28.8, 8.0], [29.3, 8.0], [30.1, 0.0], [30.6, 0.0],
           # 1 Hz sine between 2 and 6 m/s^2
           [31.0, 4.0], [31.25, 6.0], [31.5, 4.0], [31.75, 2.0], [32.0, 4.0], [32.25, 6.0],
           [32.5, 4.0], [32.75, 2.0], [33.0, 4.0], [33.25, 6.0], [33.5, 4.0], [33.75, 2.0],
           [34.0, 4.0], [34.4, 0.0], [35.0, 0.0],
           # pulses from release
           [35.25, 2.5], [35.6, 2.5], [35.85, 0.0], [36.5, 0.0], [36.75, 2.5], [37.1, 2.5],
           [37.35, 0.0], [38.0, 0.0], [38.25, 2.5], [38.6, 2.5], [38.85, 0.0], [39.5, 0.0],
           [39.75, 2.5], [40.1, 2.5], [40.35, 0.0], [41.0, 0.0],
           # pulses to 1.5 and 4 m/s^2, and a 2 Hz sine between 1 and 3 m/s^2
           [41.15, 1.5], [41.5, 1.5], [41.65, 0.0], [42.2, 0.0], [42.6, 4.0], [42.9, 4.0],
           [43.3, 0.0], [43.9, 0.0], [44.05, 1.5], [44.4, 1.5], [44.55, 0.0], [45.1, 0.0],
           [45.5, 4.0], [45.8, 4.0], [46.2, 0.0], [46.8, 0.0], [47.0, 2.0], [47.125, 3.0],
           [47.25, 2.0], [47.375, 1.0], [47.5, 2.0], [47.625, 3.0], [47.75, 2.0],
           [47.875, 1.0], [48.0, 2.0], [48.125, 3.0], [48.25, 2.0], [48.375, 1.0],
           [48.5, 2.0], [48.625, 3.0], [48.75, 2.0], [48.875, 1.0], [49.0, 2.0], [49.2, 0.0],
           [50.0, 0.0]]
limits:
  max_envelope_decel_ratio: 1.0  # the driving part stays within the ISO comfort envelope
  max_envelope_jerk_ratio: 1.0
  max_hold_drift: 0.05           # [m] the car stays put while the booster is worked at standstill
  max_pressure_rms_error_bar: 3.0  # [bar] a gate against a broken chain (its requests are
                                   # steps and a sine at standstill, targets the rod lags)
