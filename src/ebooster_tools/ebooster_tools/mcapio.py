"""Minimal MCAP (v0) writer and reader for rosbag2 bags; no ROS, no rosbags.

Why our own: the recorder must (a) compress chunks with zstd or lz4 (rosbags' writer has zstd
only, the `mcap` package needs `zstandard`, which is not installed), (b) put each finished chunk
on disk at once, so that a SIGKILL loses at most the chunk being filled, and (c) the analysis
needs the per-chunk message indexes as numpy arrays (bulk decoding). Records follow the MCAP
specification (https://mcap.dev/spec): schemas and channels are written as top-level records
before the first chunk that uses them, every chunk is followed by its message indexes, and
the summary (schemas, channels, chunk indexes, statistics, summary offsets) plus the footer are
written on close. A file without footer (writer killed) is scanned record by record up to its
last complete chunk; :func:`recover` then appends the summary so any MCAP reader accepts it.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import lz4.frame  # type: ignore[import-untyped]
import numpy as np

try:  # Python 3.14+
    from compression import zstd  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - the venv's Python
    from backports import zstd  # type: ignore[no-redef]

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MSG_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F
COMPRESSIONS = ("", "zstd", "lz4")

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log_time, publish_time
_INDEX_DTYPE = np.dtype([("t", "<u8"), ("off", "<u8")])


class McapError(Exception):
    """A file that is not MCAP, or a record that contradicts the specification."""


def _str(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _bytes(b: bytes) -> bytes:
    return _U32.pack(len(b)) + b


def _record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


def _map_str(d: dict[str, str]) -> bytes:
    inner = b"".join(_str(k) + _str(v) for k, v in d.items())
    return _bytes(inner)


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes

    def record(self) -> bytes:
        return _record(
            OP_SCHEMA,
            _U16.pack(self.id) + _str(self.name) + _str(self.encoding) + _bytes(self.data),
        )


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    encoding: str
    metadata: dict[str, str]

    def record(self) -> bytes:
        body = _U16.pack(self.id) + _U16.pack(self.schema_id) + _str(self.topic)
        return _record(OP_CHANNEL, body + _str(self.encoding) + _map_str(self.metadata))


@dataclass
class ChunkInfo:
    """One chunk as the summary's chunk index describes it."""

    start_time: int
    end_time: int
    offset: int  # of the chunk record in the file
    length: int  # of the chunk record
    index_offsets: dict[int, int]  # channel id -> offset of its message index record
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int

    def record(self) -> bytes:
        idx = b"".join(_U16.pack(c) + _U64.pack(o) for c, o in sorted(self.index_offsets.items()))
        body = struct.pack("<QQQQ", self.start_time, self.end_time, self.offset, self.length)
        body += _bytes(idx) + _U64.pack(self.index_length) + _str(self.compression)
        return _record(
            OP_CHUNK_INDEX, body + struct.pack("<QQ", self.compressed_size, self.uncompressed_size)
        )


@dataclass
class Summary:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkInfo] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    start_time: int = 0
    end_time: int = 0

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        return bytes(zstd.compress(data))
    if compression == "lz4":
        return bytes(lz4.frame.compress(data))
    return data


def decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        out = data
    elif compression == "zstd":
        out = zstd.decompress(data)
    elif compression == "lz4":
        out = lz4.frame.decompress(data)
    else:
        raise McapError(f"unsupported chunk compression {compression!r}")
    if len(out) != size:
        raise McapError(f"chunk decompressed to {len(out)} bytes, header says {size}")
    return bytes(out)


def write_summary(f: BinaryIO, s: Summary) -> None:
    """DataEnd, summary section and footer at the current position of ``f``."""
    f.write(_record(OP_DATA_END, _U32.pack(0)))
    summary_start = f.tell()
    groups: list[tuple[int, int, int]] = []
    for op, recs in (
        (OP_SCHEMA, [x.record() for x in s.schemas.values()]),
        (OP_CHANNEL, [x.record() for x in s.channels.values()]),
        (OP_CHUNK_INDEX, [x.record() for x in s.chunks]),
    ):
        if recs:
            start = f.tell()
            f.write(b"".join(recs))
            groups.append((op, start, f.tell() - start))
    start = f.tell()
    counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(s.counts.items()))
    stats = struct.pack(
        "<QHIIII", s.message_count, len(s.schemas), len(s.channels), 0, 0, len(s.chunks)
    )
    stats += struct.pack("<QQ", s.start_time, s.end_time) + _bytes(counts)
    f.write(_record(OP_STATISTICS, stats))
    groups.append((OP_STATISTICS, start, f.tell() - start))
    offsets_start = f.tell()
    for op, start, length in groups:
        f.write(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length)))
    f.write(_record(OP_FOOTER, struct.pack("<QQI", summary_start, offsets_start, 0)))
    f.write(MAGIC)


class McapWriter:
    """Writes one chunked MCAP file (profile ``ros2``).

    ``chunk_size`` [bytes] and ``chunk_interval`` [ns of log time] bound a chunk: whichever comes
    first closes it, and a closed chunk is flushed to the OS at once (a SIGKILL then loses at most
    the open chunk). ``fsync`` also forces it to the disk (power loss), at a cost per chunk.
    """

    def __init__(
        self,
        path: Path,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        chunk_interval: int = 1_000_000_000,
        fsync: bool = False,
        library: str = "ebooster_tools",
    ) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")
        if chunk_size <= 0 or chunk_interval <= 0:
            raise ValueError("chunk_size and chunk_interval must be > 0")
        self.path = path
        self.compression = compression
        self.chunk_size = chunk_size
        self.chunk_interval = chunk_interval
        self.fsync = fsync
        self.f = path.open("xb")
        self.f.write(MAGIC + _record(OP_HEADER, _str("ros2") + _str(library)))
        self.f.flush()
        self.summary = Summary(start_time=2**64 - 1)
        self._buf = bytearray()
        self._index: dict[int, list[int]] = {}
        self._chunk_start = 2**64 - 1
        self._chunk_end = 0
        self._seq = 0
        self.bytes_written = self.f.tell()

    def add_schema(self, schema: Schema) -> None:
        self.summary.schemas[schema.id] = schema
        self.f.write(schema.record())

    def add_channel(self, channel: Channel) -> None:
        self.summary.channels[channel.id] = channel
        self.summary.counts.setdefault(channel.id, 0)
        self.f.write(channel.record())
        self.f.flush()  # a killed writer's file still names the topic

    def write(self, channel_id: int, log_time: int, data: bytes, publish_time: int = -1) -> None:
        if log_time < self._chunk_start:
            self._chunk_start = log_time
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = []
        idx.append(log_time)
        idx.append(len(self._buf))
        self._seq += 1
        pub = log_time if publish_time < 0 else publish_time
        self._buf += _MSG.pack(OP_MESSAGE, 22 + len(data), channel_id, self._seq, log_time, pub)
        self._buf += data
        self.summary.counts[channel_id] = self.summary.counts.get(channel_id, 0) + 1
        if len(self._buf) >= self.chunk_size or self._chunk_end - self._chunk_start >= (
            self.chunk_interval
        ):
            self.flush_chunk()

    def write_block(self, channel_id: int, log_times: np.ndarray, payload: np.ndarray) -> None:
        """Many messages of one channel at once: ``payload`` is (n, size) uint8 raw CDR, all of
        one size (the synthetic-bag generator and converters use it; same records as write)."""
        n, size = payload.shape
        if n == 0:
            return
        t = np.asarray(log_times, dtype="<u8")
        rec = np.zeros(
            n,
            dtype=np.dtype(
                [
                    ("op", "u1"),
                    ("len", "<u8"),
                    ("cid", "<u2"),
                    ("seq", "<u4"),
                    ("t", "<u8"),
                    ("pub", "<u8"),
                    ("data", "u1", (size,)),
                ]
            ),
        )
        rec["op"], rec["len"], rec["cid"] = OP_MESSAGE, 22 + size, channel_id
        rec["seq"] = np.arange(self._seq + 1, self._seq + 1 + n) & 0xFFFFFFFF
        rec["t"], rec["pub"], rec["data"] = t, t, payload
        self._seq += n
        base = len(self._buf)
        idx = self._index.setdefault(channel_id, [])
        offs = base + np.arange(n, dtype=np.int64) * rec.dtype.itemsize
        pairs = np.empty(2 * n, dtype=np.int64)
        pairs[0::2], pairs[1::2] = t.astype(np.int64), offs
        idx.extend(pairs.tolist())
        self._buf += rec.tobytes()
        self._chunk_start = min(self._chunk_start, int(t.min()))
        self._chunk_end = max(self._chunk_end, int(t.max()))
        self.summary.counts[channel_id] = self.summary.counts.get(channel_id, 0) + n
        if len(self._buf) >= self.chunk_size or self._chunk_end - self._chunk_start >= (
            self.chunk_interval
        ):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the open chunk and its message indexes; hand them to the OS."""
        if not self._buf:
            return
        raw = bytes(self._buf)
        data = _compress(raw, self.compression)
        head = struct.pack("<QQQI", self._chunk_start, self._chunk_end, len(raw), zlib.crc32(raw))
        rec = _record(OP_CHUNK, head + _str(self.compression) + _U64.pack(len(data)) + data)
        offset = self.f.tell()
        self.f.write(rec)
        index_offsets: dict[int, int] = {}
        pos = offset + len(rec)
        parts = []
        for cid, entries in self._index.items():
            arr = np.asarray(entries, dtype="<u8").tobytes()
            r = _record(OP_MSG_INDEX, _U16.pack(cid) + _bytes(arr))
            index_offsets[cid] = pos
            pos += len(r)
            parts.append(r)
        self.f.write(b"".join(parts))
        self.f.flush()
        if self.fsync:
            import os

            os.fsync(self.f.fileno())
        s = self.summary
        s.chunks.append(
            ChunkInfo(
                self._chunk_start,
                self._chunk_end,
                offset,
                len(rec),
                index_offsets,
                pos - offset - len(rec),
                self.compression,
                len(data),
                len(raw),
            )
        )
        s.start_time = min(s.start_time, self._chunk_start)
        s.end_time = max(s.end_time, self._chunk_end)
        self._buf = bytearray()
        self._index = {}
        self._chunk_start, self._chunk_end = 2**64 - 1, 0
        self.bytes_written = pos

    @property
    def pending_bytes(self) -> int:
        return len(self._buf)

    def close(self) -> Summary:
        self.flush_chunk()
        if not self.summary.chunks:
            self.summary.start_time = 0
        write_summary(self.f, self.summary)
        self.f.close()
        return self.summary


@dataclass
class Chunk:
    """A chunk's records, decompressed, with each channel's (log time, record offset) arrays."""

    data: bytes
    index: dict[int, np.ndarray]  # channel id -> structured array (t, off), in log-time order


class McapReader:
    """Reads an MCAP file: summary when the footer is intact, else a tolerant linear scan.

    After a scan ``complete`` is False and ``valid_end`` is the file offset after the last whole
    chunk (and its message indexes); data behind it is the torn tail of a killed writer.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.f = path.open("rb")
        head = self.f.read(len(MAGIC))
        if head != MAGIC:
            self.f.close()
            raise McapError(f"{path}: not an MCAP file (bad magic)")
        self.profile = ""
        self.library = ""
        self.summary = Summary()
        self.complete = False
        self.valid_end = 0
        self._loose: list[ChunkInfo] = []  # pseudo chunks of unchunked messages
        size = path.stat().st_size
        if size >= 2 * len(MAGIC) + 29 and self._read_footer(size):
            self.complete = True
        else:
            self._scan(size)

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> McapReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- parsing helpers -------------------------------------------------------------------
    @staticmethod
    def _parse_str(b: bytes, pos: int) -> tuple[str, int]:
        (n,) = _U32.unpack_from(b, pos)
        return b[pos + 4 : pos + 4 + n].decode(), pos + 4 + n

    def _parse(self, op: int, body: bytes, offset: int) -> None:
        s = self.summary
        if op == OP_HEADER:
            self.profile, pos = self._parse_str(body, 0)
            self.library, _ = self._parse_str(body, pos)
        elif op == OP_SCHEMA:
            (sid,) = _U16.unpack_from(body, 0)
            name, pos = self._parse_str(body, 2)
            enc, pos = self._parse_str(body, pos)
            (n,) = _U32.unpack_from(body, pos)
            s.schemas[sid] = Schema(sid, name, enc, bytes(body[pos + 4 : pos + 4 + n]))
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, pos = self._parse_str(body, 4)
            enc, pos = self._parse_str(body, pos)
            (n,) = _U32.unpack_from(body, pos)
            pos += 4
            end = pos + n
            meta: dict[str, str] = {}
            while pos < end:
                k, pos = self._parse_str(body, pos)
                v, pos = self._parse_str(body, pos)
                meta[k] = v
            s.channels[cid] = Channel(cid, sid, topic, enc, meta)
        elif op == OP_CHUNK_INDEX:
            st, et, off, length = struct.unpack_from("<QQQQ", body, 0)
            (n,) = _U32.unpack_from(body, 32)
            pos = 36
            offs = {}
            for i in range(n // 10):
                c, o = struct.unpack_from("<HQ", body, pos + 10 * i)
                offs[c] = o
            pos += n
            (ilen,) = _U64.unpack_from(body, pos)
            comp, pos = self._parse_str(body, pos + 8)
            csize, usize = struct.unpack_from("<QQ", body, pos)
            s.chunks.append(ChunkInfo(st, et, off, length, offs, ilen, comp, csize, usize))
        elif op == OP_STATISTICS:
            (count,) = _U64.unpack_from(body, 0)
            st, et = struct.unpack_from("<QQ", body, 26)
            (n,) = _U32.unpack_from(body, 42)
            for i in range(n // 10):
                c, k = struct.unpack_from("<HQ", body, 46 + 10 * i)
                s.counts[c] = k
            s.start_time, s.end_time = st, et

    def _read_footer(self, size: int) -> bool:
        self.f.seek(size - len(MAGIC) - 29)
        tail = self.f.read()
        if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
            return False
        summary_start, _, _ = struct.unpack_from("<QQI", tail, 9)
        self.f.seek(len(MAGIC))
        op, n = _REC.unpack(self.f.read(9))
        self._parse(op, self.f.read(n), len(MAGIC))
        if summary_start == 0:
            self._scan(size)
            return True
        self.f.seek(summary_start)
        blob = self.f.read(size - len(MAGIC) - 29 - summary_start)
        pos = 0
        while pos + 9 <= len(blob):
            op, n = _REC.unpack_from(blob, pos)
            self._parse(op, blob[pos + 9 : pos + 9 + n], summary_start + pos)
            pos += 9 + n
        if not self.summary.chunks and self.summary.message_count:
            self._scan(size)  # unchunked file: find the messages
        self.valid_end = summary_start
        return True

    def _scan(self, size: int) -> None:
        """Linear scan of the data section; stops quietly at a torn record."""
        s = self.summary
        s.chunks.clear()
        counts: dict[int, int] = {}
        pos = len(MAGIC)
        last_good = pos
        loose = bytearray()
        loose_idx: dict[int, list[int]] = {}
        self.f.seek(pos)
        pending: ChunkInfo | None = None
        while pos + 9 <= size:
            self.f.seek(pos)
            op, n = _REC.unpack(self.f.read(9))
            if pos + 9 + n > size or op == 0 or op > 0x10:
                break
            if op == OP_FOOTER or op == OP_DATA_END:
                last_good = pos
                break
            body = self.f.read(n)
            if op == OP_CHUNK:
                st, et, usize, _ = struct.unpack_from("<QQQI", body, 0)
                comp, p = self._parse_str(body, 28)
                (csize,) = _U64.unpack_from(body, p)
                if p + 8 + csize > len(body):
                    break
                pending = ChunkInfo(st, et, pos, 9 + n, {}, 0, comp, csize, usize)
                s.chunks.append(pending)
            elif op == OP_MSG_INDEX and pending is not None:
                (cid,) = _U16.unpack_from(body, 0)
                pending.index_offsets[cid] = pos
                pending.index_length = pos + 9 + n - (pending.offset + pending.length)
                (nb,) = _U32.unpack_from(body, 2)
                counts[cid] = counts.get(cid, 0) + nb // 16
            elif op == OP_MESSAGE:
                cid, _, t, _ = struct.unpack_from("<HIQQ", body, 0)
                loose_idx.setdefault(cid, []).extend((t, len(loose)))
                loose += _REC.pack(op, n) + body
                counts[cid] = counts.get(cid, 0) + 1
            else:
                if op in (OP_SCHEMA, OP_CHANNEL, OP_HEADER):
                    self._parse(op, body, pos)
                pending = None if op not in (OP_MSG_INDEX,) else pending
            pos += 9 + n
            last_good = pos
        self.valid_end = last_good
        known = set(s.channels)
        if any(set(c.index_offsets) - known for c in s.chunks) or (s.chunks and not known):
            # writers such as ros2 bag's put schemas and channels inside the chunks
            for c in s.chunks:
                self._parse_inner(c)
        if s.chunks:
            # The newest chunk's message indexes may be torn or missing (the writer was killed
            # between the chunk and its indexes): forget them, its records are scanned instead.
            last = s.chunks[-1]
            for cid in last.index_offsets:
                self.f.seek(last.index_offsets[cid] + 11)
                (nb,) = _U32.unpack(self.f.read(4))
                counts[cid] -= nb // 16
            last.index_offsets, last.index_length = {}, 0
            self.valid_end = last.offset + last.length
            for cid, a in self.read_chunk(last).index.items():
                counts[cid] = counts.get(cid, 0) + len(a)
        if loose:
            self._loose_data = bytes(loose)
            self._loose_index = {
                c: np.asarray(v, dtype="<u8").view(_INDEX_DTYPE) for c, v in loose_idx.items()
            }
        if not s.counts:
            s.counts = counts
        if s.chunks:
            s.start_time = min(c.start_time for c in s.chunks)
            s.end_time = max(c.end_time for c in s.chunks)
        if loose:
            ts = np.concatenate([a["t"] for a in self._loose_index.values()])
            s.start_time = int(ts.min()) if not s.chunks else min(s.start_time, int(ts.min()))
            s.end_time = max(s.end_time, int(ts.max()))

    def _parse_inner(self, info: ChunkInfo) -> None:
        self.f.seek(info.offset + 9)
        body = self.f.read(info.length - 9)
        _, _, usize, _ = struct.unpack_from("<QQQI", body, 0)
        comp, p = self._parse_str(body, 28)
        (csize,) = _U64.unpack_from(body, p)
        data = decompress(body[p + 8 : p + 8 + csize], comp, usize)
        pos = 0
        while pos + 9 <= len(data):
            op, n = _REC.unpack_from(data, pos)
            if op in (OP_SCHEMA, OP_CHANNEL):
                self._parse(op, data[pos + 9 : pos + 9 + n], pos)
            pos += 9 + n

    # ---- reading ---------------------------------------------------------------------------
    def chunk_infos(self) -> list[ChunkInfo]:
        return sorted(self.summary.chunks, key=lambda c: (c.start_time, c.offset))

    def read_chunk(self, info: ChunkInfo, channels: set[int] | None = None) -> Chunk:
        self.f.seek(info.offset)
        rec = self.f.read(info.length)
        op, n = _REC.unpack_from(rec, 0)
        if op != OP_CHUNK:
            raise McapError(f"{self.path}: no chunk at offset {info.offset}")
        body = rec[9 : 9 + n]
        _, _, usize, _ = struct.unpack_from("<QQQI", body, 0)
        comp, p = self._parse_str(body, 28)
        (csize,) = _U64.unpack_from(body, p)
        data = decompress(body[p + 8 : p + 8 + csize], comp, usize)
        index: dict[int, np.ndarray] = {}
        if info.index_offsets:
            start = info.offset + info.length
            self.f.seek(start)
            blob = self.f.read(info.index_length)
            for cid, off in info.index_offsets.items():
                if channels is not None and cid not in channels:
                    continue
                q = off - start
                _, rn = _REC.unpack_from(blob, q)
                (nb,) = _U32.unpack_from(blob, q + 11)
                arr = np.frombuffer(blob, dtype=_INDEX_DTYPE, count=nb // 16, offset=q + 15)
                if len(arr) > 1 and (np.diff(arr["t"].astype(np.int64)) < 0).any():
                    arr = arr[np.argsort(arr["t"], kind="stable")]
                index[cid] = arr
        else:
            index = _scan_records(data, channels)
        return Chunk(data, index)

    def chunks(self, channels: set[int] | None = None) -> Iterator[Chunk]:
        for info in self.chunk_infos():
            yield self.read_chunk(info, channels)
        if getattr(self, "_loose_data", None):
            idx = {c: a for c, a in self._loose_index.items() if channels is None or c in channels}
            yield Chunk(self._loose_data, idx)


def _scan_records(data: bytes, channels: set[int] | None) -> dict[int, np.ndarray]:
    """Index of a chunk's message records when the writer wrote no message index."""
    out: dict[int, list[int]] = {}
    pos, end = 0, len(data)
    unpack = _REC.unpack_from
    while pos + 9 <= end:
        op, n = unpack(data, pos)
        if op == OP_MESSAGE:
            cid, _, t = struct.unpack_from("<HIQ", data, pos + 9)
            if channels is None or cid in channels:
                out.setdefault(cid, []).extend((t, pos))
        pos += 9 + n
    res = {}
    for c, v in out.items():
        arr = np.asarray(v, dtype="<u8").view(_INDEX_DTYPE)
        if len(arr) > 1 and (np.diff(arr["t"].astype(np.int64)) < 0).any():
            arr = arr[np.argsort(arr["t"], kind="stable")]
        res[c] = arr
    return res


def message_lengths(chunk: Chunk, offsets: np.ndarray) -> np.ndarray:
    """Payload (CDR) length of each message record at ``offsets`` in the chunk."""
    buf = np.frombuffer(chunk.data, dtype=np.uint8)
    win = np.lib.stride_tricks.sliding_window_view(buf, 8)
    lens = win[offsets.astype(np.int64) + 1].view("<u8")[:, 0]
    return lens.astype(np.int64) - 22


def recover(path: Path) -> tuple[bool, Summary]:
    """Make a footer-less MCAP file (its writer was killed) whole, in place.

    Truncates the torn tail after the last complete chunk (writing that chunk's message indexes
    when the kill came between the chunk and its indexes) and appends the summary and footer.
    Returns (changed, summary). A complete file is left as it is.
    """
    with McapReader(path) as r:
        if r.complete:
            return False, r.summary
        if getattr(r, "_loose_data", None):
            raise McapError(f"{path}: unchunked messages; recovery supports chunked files only")
        s, end = r.summary, r.valid_end
        missing: list[tuple[ChunkInfo, dict[int, np.ndarray]]] = []
        counts: dict[int, int] = {}
        for info in s.chunks:
            index = r.read_chunk(info).index
            if not info.index_offsets:
                missing.append((info, index))
            for cid, a in index.items():
                counts[cid] = counts.get(cid, 0) + len(a)
    if any(info is not s.chunks[-1] for info, _ in missing):
        raise McapError(f"{path}: a chunk inside the file has no message index")
    for cid in s.channels:
        counts.setdefault(cid, 0)
    s.counts = counts
    with path.open("r+b") as f:
        if missing:
            info, index = missing[0]
            end = info.offset + info.length
            pos = end
            parts = []
            for cid, arr in index.items():
                rec = _record(OP_MSG_INDEX, _U16.pack(cid) + _bytes(arr.tobytes()))
                info.index_offsets[cid] = pos
                pos += len(rec)
                parts.append(rec)
            info.index_length = pos - end
            f.truncate(end)
            f.seek(end)
            f.write(b"".join(parts))
            end = pos
        f.truncate(end)
        f.seek(end)
        if not s.chunks:
            s.start_time = s.end_time = 0
        write_summary(f, s)
    return True, s
