"""Validation campaigns: a campaign file's variants (ebooster_tools.campaign_spec) run offline
(ebooster_tools.offline, no DDS) on Dask distributed, their results in Parquet, then a report.

    python -m ebooster_tools.campaign FILE [--scheduler tcp://HOST:8786] [--workers N]
                                           [--out DIR] [--serial] [--config DIR]
    python -m ebooster_tools.campaign report DIR       # the report of DIR's results again
    python -m ebooster_tools.campaign rerun DIR VARIANT [--real-time]
                                           # one variant alone on the node graph, with its bag

Where it runs: without ``--scheduler`` on a ``LocalCluster`` of this machine (one
single-threaded worker process per core, ``--workers``); with it on any Dask cluster started with
Dask's own ``dask scheduler`` and ``dask worker``, whose workers have this workspace's packages
installed (``source scripts/env.sh``). The workers need no files: the parameter files of
``--config`` go to each worker once with the run, every variant's scenario with the variant.
``--serial`` runs the variants one after another in this process (no Dask).

Results (``DIR``, default ``campaigns/<name>``): ``parts/part-NNNNN.parquet``, one per batch of
finished variants (``--batch`` variants or 30 s, whichever comes first; written to a temporary
name and renamed, so a part is whole or absent), one row per variant: its index and id (a hash of
its inputs), scenario entry, seed, fault and fault time, the sampled inputs (``in.*``), every
figure (``f.*``; a min/max figure as ``f.*_min`` / ``f.*_max``), every actuator figure
(``a.*``), every limit's verdict (``ok.*``), ``pass`` (all verdicts), ``error`` (empty, or the
exception of a variant that could not run) and ``cpu_s`` (its CPU time, the only column that
differs between two runs). When a run ends, ``results.parquet`` holds every part's rows in the
campaign's order and the report is written (ebooster_tools.campaign_report).

Resume: the variants in the parts are the done set. A run started again on the same ``DIR`` runs
only the others, so a variant is recorded once and none is lost; a killed run loses at most the
variants finished since its last part (they run again). Ctrl-C or SIGTERM writes the finished
ones first. ``DIR/campaign.json`` keeps the campaign file and a hash of the parameter files: a
run on a ``DIR`` of another campaign, or of changed parameter files, stops with an error.

Each variant is a function of its inputs alone (its seed gives the sensor noise), so a run on a
cluster gives, bit for bit, the rows of a serial run (tests/test_campaign.py).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, TypeVar

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_plant.params import PlantParams
from ebooster_tools import acc_metrics, campaign_spec, offline
from ebooster_tools.campaign_spec import CampaignError, Variant

T = TypeVar("T")
R = TypeVar("R")

#: The parameter files a variant's run reads (ebooster_tools.offline.load_configs).
CONFIG_FILES = (
    "plant.yaml",
    "pressure_controller.yaml",
    "inverse_model.yaml",
    "acc_planner.yaml",
    "emergency_brake.yaml",
)
FLUSH_SECONDS = 30.0
#: Columns that differ between two runs of the same variant.
TIMING_COLUMNS = ("cpu_s",)


# --- one variant (on a worker) -----------------------------------------------------------------
def config_texts(config: Path) -> dict[str, str]:
    return {name: (config / name).read_text() for name in CONFIG_FILES}


def config_hash(texts: dict[str, str]) -> str:
    return hashlib.sha256(json.dumps(texts, sort_keys=True).encode()).hexdigest()[:16]


_CONFIG_DIRS: dict[str, Path] = {}


def _config_dir(texts: dict[str, str]) -> Path:
    """A folder with the parameter files ``texts`` (one per process and content)."""
    key = config_hash(texts)
    path = _CONFIG_DIRS.get(key)
    if path is None:
        path = Path(tempfile.mkdtemp(prefix=f"ebooster-config-{key}-"))
        for name, text in texts.items():
            (path / name).write_text(text)
        _CONFIG_DIRS[key] = path
    return path


def _figure_columns(prefix: str, figs: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, x in figs.items():
        if isinstance(x, tuple):
            out[f"{prefix}{k}_min"], out[f"{prefix}{k}_max"] = float(x[0]), float(x[1])
        elif isinstance(x, bool):
            out[f"{prefix}{k}"] = x
        else:
            out[f"{prefix}{k}"] = math.nan if x is None else float(x)
    return out


def run_variant(v: Variant, texts: dict[str, str]) -> dict[str, Any]:
    """One variant offline: its row of the results (see the module docstring)."""
    c0 = time.process_time()
    row: dict[str, Any] = {
        "index": v.index,
        "variant": v.id,
        "scenario": v.entry,
        "seed": v.seed,
        "fault": v.fault,
        "fault_t": v.fault_t,
    }
    row.update({f"in.{k}": x for k, x in v.inputs.items()})
    try:
        config = _config_dir(texts)
        sc = scenario_mod.parse(v.scenario, v.entry)
        pp0 = paramspec.load(PlantParams, config / "plant.yaml", "plant")
        pp = campaign_spec.plant_params(pp0, v)
        tr = offline.run(sc, config, plant_params=pp)
        figs = offline.figures(sc, tr, config)
        verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
        row.update(_figure_columns("f.", figs))
        row.update(_figure_columns("a.", dict(offline.actuator_figures(sc, tr))))
        row.update({f"ok.{vd.key}": vd.ok for vd in verdicts})
        row["pass"] = all(vd.ok for vd in verdicts)
        row["error"] = ""
    except Exception as exc:  # a variant that cannot run is a result too, not a lost run
        row["pass"] = False
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["cpu_s"] = time.process_time() - c0
    return row


# --- execution: serial or on Dask --------------------------------------------------------------
def execute(
    fn: Callable[..., R],
    items: Sequence[T],
    shared: dict[str, Any] | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    ready: Callable[[], None] | None = None,
) -> Iterator[tuple[int, R]]:
    """``fn(item, **shared)`` for every item, as (its index, the result) in the order they
    finish: in this process (``serial``), on the Dask cluster at ``scheduler``, or on a
    LocalCluster of ``workers`` single-threaded processes (default: one per core). ``shared``
    goes to each worker once. ``fn`` must be importable by the workers; ``ready`` is called
    when the tasks are submitted (the cluster is up)."""
    shared = shared or {}
    if serial:
        if ready is not None:
            ready()
        for i, item in enumerate(items):
            yield i, fn(item, **shared)
        return
    if not items:
        return
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.WARNING,
        )
    client = Client(cluster if cluster is not None else scheduler)
    try:
        kw = {k: client.scatter([x], broadcast=True)[0] for k, x in shared.items()}
        run = uuid.uuid4().hex[:8]
        keys = [f"{getattr(fn, '__name__', 'task')}-{run}-{i}" for i in range(len(items))]
        futures = client.map(fn, items, key=keys, **kw)
        if ready is not None:
            ready()
        index = {f.key: i for i, f in enumerate(futures)}
        for fut, result in as_completed(futures, with_results=True):
            yield index[fut.key], result
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --- the results -------------------------------------------------------------------------------
class Store:
    """The Parquet parts of a campaign's results in ``out/parts``."""

    def __init__(self, out: Path) -> None:
        self.parts = out / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        for tmp in self.parts.glob("*.tmp"):  # a part being written when a run was killed
            tmp.unlink()

    def files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def done(self) -> set[str]:
        out: set[str] = set()
        for f in self.files():
            out.update(pq.read_table(f, columns=["variant"]).column("variant").to_pylist())
        return out

    def write(self, rows: list[dict[str, Any]]) -> Path:
        files = self.files()
        n = int(files[-1].stem.split("-")[1]) + 1 if files else 1
        path = self.parts / f"part-{n:05d}.parquet"
        tmp = path.with_suffix(".tmp")
        pq.write_table(pa.Table.from_pylist(rows), tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        return path

    def table(self) -> pa.Table:
        """Every part's rows, sorted by the variants' index."""
        tables = [pq.read_table(f) for f in self.files()]
        if not tables:
            return pa.table({})
        t = pa.concat_tables(tables, promote_options="permissive")
        return t.sort_by("index")


def read_results(out: Path) -> pa.Table:
    return Store(out).table()


@dataclass
class Progress:
    """A line on the terminal: done / total, failed, rate, ETA (on a terminal it rewrites
    itself; otherwise one line every ``every`` seconds)."""

    total: int
    done: int
    every: float = 5.0
    failed: int = 0
    errors: int = 0
    _t0: float = 0.0
    _last: float = -math.inf
    _new: int = 0

    def __post_init__(self) -> None:
        self._t0 = time.monotonic()
        self.tty = sys.stdout.isatty()

    def add(self, row: dict[str, Any]) -> None:
        self.done += 1
        self._new += 1
        self.failed += not row["pass"]
        self.errors += bool(row["error"])
        now = time.monotonic()
        if now - self._last >= (0.5 if self.tty else self.every) or self.done == self.total:
            self._last = now
            self.show(now)

    def show(self, now: float) -> None:
        wall = now - self._t0
        rate = self._new / wall if wall > 0 else 0.0
        left = self.total - self.done
        eta = _clock(left / rate) if rate > 0 else "?"
        line = (
            f"[campaign] {self.done}/{self.total} ({100 * self.done / max(1, self.total):.0f} %)"
            f" | {self.failed} failed a limit, {self.errors} errors | {rate:.2f} variants/s"
            f" | elapsed {_clock(wall)} | ETA {eta}"
        )
        if self.tty:
            print("\r" + line, end="\n" if left == 0 else "", flush=True)
        else:
            print(line, flush=True)


def _clock(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class _Stop(Exception):
    """SIGTERM: end the run as Ctrl-C does."""


def _on_term(_sig: int, _frame: FrameType | None) -> None:
    raise _Stop


def run_campaign(
    file: Path,
    out: Path | None = None,
    *,
    config: Path = Path("config"),
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    batch: int = 25,
    limit: int | None = None,
    report: bool = True,
    timing: dict[str, float] | None = None,
) -> Path:
    """Run the campaign ``file`` into ``out`` (see the module docstring); ``limit``: stop after
    that many variants of this run (the rest stay for a later run); ``timing`` gets the wall
    time [s] to the tasks' submission (``start_s``, the cluster's start) and of the whole run
    (``wall_s``). Returns ``out``."""
    t0 = time.monotonic()
    timing = {} if timing is None else timing
    text = file.read_text()
    camp = campaign_spec.load(file, config)
    out = out or Path("campaigns") / camp.name
    texts = config_texts(config)
    meta = {
        "campaign": text,
        "file": str(file),
        "config": str(config.resolve()),
        "config_hash": "",
    }
    meta["config_hash"] = config_hash(texts)
    meta_path = out / "campaign.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if old["campaign"] != text or old["config_hash"] != meta["config_hash"]:
            what = "campaign file" if old["campaign"] != text else "parameter files"
            raise CampaignError(
                f"{out} holds the results of another {what} ({old['file']}); give another "
                "--out, or remove the folder to start again"
            )
    out.mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(meta, indent=1))
    store = Store(out)
    variants = camp.variants()
    done = store.done()
    todo = [v for v in variants if v.id not in done]
    n_done = len(variants) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    where = (
        "serial" if serial else (scheduler or f"LocalCluster, {workers or os.cpu_count()} workers")
    )
    print(
        f"[campaign] {camp.name}: {len(variants)} variants, {n_done} done, {len(todo)} to run "
        f"({where}); results in {out}",
        flush=True,
    )
    progress = Progress(n_done + len(todo), n_done)
    rows: list[dict[str, Any]] = []
    last_flush = time.monotonic()
    old_term = signal.signal(signal.SIGTERM, _on_term)
    try:
        results = execute(
            run_variant,
            todo,
            {"texts": texts},
            scheduler=scheduler,
            workers=workers,
            serial=serial,
            ready=lambda: timing.__setitem__("start_s", time.monotonic() - t0),
        )
        for _i, row in results:
            rows.append(row)
            progress.add(row)
            if len(rows) >= batch or time.monotonic() - last_flush >= FLUSH_SECONDS:
                store.write(rows)
                rows, last_flush = [], time.monotonic()
    except (KeyboardInterrupt, _Stop):
        print(f"\n[campaign] stopped: {len(rows)} finished variants written", flush=True)
        raise
    finally:
        if rows:
            store.write(rows)
        signal.signal(signal.SIGTERM, old_term)
    timing["wall_s"] = time.monotonic() - t0
    table = store.table()
    if table.num_rows == len(variants):
        pq.write_table(table, out / "results.parquet")
        if report:
            from ebooster_tools import campaign_report

            page = campaign_report.write(out, camp, table)
            print(f"[campaign] report: {page}", flush=True)
    return out


# --- one variant on the graph ------------------------------------------------------------------
def ros_value(x: Any) -> str:
    """A parameter value as ``-p name:=value`` takes it (a float always with a point)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        s = repr(x)
        if "." not in s and "inf" not in s and "nan" not in s:
            mant, _, exp = s.partition("e")
            s = f"{mant}.0" + (f"e{exp}" if exp else "")
        return s
    return str(x)


def rerun_command(out: Path, v: Variant, pp0: PlantParams, real_time: bool = False) -> list[str]:
    """The command that runs variant ``v`` alone on the node graph (``./run.sh``: lockstep
    unless ``real_time``, recorded to ``bags/<id>-<time>``, analysed to ``reports/``), after
    its scenario is written to ``out/variants/<id>.yaml``."""
    pp = campaign_spec.plant_params(pp0, v)
    nominal, mine = paramspec.to_flat(pp0), paramspec.to_flat(pp)
    args = []
    for k in sorted(mine):
        if mine[k] != nominal[k]:
            args += ["-p", f"plant:{k}:={ros_value(mine[k])}"]
    path = out / "variants" / f"{v.id}.yaml"
    return ["./run.sh", *(["--real-time"] if real_time else []), str(path), "--", *args]


def find_variant(out: Path, which: str) -> tuple[Variant, Path]:
    """A variant of ``out``'s campaign by id (or its start) or index, and its config folder."""
    meta = json.loads((out / "campaign.json").read_text())
    config = Path(meta["config"])
    camp = campaign_spec.parse(yaml.safe_load(meta["campaign"]), Path(meta["file"]).stem, config)
    variants = camp.variants()
    hits = [v for v in variants if v.id.startswith(which) or str(v.index) == which]
    if len(hits) != 1:
        raise CampaignError(f"{which!r} names {len(hits)} variants of {out} (give its id)")
    return hits[0], config


def rerun(out: Path, which: str, real_time: bool = False) -> int:
    v, config = find_variant(out, which)
    root = config.resolve().parent
    if not (root / "run.sh").exists():
        raise CampaignError(f"no run.sh beside {config}: rerun from the workspace")
    path = out / "variants" / f"{v.id}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    data = dict(v.scenario, name=f"{v.entry}-{v.id}")
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    pp0 = paramspec.load(PlantParams, config / "plant.yaml", "plant")
    cmd = rerun_command(out.resolve(), v, pp0, real_time)
    print(f"[campaign] variant {v.index} ({v.entry}, seed {v.seed}): {shlex.join(cmd)}")
    return subprocess.call(cmd, cwd=root)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["report"]:
        ap = argparse.ArgumentParser(prog="campaign report", description="write the report")
        ap.add_argument("out", type=Path)
        ns = ap.parse_args(argv[1:])
        from ebooster_tools import campaign_report

        meta = json.loads((ns.out / "campaign.json").read_text())
        camp = campaign_spec.parse(
            yaml.safe_load(meta["campaign"]), Path(meta["file"]).stem, Path(meta["config"])
        )
        print(campaign_report.write(ns.out, camp, read_results(ns.out)))
        return 0
    if argv[:1] == ["rerun"]:
        ap = argparse.ArgumentParser(prog="campaign rerun", description="one variant on the graph")
        ap.add_argument("out", type=Path)
        ap.add_argument("variant", help="its id (or the id's start) or its index")
        ap.add_argument("--real-time", action="store_true")
        ns = ap.parse_args(argv[1:])
        try:
            return rerun(ns.out, ns.variant, ns.real_time)
        except (CampaignError, OSError) as exc:
            print(f"campaign: {exc}", file=sys.stderr)
            return 2
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("file", type=Path, help="config/campaigns/<name>.yaml")
    ap.add_argument(
        "--scheduler", help="a Dask scheduler, tcp://HOST:8786 (default: LocalCluster)"
    )
    ap.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    ap.add_argument("--serial", action="store_true", help="in this process, one after another")
    ap.add_argument("--out", type=Path, help="results folder (default campaigns/<name>)")
    ap.add_argument("--config", type=Path, default=Path("config"))
    ap.add_argument("--batch", type=int, default=25, help="variants per Parquet part")
    ap.add_argument("--limit", type=int, help="run at most this many variants, then stop")
    ap.add_argument("--no-report", action="store_true")
    ns = ap.parse_args(argv)
    if ns.batch < 1 or (ns.workers is not None and ns.workers < 1):
        ap.error("--batch and --workers must be >= 1")
    try:
        run_campaign(
            ns.file,
            ns.out,
            config=ns.config,
            scheduler=ns.scheduler,
            workers=ns.workers,
            serial=ns.serial,
            batch=ns.batch,
            limit=ns.limit,
            report=not ns.no_report,
        )
    except CampaignError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, _Stop):
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
