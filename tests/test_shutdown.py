"""A node stopped by SIGINT or SIGTERM exits cleanly (exit code 0, no traceback), whatever it is
doing at that moment: the plant, the busiest node (a publish every tick), stopped at random
moments of its loop."""

from __future__ import annotations

import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import CONFIG, ROOT, graph_run

PLANT = ROOT / "install/ebooster_plant/lib/ebooster_plant/plant"


def _stop_plant_once(log: Path, env: dict[str, str], sig: int, real_time: bool) -> str:
    """Start the plant alone, let its loop run for a random 0-1.5 s, send ``sig``; returns
    the log. Fails on a non-zero exit code or a plant that does not stop within 20 s."""
    args = [str(PLANT), "--ros-args", "--params-file", str(CONFIG / "plant.yaml")]
    args += ["-p", "scenario:=smoke_follow", "-p", f"real_time:={str(real_time).lower()}"]
    with log.open("w") as out:
        proc = subprocess.Popen(args, env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 60.0
            # "scenario '...'" is logged when the node is built; its loop starts right after
            while "scenario 'smoke_follow'" not in log.read_text(errors="replace"):
                assert proc.poll() is None, log.read_text(errors="replace")
                assert time.monotonic() < deadline, "the plant did not start"
                time.sleep(0.05)
            time.sleep(random.uniform(0.0, 1.5))
            proc.send_signal(sig)
            rc = proc.wait(timeout=20.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    text = log.read_text(errors="replace")
    assert rc == 0, f"exit code {rc} after {signal.Signals(sig).name}:\n{text[-2000:]}"
    return text


@pytest.mark.graph
def test_plant_stops_cleanly_on_sigint_and_sigterm_at_random_moments(tmp_path: Path) -> None:
    """Four stops, SIGINT and SIGTERM, paced to the wall clock and as fast as possible (a
    publish almost all the time), each 0-1.5 s after the node is built (the kernels' load
    included). rclpy's signal handler shuts the context down from its own thread, under the
    loop's publish (``RCLError: Failed to publish: publisher's context is invalid``); a
    KeyboardInterrupt raised inside numba's kernel load (an llvmlite ctypes callback) cannot
    be caught there, and the process dies of SIGSEGV."""
    env = graph_run.graph_env(tmp_path)
    env["EBOOSTER_CONFIG"] = str(CONFIG)
    cases = [(sig, rt) for sig in (signal.SIGINT, signal.SIGTERM) for rt in (False, True)]
    for k, (sig, rt) in enumerate(cases):
        text = _stop_plant_once(tmp_path / f"plant{k}.log", env, sig, rt)
        assert "Traceback" not in text, f"stop {k} ({sig.name}, real_time {rt}):\n{text[-2000:]}"
