"""Shared fixtures: the configs, parameter sets and a scenario builder."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, settings

from ebooster_common import paramspec, scenario
from ebooster_control.cascade import ControllerParams
from ebooster_control.inverse_model import InverseModelParams
from ebooster_plant.params import PlantParams

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
# The benchmark scripts define the paper's test figures once; tests import them from there.
sys.path.insert(0, str(ROOT / "benchmarks"))
import graph_run  # noqa: E402 - found through the path set just above

# Property-based tests (tests/test_fuzz_inputs.py): the suite's profile is derandomized (the
# same streams every run, no example database, a failure reported as found: shrinking one can
# take minutes) and sized to the suite's budget; the campaign (``pytest
# --hypothesis-profile=campaign``) draws 10 000 random streams per test and shrinks a failure.
_FUZZ = {"deadline": None, "database": None, "suppress_health_check": list(HealthCheck)}
settings.register_profile(
    "suite",
    max_examples=200,
    derandomize=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    **_FUZZ,
)
settings.register_profile("campaign", max_examples=10_000, **_FUZZ)
settings.load_profile("suite")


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
    """The real node processes on a scenario (benchmarks/graph_run.py); a run that does not
    finish fails the test. Returns the env used (its own ROS domain)."""
    try:
        return graph_run.run_graph(scenario_ref, bag, run_dir, timeout, *extra, domain=domain)
    except (TimeoutError, RuntimeError) as exc:
        pytest.fail(str(exc))
