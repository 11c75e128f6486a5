"""No speed-loop limit cycle while the ACC brakes (the default run, ``full_speed_acc``).

With the speed loop fed back the drive's speed signal (the angle difference low-passed, one
more period late) at the gains it had (0.2 A s/rad, 12 A/rad), its phase margin was ~25 deg
and its gain margin 5 dB: while the ACC braked at ~20 bar the motor reversed at 40-70 Hz and
I* swung +-20-40 A (offline, 14-20 s: 9.25 A RMS in 40-90 Hz, motor speed 34.5 rad/s, wheel
pressure 0.50 bar). With the angle difference and the gains of
config/pressure_controller.yaml (~41 deg, 8.7 dB) what is left in that band is mostly the
inertia feed-forward following the 100 Hz target stream's steps (0.9 A) and the loop's
answer to them: I* 3.1 A, motor speed 8.6 rad/s, wheel pressure 0.115 bar. The bounds sit
between the two.
"""

from __future__ import annotations

import numpy as np

from conftest import CONFIG
from ebooster_common import scenario
from ebooster_tools import offline


def band_rms(x: np.ndarray, dt: float, lo: float, hi: float) -> float:
    """RMS of ``x`` (sampled every ``dt`` [s], its linear trend removed) in [lo, hi) Hz."""
    k = np.arange(x.size)
    x = x - np.polyval(np.polyfit(k, x, 1), k)
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, dt)
    spec[(f < lo) | (f >= hi)] = 0.0
    return float(np.std(np.fft.irfft(spec, x.size)))


def test_no_current_chatter_while_the_acc_brakes() -> None:
    sc = scenario.load(scenario.find("full_speed_acc", CONFIG))
    tr = offline.run(sc, CONFIG)
    braking = (tr.t >= 14.0) & (tr.t < 20.0)  # ACC braking at ~20 bar, the target varying
    assert np.all(tr.p_target[braking] > 10e5)
    dt = float(tr.t[1] - tr.t[0])
    current = band_rms(tr.current_ref[braking], dt, 40.0, 90.0)
    speed = band_rms(tr.motor_speed[braking], dt, 40.0, 90.0)
    wheel = band_rms(tr.p_wheel[braking], dt, 40.0, 90.0)
    assert current < 4.5, f"I* {current:.2f} A RMS in 40-90 Hz (limit cycle: 9.2 A)"
    assert speed < 15.0, f"motor speed {speed:.1f} rad/s RMS in 40-90 Hz (limit cycle: 34)"
    assert wheel < 0.25e5, f"wheel pressure {wheel / 1e5:.3f} bar RMS in 40-90 Hz (was 0.50)"
