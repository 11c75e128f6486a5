name: fig10_trapezoid
description: >
  The paper's Fig. 10 (A)-(C): slowing down with a trapezoidal deceleration command, open-loop
  (no ACC), from 90 km/h. Our reading of the shape: 0 -> 3 m/s^2 in 1 s (3 m/s^3), held 4 s,
  back to 0 in 1 s. The paper reports the pressure within 0.5 bar of its target.
duration: 10.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
commands: {shape: trapezoid, t_start: 1.0, level: 3.0, ramp_up: 1.0, hold: 4.0, ramp_down: 1.0}
limits:
  max_speed_tracking_error: 1.5 # [m/s]
  max_decel_tracking_error: 0.3 # [m/s^2] RMS while braking
  max_pressure_rms_error_bar: 2.0  # [bar] a gate against a broken chain (ramps included);
                                   # paper: 0.5 bar; the tracking itself: bench_control.py
