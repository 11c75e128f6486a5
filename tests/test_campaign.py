"""Validation campaigns (ebooster_tools.campaign): the campaign file's checks and sampling, a
run on a Dask cluster (a LocalCluster plus a separate ``dask worker`` process over TCP) that
equals a serial run bit for bit, and a run killed midway that resumes without a duplicate or a
lost variant."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import yaml

from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_tools import campaign, campaign_spec
from ebooster_tools.campaign_spec import CampaignError

#: 20 short variants: 10 Latin-hypercube points x 2 seeds, over the scene's speed, mu, the
#: plant's spread and a fault at a sampled time (the cut-out is at 4 s, the run ends at 4.5 s).
SMALL = {
    "name": "small",
    "scenarios": [
        {
            "scenario": "cut_out_stopped_car",
            "parameters": {"v": {"range": [15.0, 25.0]}, "mu": {"values": [0.5, 1.0]}},
            "set": {
                "ego.speed": "v",
                "acc.set_speed": "v",
                "road.mu": "mu",
                "duration": 4.5,
                "vehicles.1.speed": [[0, "v"], [12, "v"]],
                "vehicles.1.gap": "3.5 + 1.8 * v",
            },
        }
    ],
    "plant": {"stiffness": {"range": [0.85, 1.15]}, "mass": {"range": [1.0, 1.4]}},
    "faults": ["none", {"fault": "pressure_sensor_drift", "t": {"range": [1.0, 3.0]}}],
    "seeds": 2,
    "sampling": {"method": "lhs", "count": 10, "seed": 3},
}


def write(path: Path, data: dict[str, object]) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def same_bits(a: pa.Table, b: pa.Table) -> list[str]:
    """The columns (timing columns aside) whose values differ in any bit."""
    diff = []
    for name in sorted(set(a.column_names) | set(b.column_names)):
        if name in campaign.TIMING_COLUMNS:
            continue
        if name not in a.column_names or name not in b.column_names:
            diff.append(name)
            continue
        x, y = a.column(name), b.column(name)
        if pa.types.is_floating(x.type) and pa.types.is_floating(y.type):
            xa = np.asarray(x.to_numpy(zero_copy_only=False), dtype=np.float64)
            ya = np.asarray(y.to_numpy(zero_copy_only=False), dtype=np.float64)
            if xa.shape != ya.shape or not np.array_equal(xa.view(np.uint64), ya.view(np.uint64)):
                diff.append(name)
        elif x.to_pylist() != y.to_pylist():
            diff.append(name)
    return diff


@pytest.fixture(scope="module")
def small_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("campaign") / "small.yaml", SMALL)


@pytest.fixture(scope="module")
def serial(small_file: Path, tmp_path_factory: pytest.TempPathFactory) -> pa.Table:
    out = tmp_path_factory.mktemp("serial")
    campaign.run_campaign(small_file, out, config=CONFIG, serial=True, report=False)
    return campaign.read_results(out)


def test_unknown_keys_and_bad_values_are_errors(tmp_path: Path) -> None:
    def fails(change: dict[str, object], match: str) -> None:
        data = yaml.safe_load(yaml.safe_dump(SMALL))
        for path, value in change.items():
            node = data
            *head, last = path.split("/")
            for p in head:
                node = node[int(p)] if isinstance(node, list) else node[p]
            node[last] = value
        with pytest.raises(CampaignError, match=match):
            campaign_spec.load(write(tmp_path / "bad.yaml", data), CONFIG)

    fails({"sample": {"method": "lhs"}}, r"unknown key\(s\) \['sample'\]")
    fails({"sampling/counts": 3}, r"sampling: unknown key\(s\) \['counts'\]")
    fails({"plant/stifness": {"range": [0.9, 1.1]}}, r"plant: unknown key\(s\) \['stifness'\]")
    fails({"scenarios/0/parameter": {}}, r"scenarios\[0\]: unknown key\(s\) \['parameter'\]")
    fails({"scenarios/0/set/road.muu": "mu"}, r"set.road.muu: unknown")
    fails({"scenarios/0/set/vehicles.7.gap": 3.0}, "no vehicle with id 7")
    fails({"scenarios/0/parameters/mu": {"values": [0.5], "step": 1}}, "unknown key")
    fails({"scenarios/0/set/road.mu": "mu + w"}, "unknown parameter 'w'")
    fails({"plant/params": {"vehicle.mas": 1800.0}}, "did you mean 'vehicle.mass'")
    fails({"faults/1/fault": "brake_gone"}, "expected one of")
    # A value the scenario rejects fails at load, naming the variant.
    fails({"scenarios/0/parameters/mu": {"values": [0.5, 3.0]}}, r"variant \d+ .*road.mu")
    # A grid needs steps on a range; LHS takes none.
    fails({"sampling": {"method": "grid"}}, "needs steps")
    fails({"scenarios/0/parameters/v": {"range": [15, 25], "steps": 3}}, "only the grid")


def test_sampling(tmp_path: Path) -> None:
    camp = campaign_spec.load(write(tmp_path / "s.yaml", SMALL), CONFIG)
    variants = camp.variants()
    assert len(variants) == 20 and len({v.id for v in variants}) == 20
    # Latin hypercube: each range's 10 points fall one in each tenth of it.
    v = sorted(x.inputs["v"] for x in variants if x.seed == 1)
    assert [int((x - 15.0) / 1.0) for x in v] == list(range(10))
    assert {x.fault for x in variants} == {"none", "pressure_sensor_drift"}
    assert all(1.0 <= x.fault_t <= 3.0 for x in variants if x.fault != "none")
    # The same file gives the same variants; another sampling seed others.
    assert [x.id for x in campaign_spec.load(tmp_path / "s.yaml", CONFIG).variants()] == [
        x.id for x in variants
    ]
    other = dict(SMALL, sampling={"method": "lhs", "count": 10, "seed": 4})
    ids = {x.id for x in campaign_spec.load(write(tmp_path / "o.yaml", other), CONFIG).variants()}
    assert not ids & {x.id for x in variants}
    # A grid runs every combination: 3 speeds x 2 mu x (1 + 2 fault times) x 2 seeds.
    grid = dict(
        SMALL,
        sampling={"method": "grid"},
        plant={},
        faults=["none", {"fault": "booster_failed", "t": {"range": [1.0, 2.0], "steps": 2}}],
    )
    grid["scenarios"] = [dict(SMALL["scenarios"][0])]  # type: ignore[index]
    grid["scenarios"][0]["parameters"] = {  # type: ignore[index]
        "v": {"range": [15.0, 25.0], "steps": 3},
        "mu": {"values": [0.5, 1.0]},
    }
    gv = campaign_spec.load(write(tmp_path / "g.yaml", grid), CONFIG).variants()
    assert len(gv) == 3 * 2 * 3 * 2
    assert sorted({x.inputs["v"] for x in gv}) == [15.0, 20.0, 25.0]
    assert sorted({x.fault_t for x in gv if x.fault != "none"}) == [1.0, 2.0]
    # The variant's scenario carries the expressions' values and the fault.
    x = gv[-1]
    assert x.scenario["vehicles"][0]["gap"] == 3.5 + 1.8 * x.inputs["v"]
    assert x.scenario["faults"][-1] == {"t": x.fault_t, "fault": x.fault}


def test_distributed_run_equals_serial(small_file: Path, serial: pa.Table, tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    assert serial.num_rows == 20 and not any(serial.column("error").to_pylist())
    # Different variants give different figures (the run is not a constant).
    assert len(set(serial.column("f.pressure_rms_error_bar").to_pylist())) > 10
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
    ) as cluster:
        addr = cluster.scheduler_address
        assert addr.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", addr, "--nthreads", "1"]
            + ["--nworkers", "1", "--name", "external", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            with Client(addr) as client:
                client.wait_for_workers(2, timeout=60)
                out = campaign.run_campaign(
                    small_file, tmp_path / "dist", config=CONFIG, scheduler=addr, batch=4
                )
                # The separate worker process ran variants too (it made its config folder).
                dirs = client.run(lambda: len(campaign._CONFIG_DIRS))
                names = {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}
                assert dirs[names["external"]] == 1
        finally:
            os.killpg(worker.pid, signal.SIGTERM)
            try:
                worker.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(worker.pid, signal.SIGKILL)
                worker.wait()
    dist = campaign.read_results(out)
    assert same_bits(dist, serial) == []
    assert len(list((out / "parts").glob("*.parquet"))) == 5  # 20 variants, batches of 4
    assert (out / "campaign_report.html").exists() and (out / "img/pass_rates.png").exists()


def test_killed_run_resumes(small_file: Path, serial: pa.Table, tmp_path: Path) -> None:
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ebooster_tools.campaign", str(small_file), "--serial"]
    cmd += ["--out", str(out), "--batch", "3", "--config", str(CONFIG), "--no-report"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("parts/part-*.parquet"))) < 2:
            assert proc.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = campaign.read_results(out)
    assert 6 <= before.num_rows < 20
    campaign.run_campaign(small_file, out, config=CONFIG, serial=True, report=False)
    after = campaign.read_results(out)
    ids = after.column("variant").to_pylist()
    assert len(ids) == 20 and len(set(ids)) == 20
    assert same_bits(after, serial) == []
    # A run on the same folder with another campaign file stops before it runs anything.
    other = write(tmp_path / "other.yaml", dict(SMALL, seeds=3))
    with pytest.raises(CampaignError, match="another campaign file"):
        campaign.run_campaign(other, out, config=CONFIG, serial=True)


def test_rerun_command(small_file: Path, tmp_path: Path) -> None:
    camp = campaign_spec.load(small_file, CONFIG)
    v = camp.variants()[5]
    pp0 = paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")
    cmd = campaign.rerun_command(tmp_path, v, pp0)
    assert cmd[:3] == ["./run.sh", str(tmp_path / "variants" / f"{v.id}.yaml"), "--"]
    args = dict(a.removeprefix("plant:").split(":=") for a in cmd[4::2])
    assert float(args["vehicle.mass"]) == 1800.0 * v.spread["mass"]
    assert args["sensors.seed"] == str(v.seed)
    assert "brakes.front_pad_mu" not in args  # unchanged parameters are not passed
    assert campaign.ros_value(1e-05) == "1.0e-05" and campaign.ros_value(2.0) == "2.0"


def test_sensor_offsets_reach_the_booster_samples() -> None:
    """The spread's calibration offsets (sensors.pressure_offset, travel_offset) shift what the
    booster's sensors report, and nothing else: the same seed, the same noise."""
    pp = paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")
    shifted = paramspec.replace_flat(
        pp, {"sensors.pressure_offset": 2.0e5, "sensors.travel_offset": 5e-4}
    )
    a, b = Plant(pp, make_scenario()), Plant(shifted, make_scenario())
    for _ in range(20):
        sa, sb = a.tick().booster, b.tick().booster
    res = pp.sensors.pressure_resolution
    assert abs(sb.mc_pressure - sa.mc_pressure - 2.0e5) <= res
    assert sb.rod_travel - sa.rod_travel == pytest.approx(5e-4, abs=1e-12)
    assert sb.motor_angle == sa.motor_angle
