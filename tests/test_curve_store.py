"""The learned PV model kept across restarts (curve_store.py, ebooster_common/nvm.py).

ROS-free: a restart with the stored model brakes like a learned controller, not like a first
brake after a service reset; every kind of bad record is refused and leaves the start-up
model. In-process node: the controller reads the file at start-up, puts a refused one aside
and writes the model at shutdown.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import bench_control as bench
import pytest

from ebooster_common import nvm
from ebooster_control import curve_store
from ebooster_control.curve_store import CurveStore
from ebooster_control.monitor import PRESSURE_OFF, PlausibilityMonitor

STIFF = bench.Spread(1.15, 0.7, 1.0, 1.0)  # the 0->80 bar overshoot's worst corner


@pytest.fixture(scope="module")
def setup() -> tuple[Any, Any, Any]:
    pp, cp = bench.load_params()
    return bench.spread_plant(pp, STIFF), cp, bench.load_monitor()


@pytest.fixture(scope="module")
def learned(setup: tuple[Any, Any, Any]) -> PlausibilityMonitor:
    """A monitor (and its adaptation) after one learning brake on the stiff corner."""
    ps, cp, mp = setup
    mon = PlausibilityMonitor(mp, cp.nominal)
    brake = bench.LEARNING_BRAKE[-1][0]
    bench.pressure_loop(ps, cp, bench.learning_brake, brake, bench.PRESSURE_TEST_PERIOD, mon=mon)
    return mon


def _step_80(setup: tuple[Any, Any, Any], mon: PlausibilityMonitor) -> dict[str, float]:
    ps, cp, _ = setup
    st = bench.STEPS[2]
    r = bench.pressure_loop(ps, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD, mon=mon)
    return bench.step_figures(r, st)


def test_a_restart_with_the_stored_model_brakes_like_a_learned_controller(
    setup: tuple[Any, Any, Any], learned: PlausibilityMonitor, tmp_path: Path
) -> None:
    """Learn on the stiff corner, write, start a new monitor from the file: the same model
    and covariance, and its first 0->80 bar step overshoots like a learned one (measured
    0.14 bar) where a start from the nominal curve overshoots 0.69 bar."""
    _, cp, mp = setup
    path = tmp_path / "nvm" / "pv_model.json"
    v = curve_store.snapshot(learned.adaptation)
    assert v["scale"] < 0.95  # the stiff circuit needs less travel
    CurveStore(path, learned).write(v)
    fresh = PlausibilityMonitor(mp, cp.nominal)
    store = CurveStore(path, fresh)
    assert "restored" in store.load()
    assert curve_store.snapshot(fresh.adaptation) == v
    assert (fresh.ref_scale, fresh.ref_offset) == (v["scale"], v["offset"])  # the checks' curve
    # the covariance it learned to, not the start-up one (+-15 % scale)
    assert math.sqrt(fresh.adaptation.p_ss) < 0.3 * mp.adaptation.scale_sigma
    assert store.due(released=True) is None  # nothing new to write
    restored = _step_80(setup, fresh)
    first = _step_80(setup, PlausibilityMonitor(mp, cp.nominal))
    assert restored["overshoot"] <= 0.5, restored
    assert first["overshoot"] > 2 * restored["overshoot"], (first, restored)


def test_the_store_writes_only_a_changed_model_of_a_released_trusted_brake(
    setup: tuple[Any, Any, Any], learned: PlausibilityMonitor, tmp_path: Path
) -> None:
    _, cp, mp = setup
    mon = PlausibilityMonitor(mp, cp.nominal)
    store = CurveStore(tmp_path / "m.json", mon)
    assert store.due(released=True) is None  # the start-up model: nothing learned yet
    learned_v = curve_store.snapshot(learned.adaptation)
    mon.restore_curve(learned_v)  # as if learned in this run
    assert store.due(released=False) is None  # braking: not now
    v = store.due(released=True)
    assert v == learned_v
    store.write(v)
    assert store.due(released=True) is None  # unchanged since written
    mon.adaptation.scale += 0.01  # learned on, then the monitor tripped
    mon.level = PRESSURE_OFF
    assert store.due(released=True) is None
    with pytest.raises(nvm.StoreError, match="not finite"):
        store.write({**v, "p_ss": math.nan})
    assert json.loads((tmp_path / "m.json").read_text())["values"] == v  # the old record stays
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]  # no temporary left


def _record(path: Path, mon: PlausibilityMonitor, **changes: Any) -> None:
    doc = {
        "schema": nvm.SCHEMA,
        "kind": curve_store.KIND,
        "key": curve_store.nominal_key(mon.adaptation),
        "values": {"scale": 0.9, "offset": 1e-4, "p_ss": 1e-4, "p_so": 0.0, "p_oo": 1e-9},
    }
    values = changes.pop("values", {})
    doc.update(changes)
    doc["values"].update(values)  # type: ignore[attr-defined]
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize(
    ("changes", "why"),
    [
        ({"key": "0123456789abcdef"}, "another nominal model"),
        ({"kind": "ebooster_control/theta"}, "holds"),
        ({"schema": 99}, "schema"),
        ({"values": {"scale": 2.0}}, "scale 2.0000 outside"),
        ({"values": {"offset": 0.01}}, "offset 10.000 mm beyond"),
        ({"values": {"p_so": 1e-6}}, "not positive definite"),
        ({"values": {"p_oo": -1e-9}}, "not positive definite"),
        ({"values": {"scale": "0.9"}}, "not a finite number"),
        ({"values": {"p_ss": None}}, "not a finite number"),
    ],
)
def test_a_bad_record_is_refused_and_leaves_the_start_up_model(
    setup: tuple[Any, Any, Any], tmp_path: Path, changes: dict[str, Any], why: str
) -> None:
    _, cp, mp = setup
    mon = PlausibilityMonitor(mp, cp.nominal)
    before = curve_store.snapshot(mon.adaptation)
    path = tmp_path / "pv.json"
    _record(path, mon, **changes)
    with pytest.raises((nvm.StoreError, ValueError), match=why):
        CurveStore(path, mon).load()
    assert curve_store.snapshot(mon.adaptation) == before
    assert (mon.ref_scale, mon.ref_offset) == (before["scale"], before["offset"])


@pytest.mark.parametrize(
    ("text", "why"), [("", "not JSON"), ("[1, 2]", "not a record"), ('{"schema": 1', "not JSON")]
)
def test_an_unreadable_file_is_refused(
    setup: tuple[Any, Any, Any], tmp_path: Path, text: str, why: str
) -> None:
    _, cp, mp = setup
    path = tmp_path / "pv.json"
    path.write_text(text)
    with pytest.raises(nvm.StoreError, match=why):
        CurveStore(path, PlausibilityMonitor(mp, cp.nominal)).load()
    with pytest.raises(nvm.NotStored):
        CurveStore(tmp_path / "none.json", PlausibilityMonitor(mp, cp.nominal)).load()


def test_the_controller_node_restores_sets_aside_and_writes_at_shutdown(
    setup: tuple[Any, Any, Any], tmp_path: Path
) -> None:
    """In-process: a valid record is the node's model from its start; a refused one is renamed
    ``.refused`` and reported on /diagnostics; at shutdown the node writes its model."""
    from ebooster_control.pressure_controller_node import PressureControllerNode
    from test_bad_input import in_process

    _, cp, mp = setup
    path = tmp_path / "pv.json"
    _record(path, PlausibilityMonitor(mp, cp.nominal))
    key = "monitor.adaptation.store"
    with in_process(PressureControllerNode, "pressure_controller", {key: str(path)}) as (
        node,
        _,
        _,
    ):
        a = node.monitor.adaptation  # type: ignore[attr-defined]
        assert (a.scale, a.offset, a.p_ss) == (0.9, 1e-4, 1e-4)
        a.scale = 0.91  # learned on
    assert json.loads(path.read_text())["values"]["scale"] == 0.91
    _record(path, PlausibilityMonitor(mp, cp.nominal), values={"p_ss": -1.0})
    with in_process(PressureControllerNode, "pressure_controller", {key: str(path)}) as (
        node,
        _,
        _,
    ):
        a = node.monitor.adaptation  # type: ignore[attr-defined]
        assert (a.scale, a.offset) == (mp.adaptation.initial_scale, mp.adaptation.initial_offset)
        assert node.diag.counts["pv_model_refused"] == 1  # type: ignore[attr-defined]
        assert "not positive definite" in node.diag.values["pv_model_refused.last"]  # type: ignore[attr-defined]
        assert (tmp_path / "pv.json.refused").exists()
    # the start-up model is not written back (nothing learned): the refused record stays aside
    assert not path.exists()
