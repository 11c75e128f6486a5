"""rosbag2 bags (folder + metadata.yaml + .mcap files): writing, streaming reading, recovery.

No ROS needed. Writing: :class:`BagWriter` puts raw CDR into MCAP files with
``mcap.writer.Writer`` (ros2msg schemas with their dependency closure, chunk compression zstd,
lz4 or none), splits by size or duration (``<bag>_0.mcap``, ``<bag>_1.mcap``, ... as ``ros2
bag record`` names them) and writes ``metadata.yaml`` (rosbag2 version 9) at the start, at
each split and on close, so a killed recorder still leaves a listed set of files;
:class:`GraphClockWriter` is the recorder's write path (log_time on the graph's clock).
Reading: :class:`BagReader` takes a bag folder (with or without metadata.yaml) or one .mcap
file, builds its types from the definitions embedded in the bag (rosbags' msg parser, no
workspace needed) and streams chunk by chunk (:mod:`mcapio`): bulk-decoded numpy columns per
topic (:mod:`bulk`) or raw messages in time order (replay). :func:`recover` makes a killed
recorder's bag whole.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import yaml
from mcap.writer import Writer
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ebooster_tools import mcapio
from ebooster_tools.bulk import BulkDecoder, common_columns

Columns = dict[str, np.ndarray]
_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available
SEP = "=" * 80 + "\n"


def qos_dict(reliable: bool, depth: int = 10, transient_local: bool = False) -> dict[str, Any]:
    """One offered QoS profile in rosbag2 v9 metadata form."""
    zero = {"sec": 0, "nsec": 0}
    return {
        "history": "keep_last",
        "depth": depth,
        "reliability": "reliable" if reliable else "best_effort",
        "durability": "transient_local" if transient_local else "volatile",
        "deadline": dict(zero),
        "lifespan": dict(zero),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(zero),
        "avoid_ros_namespace_conventions": False,
    }


@dataclass
class TopicMeta:
    name: str
    msgtype: str
    msgdef: str  # ros2msg text with dependencies (the MCAP schema)
    rihs01: str = ""
    qos: list[dict[str, Any]] = field(default_factory=list)
    count: int = 0


@dataclass
class FileStat:
    path: str
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0


def metadata_yaml(
    topics: Sequence[TopicMeta], files: Sequence[FileStat], custom: dict[str, str]
) -> str:
    starts = [f.start for f in files if f.count]
    ends = [f.end for f in files if f.count]
    start = min(starts) if starts else 0
    end = max(ends) if ends else 0
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": t.qos,
                    "type_description_hash": t.rihs01,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start if f.count else 0},
                "duration": {"nanoseconds": max(0, f.end - f.start) if f.count else 0},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": dict(custom) or None,
        "ros_distro": "jazzy",
    }
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(text)
    tmp.replace(path)


class BagWriter:
    """Writes a rosbag2 MCAP bag from raw CDR with ``mcap.writer.Writer``; see the module
    docstring.

    A chunk closes when it holds ``chunk_size`` [bytes] or spans ``chunk_interval`` [ns of log
    time], whichever first, or on :meth:`flush`; a closed chunk and its message indexes are
    handed to the OS at once, so a SIGKILL loses at most the open chunk. ``split_size`` [bytes]
    and ``split_duration`` [ns of log time]: start a new file (0 = never). log_time never
    decreases within a file: a message older than the file's newest (the graph's clock jumped
    back, e.g. a looped replay publishing /clock) starts a new file.
    """

    def __init__(
        self,
        path: Path,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        chunk_interval: int = 1_000_000_000,
        split_size: int = 0,
        split_duration: int = 0,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        if path.exists():
            raise FileExistsError(f"{path} exists; a bag is never overwritten")
        if compression not in mcapio.COMPRESSIONS:
            raise ValueError(f"compression must be one of zstd, lz4 or '' (none): {compression!r}")
        if split_size < 0 or split_duration < 0:
            raise ValueError("split_size and split_duration must be >= 0")
        if chunk_size <= 0 or chunk_interval <= 0:
            raise ValueError("chunk_size and chunk_interval must be > 0")
        path.mkdir(parents=True)
        self.path = path
        self.compression = compression
        self.chunk_size = chunk_size
        self.chunk_interval = chunk_interval
        self.split_size = split_size
        self.split_duration = split_duration
        self.custom = dict(custom_data or {})
        self.topics: list[TopicMeta] = []
        self.files: list[FileStat] = []
        self._f: BinaryIO | None = None
        self._w: Writer | None = None
        self._channels: dict[int, int] = {}  # topic id -> channel id in the open file
        self._pending = 0  # bytes of message records in the open chunk
        self._chunk_start = 0  # log time of the open chunk's first message
        self._open_file()

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        self._f = (self.path / name).open("xb")
        self._w = mcapio.writer(self._f, self.compression)
        self._f.flush()
        self.files.append(FileStat(name))
        self._channels = {}
        for i, t in enumerate(self.topics, start=1):
            self._declare(i, t)
        self.write_metadata()

    def _declare(self, tid: int, t: TopicMeta) -> None:
        assert self._w is not None
        sid = self._w.register_schema(t.msgtype, "ros2msg", t.msgdef.encode())
        meta = {"offered_qos_profiles": yaml.safe_dump(t.qos, sort_keys=False).strip()}
        self._channels[tid] = self._w.register_channel(t.name, "cdr", sid, meta)

    def add_topic(
        self,
        name: str,
        msgtype: str,
        msgdef: str,
        rihs01: str = "",
        qos: list[dict[str, Any]] | None = None,
    ) -> int:
        """Declare a topic; returns its id for :meth:`write`. ``msgdef``: the ros2msg text
        with its dependencies (:func:`ebooster_tools.typestore.msgdef`)."""
        if any(t.name == name for t in self.topics):
            raise ValueError(f"topic {name} added twice")
        t = TopicMeta(name, msgtype, msgdef, rihs01, list(qos or []))
        self.topics.append(t)
        self._declare(len(self.topics), t)
        self.write_metadata()  # a killed recorder's bag still lists its topics
        return len(self.topics)

    def write(self, topic_id: int, log_time: int, data: bytes) -> None:
        """One message, raw CDR, received at ``log_time`` [ns]."""
        if self._w is None or self._f is None:
            raise ValueError("bag closed")
        f = self.files[-1]
        if f.count and (
            log_time < f.end
            or (self.split_size and self._f.tell() + self._pending >= self.split_size)
            or (self.split_duration and log_time - f.start >= self.split_duration)
        ):
            self._close_file()
            self._open_file()
            f = self.files[-1]
        assert self._w is not None
        t = self.topics[topic_id - 1]
        self._w.add_message(self._channels[topic_id], log_time, data, log_time, t.count)
        t.count += 1
        if not self._pending:
            self._chunk_start = log_time
        self._pending += len(data) + 31
        if not f.count:
            f.start = log_time
        f.count += 1
        f.end = log_time  # never less than before in this file (checked above)
        if self._pending >= self.chunk_size or log_time - self._chunk_start >= self.chunk_interval:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS now (the recorder calls it on a
        wall-clock timer too, so a quiet graph's last messages reach the disk)."""
        if self._w is not None and self._pending:
            self._w.flush()  # type: ignore[no-untyped-call]
            self._pending = 0

    def _close_file(self) -> None:
        if self._w is not None and self._f is not None:
            self._w.finish()  # type: ignore[no-untyped-call]
            self._f.close()
        self._w, self._f, self._pending = None, None, 0

    def write_metadata(self) -> None:
        _write_atomic(
            self.path / "metadata.yaml", metadata_yaml(self.topics, self.files, self.custom)
        )

    @property
    def message_count(self) -> int:
        return sum(f.count for f in self.files)

    def close(self) -> None:
        self._close_file()
        self.write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class GraphClockWriter:
    """A recorder's write path: each message's log_time is its receive time on the graph's
    clock, the node clock's reading ``now_ns`` [ns] when it was taken from the subscription.

    With ``use_sim_time`` the node clock reads 0 until the recorder's first /clock. Messages
    received before then are held and written at the clock's first reading, the earliest time
    on the graph's clock at which the recorder holds them. (Stamping them with the wall clock
    instead puts them ahead of the sim time that follows, by the few ms sim time trails the
    wall in a real-time run.) A hold is bounded: when ``limit`` messages wait, or on
    :meth:`close`, the clock has not started and they are written at the wall clock's reading
    (``wall_ns()``, read only then); if sim time then starts behind it, the bag starts a new
    file there (:class:`BagWriter`), so nothing is lost and log_time still never decreases in
    a file.
    """

    def __init__(
        self, writer: BagWriter, wall_ns: Callable[[], int], limit: int = 100_000
    ) -> None:
        if limit < 1:
            raise ValueError(f"limit must be >= 1, got {limit}")
        self.writer = writer
        self.wall_ns = wall_ns
        self.limit = limit
        self.held: list[tuple[int, bytes]] = []
        self.released_at_wall = 0  # messages written at the wall clock's time

    def write(self, topic_id: int, now_ns: int, data: bytes) -> None:
        if now_ns > 0:
            if self.held:
                self._release(now_ns)
            self.writer.write(topic_id, now_ns, data)
            return
        self.held.append((topic_id, data))
        if len(self.held) >= self.limit:
            self.released_at_wall += len(self.held)
            self._release(self.wall_ns())

    def _release(self, t: int) -> None:
        for tid, data in self.held:
            self.writer.write(tid, t, data)
        self.held = []

    def close(self) -> None:
        """Write what is held (at the wall clock's time: the clock never started) and close
        the bag."""
        if self.held:
            self.released_at_wall += len(self.held)
            self._release(self.wall_ns())
        self.writer.close()


def _natural(p: Path) -> tuple[Any, ...]:
    return tuple(int(x) if x.isdigit() else x for x in re.split(r"(\d+)", p.name))


def bag_files(path: Path) -> list[Path]:
    """The .mcap files of a bag folder (in metadata order when it lists them) or one file."""
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such bag")
    meta = path / "metadata.yaml"
    found = sorted(path.glob("*.mcap"), key=_natural)
    if meta.exists():
        try:
            info = yaml.load(meta.read_text(), Loader=_Loader)["rosbag2_bagfile_information"]
            listed = [path / p for p in info.get("relative_file_paths", [])]
        except (yaml.YAMLError, KeyError, TypeError):
            listed = []
        if listed and all(p.exists() for p in listed):
            extra = [p for p in found if p not in listed]
            return listed + extra
    if not found:
        raise FileNotFoundError(f"{path}: no .mcap files (only MCAP storage is read)")
    return found


def typestore_from_schemas(schemas: dict[str, tuple[str, str]]) -> Typestore:
    """A rosbags type store built only from definitions found in the bag."""
    ts = get_typestore(Stores.EMPTY)
    types: dict[str, Any] = {}
    for msgtype, (encoding, text) in schemas.items():
        if encoding == "ros2msg":
            types.update(get_types_from_msg(text, msgtype))
        elif encoding == "ros2idl":
            for part in text.split(SEP) if text.startswith(SEP) else [text]:
                if part.startswith("IDL: "):
                    part = part.split("\n", 1)[1]
                if part.strip():
                    types.update(get_types_from_idl(part))
    ts.register(types)
    return ts


@dataclass
class Batch:
    """The messages of one topic in one chunk: log times [ns] and decoded columns."""

    topic: str
    t: np.ndarray
    columns: Columns


class BagReader:
    """Streaming reader of a rosbag2 MCAP bag; see the module docstring."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.readers = [mcapio.McapReader(p) for p in self.files]
        self.complete = all(r.complete for r in self.readers)
        self.topics: dict[str, TopicMeta] = {}
        self._chan: list[dict[int, str]] = []  # per file: channel id -> topic
        schemas: dict[str, tuple[str, str]] = {}
        for r in self.readers:
            s = r.summary
            cmap: dict[int, str] = {}
            for cid, ch in s.channels.items():
                sch = s.schemas.get(ch.schema_id)
                msgtype = _ros2_name(sch.name) if sch else ""
                cmap[cid] = ch.topic
                if ch.topic not in self.topics:
                    qos: list[dict[str, Any]] = []
                    if "offered_qos_profiles" in ch.metadata:
                        try:
                            qos = (
                                yaml.load(ch.metadata["offered_qos_profiles"], Loader=_Loader)
                                or []
                            )
                        except yaml.YAMLError:
                            qos = []
                    text = sch.data.decode() if sch else ""
                    self.topics[ch.topic] = TopicMeta(ch.topic, msgtype, text, "", qos)
                    if sch and msgtype not in schemas:
                        schemas[msgtype] = (sch.encoding, text)
                self.topics[ch.topic].count += s.counts.get(cid, 0)
            self._chan.append(cmap)
        self.typestore = typestore_from_schemas(schemas)
        stats = [r.summary for r in self.readers if r.summary.message_count]
        self.start_time = min((s.start_time for s in stats), default=0)
        self.end_time = max((s.end_time for s in stats), default=0)
        self._decoders: dict[str, BulkDecoder] = {}

    @property
    def duration(self) -> float:
        return max(0, self.end_time - self.start_time) * 1e-9

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        for r in self.readers:
            r.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        return self.typestore.deserialize_cdr(raw, msgtype)

    def decoder(self, topic: str) -> BulkDecoder:
        if topic not in self._decoders:
            mt = self.topics[topic].msgtype

            def fallback(raw: bytes, mt: str = mt) -> Any:
                return self.deserialize(raw, mt)

            self._decoders[topic] = BulkDecoder(self.typestore.fielddefs, mt, fallback)
        return self._decoders[topic]

    def _selected(
        self, topics: Sequence[str] | None
    ) -> list[tuple[mcapio.McapReader, dict[int, str], set[int]]]:
        out = []
        for r, cmap in zip(self.readers, self._chan, strict=True):
            ids = {c for c, t in cmap.items() if topics is None or t in topics}
            out.append((r, cmap, ids))
        return out

    def _chunks(
        self, topics: Sequence[str] | None, progress: Callable[[float], None] | None
    ) -> Iterator[tuple[mcapio.ChunkData, dict[int, str]]]:
        sel = self._selected(topics)
        work = [(info, r, cmap, ids) for r, cmap, ids in sel if ids for info in r.chunk_infos()]
        work.sort(key=lambda w: w[0].message_start_time)
        total = sum(w[0].chunk_length for w in work) or 1
        done = 0
        for info, r, cmap, ids in work:
            done += info.chunk_length
            if info.message_index_offsets and not (set(info.message_index_offsets) & ids):
                continue
            yield r.read_chunk(info, ids), cmap
            if progress is not None:
                progress(done / total)

    def batches(
        self,
        fields: dict[str, Sequence[str] | None],
        progress: Callable[[float], None] | None = None,
    ) -> Iterator[Batch]:
        """Per chunk and topic: log times and the chosen fields (None: all) as numpy columns."""
        topics = [t for t in fields if t in self.topics]
        for chunk, cmap in self._chunks(topics, progress):
            buf = np.frombuffer(chunk.data, dtype=np.uint8)
            for cid, idx in chunk.index.items():
                topic = cmap[cid]
                offs = idx["off"].astype(np.int64)
                sizes = mcapio.message_lengths(chunk, offs)
                cols = self.decoder(topic).decode(
                    buf, mcapio.payload_offset(offs), sizes, fields[topic]
                )
                yield Batch(topic, idx["t"].astype(np.int64), cols)

    def read(
        self,
        fields: dict[str, Sequence[str] | None],
        progress: Callable[[float], None] | None = None,
    ) -> dict[str, tuple[np.ndarray, Columns]]:
        """Whole topics in memory (small bags, tests): topic -> (log times, columns)."""
        parts: dict[str, list[Batch]] = {}
        for b in self.batches(fields, progress):
            parts.setdefault(b.topic, []).append(b)
        out = {}
        for topic, bs in parts.items():
            t = np.concatenate([b.t for b in bs])
            order = np.argsort(t, kind="stable")
            names = common_columns([b.columns for b in bs])
            cols = {k: np.concatenate([b.columns[k] for b in bs])[order] for k in names}
            out[topic] = (t[order], cols)
        return out

    def raw_messages(
        self, topics: Sequence[str] | None = None, progress: Callable[[float], None] | None = None
    ) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time [ns], raw CDR) in log-time order within each chunk, chunks by start."""
        for chunk, cmap in self._chunks(topics, progress):
            if not chunk.index:
                continue
            cids = np.concatenate(
                [np.full(len(a), c, dtype=np.int64) for c, a in chunk.index.items()]
            )
            idx = np.concatenate(list(chunk.index.values()))
            order = np.argsort(idx["t"], kind="stable")
            offs = idx["off"].astype(np.int64)[order]
            sizes = mcapio.message_lengths(chunk, offs)
            data = chunk.data
            for cid, t, o, n in zip(
                cids[order].tolist(),
                idx["t"][order].tolist(),
                mcapio.payload_offset(offs).tolist(),
                sizes.tolist(),
                strict=True,
            ):
                yield cmap[cid], t, data[o : o + n]


def _ros2_name(name: str) -> str:
    """'pkg/Name' (ros2 bag record) or 'pkg/msg/Name' (rosbags) -> 'pkg/msg/Name'."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def _rihs01(r: BagReader, t: TopicMeta) -> str:
    """The type's RIHS01 hash, computed from the definition embedded in the bag."""
    try:
        return str(r.typestore.hash_rihs01(t.msgtype))
    except (KeyError, ValueError):
        return ""


def recover(path: Path) -> list[str]:
    """Make a killed recorder's bag whole: close each torn .mcap file, rewrite metadata.yaml.

    Returns a line per file saying what was done. Works on any MCAP rosbag2 folder (also to
    write a missing metadata.yaml: ``reindex``).
    """
    lines = []
    for p in bag_files(path):
        try:
            changed, s = mcapio.recover(p)
        except mcapio.McapError as exc:
            lines.append(f"{p.name}: cannot recover: {exc}")
            continue
        lines.append(
            f"{p.name}: {'recovered' if changed else 'intact'}, {s.message_count} messages, "
            f"{len(s.chunks)} chunks"
        )
    if path.is_dir():
        reindex(path)
        lines.append("metadata.yaml rewritten")
    return lines


def reindex(path: Path) -> None:
    """Write metadata.yaml from the .mcap files of a bag folder (which must be complete)."""
    with BagReader(path) as r:
        old_custom: dict[str, str] = {}
        meta = path / "metadata.yaml"
        if meta.exists():
            try:
                info = yaml.load(meta.read_text(), Loader=_Loader)["rosbag2_bagfile_information"]
                old_custom = dict(info.get("custom_data") or {})
                hashes = {
                    t["topic_metadata"]["name"]: t["topic_metadata"].get(
                        "type_description_hash", ""
                    )
                    for t in info.get("topics_with_message_count", [])
                }
            except (yaml.YAMLError, KeyError, TypeError):
                hashes = {}
        else:
            hashes = {}
        files = []
        for p, rd in zip(r.files, r.readers, strict=True):
            s = rd.summary
            files.append(FileStat(p.name, s.start_time, s.end_time, s.message_count))
        topics = list(r.topics.values())
        for t in topics:
            t.rihs01 = hashes.get(t.name) or _rihs01(r, t)
        _write_atomic(meta, metadata_yaml(topics, files, old_custom))


def restamp(raw: bytes, shift_ns: int) -> bytes:
    """Shift the ``header.stamp`` of a stamped message's CDR by ``shift_ns``; a zero stamp
    ("now") stays zero. The header is the first field: int32 sec, uint32 nanosec at byte 4."""
    if len(raw) < 12:
        return raw
    end = "<" if raw[1] in (1, 3) else ">"
    sec, nsec = struct.unpack_from(end + "iI", raw, 4)
    if sec == 0 and nsec == 0:
        return raw
    t = sec * 1_000_000_000 + nsec + shift_ns
    out = bytearray(raw)
    struct.pack_into(end + "iI", out, 4, t // 1_000_000_000, t % 1_000_000_000)
    return bytes(out)


def scenario_epoch(reader: BagReader) -> int:
    """Sim time [ns] of scenario time zero of the run in the bag.

    From /ebooster/state (the plant stamps sample ``seq`` at epoch + seq x period), else the
    first /clock value, else the bag's first log time.
    """
    if "/ebooster/state" in reader.topics:
        cols = ["header.stamp.sec", "header.stamp.nanosec", "seq"]
        for b in reader.batches({"/ebooster/state": cols}):
            c = b.columns
            stamp = c["header.stamp.sec"].astype(np.int64) * 1_000_000_000 + c[
                "header.stamp.nanosec"
            ].astype(np.int64)
            seq = c["seq"].astype(np.int64)
            dq, ds = np.diff(seq), np.diff(stamp)
            if (dq > 0).any():
                steps = np.sort(ds[dq > 0] // dq[dq > 0])
                period = int(steps[len(steps) // 2])  # robust to an irregular first sample
                e = np.sort(stamp - seq * period)
                return int(e[len(e) // 2])  # integer median: ns epochs exceed float precision
    if "/clock" in reader.topics:
        for b in reader.batches({"/clock": ["clock.sec", "clock.nanosec"]}):
            c = b.columns
            return int(c["clock.sec"][0]) * 1_000_000_000 + int(c["clock.nanosec"][0])
    return reader.start_time
