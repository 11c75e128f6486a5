name: fig10_sine
description: >
  The paper's Fig. 10 (a)-(c): slowing down with a sinusoidal deceleration command, sent
  open-loop as another ADAS stack would (no ACC), from 90 km/h. The paper gives the shape, not
  its numbers; this is our reading: d(t) = 1.5 - 1.5 cos(2 pi (t - 1) / 4 s) m/s^2 for
  1-13 s (0-3 m/s^2, three periods). Its figures: speed within 1.5 m/s of the commanded
  profile (the paper's result).
duration: 15.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
commands: {shape: sine, t_start: 1.0, t_end: 13.0, mean: 1.5, amplitude: 1.5, period: 4.0,
           step: 0.05}
limits:
  max_speed_tracking_error: 1.5 # [m/s] the paper's figure
  max_decel_tracking_error: 0.3 # [m/s^2] RMS while braking
  max_pressure_rms_error_bar: 2.0  # [bar] a gate against a broken chain (ramps included);
                                   # the tracking itself: benchmarks/bench_control.py
