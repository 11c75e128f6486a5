"""Shared fixtures: the configs, parameter sets and a scenario builder."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from ebooster_common import paramspec, scenario
from ebooster_control.cascade import ControllerParams
from ebooster_control.inverse_model import InverseModelParams
from ebooster_plant.params import PlantParams

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
# The benchmark scripts define the paper's test figures once; tests import them from there.
sys.path.insert(0, str(ROOT / "benchmarks"))


@pytest.fixture(scope="session")
def plant_params() -> PlantParams:
    return paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")


@pytest.fixture(scope="session")
def ctrl_params() -> ControllerParams:
    return paramspec.load(
        ControllerParams, CONFIG / "pressure_controller.yaml", "pressure_controller"
    )


@pytest.fixture(scope="session")
def inv_params() -> InverseModelParams:
    return paramspec.load(InverseModelParams, CONFIG / "inverse_model.yaml", "inverse_model")


def make_scenario(**kw: Any) -> scenario.Scenario:
    data: dict[str, Any] = {
        "duration": 5.0,
        "road": {"mu": 1.0, "grade": 0.0},
        "ego": {"speed": 0.0},
        "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
    }
    data.update(kw)
    return scenario.parse(data, "test")


def run_graph(
    scenario_ref: str, bag: Path, run_dir: Path, timeout: float, *extra: str, domain: int = 0
) -> dict[str, str]:
    """Start the real node processes on a scenario (scripts/start_graph.sh), wait for the plant
    to finish it (fail after ``timeout`` s of wall time), stop the graph. Returns the env used
    (its own ROS domain, so parallel runs do not cross)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain or random.randint(102, 119))
    env["EBOOSTER_RUN_DIR"] = str(run_dir)
    subprocess.run(
        [str(ROOT / "scripts/start_graph.sh"), scenario_ref, str(bag), *extra],
        check=True,
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
    )
    try:
        pid = int((run_dir / "plant.pid").read_text())
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.2)
        else:
            pytest.fail(f"the plant did not finish {scenario_ref} within {timeout:.0f} s")
    finally:
        subprocess.run(
            [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, stdout=subprocess.DEVNULL
        )
    return env
