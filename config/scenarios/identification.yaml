name: identification
description: >
  The excitation run for ebooster_tools.identify, as a bench engineer would drive it on a closed
  track (open-loop deceleration requests, no ACC, nothing ahead). While driving from 90 km/h:
  a coast, three brake levels held 1-1.5 s (1, 2.5, 4 m/s^2) with a coast between them, then a
  2 m/s^2 stop (brake effectiveness against speed and road load). At standstill (from ~16 s),
  held by the brake: a slow 3 m/s^3 ramp to 9 m/s^2 (~80 bar) and back (the PV curve and the
  friction quasi-static, building and releasing, at every load), jerk-limited steps between
  2 and 8 m/s^2 (inertia, the current-to-pressure dead time), a 1 Hz sine between 2 and
  6 m/s^2, and short pulses to 2.5 m/s^2 from release (fast rod travel at low load: the
  viscous friction). Requests stay within the external source's 10 m/s^3 jerk.
duration: 42.0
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
           [39.75, 2.5], [40.1, 2.5], [40.35, 0.0], [42.0, 0.0]]
# The run is an excitation, not a driving task: its limits say the data are worth fitting (the
# pressure chain followed the requests, the car stopped and stayed held, nothing beyond the
# requests). The open-loop tracking figures (speed_tracking_error, decel_tracking_error) do not
# apply: from ~16 s the requests brake a car at standstill, which cannot decelerate.
limits:
  max_pressure_rms_error_bar: 1.5  # [bar] wheels against the target (1 Hz sine, steps and
                                   # pulses included; measured 0.9): a chain that lags or
                                   # rings spoils the fit
  max_decel: 4.5                # [m/s^2] the levels while driving top at 4 (measured 4.0)
  max_envelope_decel_ratio: 1.0 # [-] the driving part within ISO 15622's comfort envelope
  max_envelope_jerk_ratio: 1.0  # [-]
  max_hold_drift: 0.05          # [m] held at standstill through the ramps, steps and pulses
  max_end_speed: 0.05           # [m/s] stopped at the end
