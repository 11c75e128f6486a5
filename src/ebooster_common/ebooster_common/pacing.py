"""Pacing of a real-time loop to the wall clock, without falling behind (ROS-free).

Tick ``k`` is due at ``start + k * period``. A loop that wakes late (its process was not
scheduled) does not run the ticks it missed one after another to catch up, sim time racing
ahead of the samples' consumers: it integrates them without publishing (the plant node) and
goes on with the tick due now. Sim time therefore never lags the wall clock by more than one
period, and every missed tick is counted as late.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Pacer:
    """``start`` [s] on a monotonic clock, ``period`` [s] of wall time per tick, ``last`` the
    index of the final tick (no tick is skipped past it)."""

    start: float
    period: float
    last: int
    late_ticks: int = 0
    worst_lag: float = 0.0  # [s] the latest a tick has started after its deadline

    def missed(self, now: float, done: int) -> int:
        """Ticks whose deadline has passed at ``now`` although tick ``done`` (the next to run)
        has not: the caller runs them silently, then tick ``done + missed``."""
        lag = now - (self.start + done * self.period)
        self.worst_lag = max(self.worst_lag, lag)
        # (a deadline met to the nanosecond is met: no float remainder makes it a miss)
        n = min(int(lag / self.period + 1e-6), self.last - done) if lag > 0.0 else 0
        n = max(n, 0)
        self.late_ticks += n
        return n

    def wait(self, now: float, done: int) -> float:
        """[s] to sleep at ``now`` until tick ``done`` is due (0 when it is)."""
        return max(0.0, self.start + done * self.period - now)
