"""MCAP reading the `mcap` package does not serve: numpy chunk indexes, and killed writers' files.

Bags are written by ``mcap.writer.Writer`` (:class:`ebooster_tools.bag.BagWriter`), and a
complete file's summary (schemas, channels, chunk indexes, statistics) is read by
``mcap.reader.SeekingReader``; the records are the package's own classes. Two things remain
here, because the package cannot do them:

* **Bulk reading.** The package yields one ``Message`` object per message (``iter_messages``);
  the analysis needs a chunk's messages as arrays. :meth:`McapReader.read_chunk` returns the
  decompressed chunk and each channel's message index as a numpy (log time, offset) array,
  from which :mod:`ebooster_tools.bag` gathers a topic's payloads into one (n, size) array.
  Measured on the 120 s synthetic bag of ``python benchmarks/bench_analyse.py --skip-long``
  (510 120 messages of all topics, 21 MB zstd; 2-core machine under load, CPU seconds), every
  message taken out before any decoding: ``mcap``'s ``iter_messages(log_time_order=False)``,
  log time and payload into lists, 4.06 s (125 500 messages/s); these chunks with their numpy
  indexes, payload offsets and lengths, 0.14 s (3.7 M messages/s): 29 x fewer CPU seconds.
* **Files without a summary** (the writer was killed). ``SeekingReader`` needs the footer, and
  ``StreamReader`` stops with an error at the torn record and gives no file offsets. The scan
  here walks the record headers, keeps every chunk that is whole (with its message indexes
  when they were written, else the chunk's records are indexed), and stops quietly at the
  torn tail; :func:`recover` then rewrites the readable part with ``mcap.writer.Writer``.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, cast

import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError as LibraryMcapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

MAGIC = b"\x89MCAP0\r\n"
COMPRESSIONS = {"": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
_REC = struct.Struct("<BQ")
_INDEX_DTYPE = np.dtype([("t", "<u8"), ("off", "<u8")])
_MESSAGE_HEAD = 31  # opcode, length, channel id, sequence, log time, publish time


class McapError(Exception):
    """A file that is not MCAP, or a record that contradicts the specification."""


@dataclass
class Summary:
    """What a file holds: the package's Schema, Channel and ChunkIndex records, message counts
    per channel id and the log-time span [ns]."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkIndex] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)
    start_time: int = 0
    end_time: int = 0

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def writer(f: BinaryIO, compression: str) -> Writer:
    """The package's Writer for one bag file, profile ``ros2``. It closes a chunk only when
    told to (``flush``): :class:`ebooster_tools.bag.BagWriter` decides by size and log time."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of zstd, lz4 or '' (none): {compression!r}")
    w = Writer(f, chunk_size=1 << 62, compression=COMPRESSIONS[compression])
    w.start(profile="ros2", library="ebooster_tools")
    return w


def decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        out = data
    elif compression == "zstd":
        out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    elif compression == "lz4":
        out = lz4.frame.decompress(data)
    else:
        raise McapError(f"unsupported chunk compression {compression!r}")
    if len(out) != size:
        raise McapError(f"chunk decompressed to {len(out)} bytes, its record says {size}")
    return bytes(out)


def _chunk_record(body: bytes) -> Chunk:
    return cast(Chunk, Chunk.read(ReadDataStream(BytesIO(body))))


@dataclass
class ChunkData:
    """A chunk's records, decompressed, with each channel's (log time, record offset) array."""

    data: bytes
    index: dict[int, np.ndarray]  # channel id -> structured array (t, off), in log-time order


class McapReader:
    """One MCAP file: its summary when the footer is intact, else a scan up to the torn tail
    (then ``complete`` is False: what follows the last whole chunk is a killed writer's).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.f = path.open("rb")
        if self.f.read(len(MAGIC)) != MAGIC:
            self.f.close()
            raise McapError(f"{path}: not an MCAP file (bad magic)")
        self.summary = Summary()
        self.complete = False
        size = path.stat().st_size
        try:
            self.complete = self._read_summary()
        except (LibraryMcapError, ValueError, struct.error, EOFError):
            self.complete = False
        if not self.complete:
            self.summary = Summary()
            self._scan(size)

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> McapReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read_summary(self) -> bool:
        self.f.seek(0)
        found = SeekingReader(self.f).get_summary()
        if found is None or (
            not found.chunk_indexes
            and found.statistics is not None
            and found.statistics.message_count
        ):
            return False  # no summary, or messages outside chunks: scanned
        s = self.summary
        s.schemas, s.channels = dict(found.schemas), dict(found.channels)
        s.chunks = list(found.chunk_indexes)
        if found.statistics is not None:
            st = found.statistics
            s.counts = {c: int(n) for c, n in st.channel_message_counts.items()}
            s.start_time, s.end_time = st.message_start_time, st.message_end_time
        else:
            for info in s.chunks:
                for cid, a in self.read_chunk(info).index.items():
                    s.counts[cid] = s.counts.get(cid, 0) + len(a)
            self._span()
        for cid in s.channels:
            s.counts.setdefault(cid, 0)
        return True

    def _span(self) -> None:
        s = self.summary
        if s.chunks:
            s.start_time = min(c.message_start_time for c in s.chunks)
            s.end_time = max(c.message_end_time for c in s.chunks)

    def _scan(self, size: int) -> None:
        """Walk the data section's record headers; stop quietly at a torn record."""
        s = self.summary
        pos = len(MAGIC)
        pending: ChunkIndex | None = None
        while pos + 9 <= size:
            self.f.seek(pos)
            op, n = _REC.unpack(self.f.read(9))
            if pos + 9 + n > size or op in (0, Opcode.FOOTER, Opcode.DATA_END):
                break
            body = self.f.read(n)
            if op == Opcode.CHUNK:
                c = _chunk_record(body)
                pending = ChunkIndex(
                    message_start_time=c.message_start_time,
                    message_end_time=c.message_end_time,
                    chunk_start_offset=pos,
                    chunk_length=9 + n,
                    message_index_offsets={},
                    message_index_length=0,
                    compression=c.compression,
                    compressed_size=len(c.data),
                    uncompressed_size=c.uncompressed_size,
                )
                s.chunks.append(pending)
            elif op == Opcode.MESSAGE_INDEX and pending is not None:
                (cid,) = struct.unpack_from("<H", body, 0)
                pending.message_index_offsets[cid] = pos
                end = pending.chunk_start_offset + pending.chunk_length
                pending.message_index_length = pos + 9 + n - end
            elif op == Opcode.MESSAGE:
                raise McapError(f"{self.path}: messages outside chunks are not read")
            else:
                if op == Opcode.SCHEMA:
                    sch = Schema.read(ReadDataStream(BytesIO(body)))
                    s.schemas[sch.id] = sch
                elif op == Opcode.CHANNEL:
                    ch = Channel.read(ReadDataStream(BytesIO(body)))
                    s.channels[ch.id] = ch
                pending = None
            pos += 9 + n
        if s.chunks:
            # The newest chunk's message indexes may be torn or missing (the writer was killed
            # between the chunk and its indexes): its records are indexed instead.
            last = s.chunks[-1]
            last.message_index_offsets, last.message_index_length = {}, 0
        for info in s.chunks:  # schemas and channels a writer put inside its chunks
            if set(info.message_index_offsets) - set(s.channels) or not info.message_index_offsets:
                for rec in breakup_chunk(self._chunk(info)):
                    if isinstance(rec, Schema):
                        s.schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        s.channels[rec.id] = rec
        for info in s.chunks:
            for cid, a in self.read_chunk(info).index.items():
                s.counts[cid] = s.counts.get(cid, 0) + len(a)
        for cid in s.channels:
            s.counts.setdefault(cid, 0)
        self._span()

    # ---- reading ---------------------------------------------------------------------------
    def chunk_infos(self) -> list[ChunkIndex]:
        return sorted(
            self.summary.chunks, key=lambda c: (c.message_start_time, c.chunk_start_offset)
        )

    def _chunk(self, info: ChunkIndex) -> Chunk:
        self.f.seek(info.chunk_start_offset)
        rec = self.f.read(info.chunk_length)
        op, n = _REC.unpack_from(rec, 0)
        if op != Opcode.CHUNK:
            raise McapError(f"{self.path}: no chunk at offset {info.chunk_start_offset}")
        return _chunk_record(rec[9 : 9 + n])

    def read_chunk(self, info: ChunkIndex, channels: set[int] | None = None) -> ChunkData:
        """The chunk decompressed, with the message indexes of ``channels`` (None: all)."""
        c = self._chunk(info)
        data = decompress(c.data, c.compression, c.uncompressed_size)
        if not info.message_index_offsets:
            return ChunkData(data, _scan_records(data, channels))
        start = info.chunk_start_offset + info.chunk_length
        self.f.seek(start)
        blob = self.f.read(info.message_index_length)
        index: dict[int, np.ndarray] = {}
        for cid, off in info.message_index_offsets.items():
            if channels is not None and cid not in channels:
                continue
            q = off - start
            (nb,) = struct.unpack_from("<I", blob, q + 11)
            arr = np.frombuffer(blob, dtype=_INDEX_DTYPE, count=nb // 16, offset=q + 15)
            index[cid] = _in_time_order(arr)
        return ChunkData(data, index)

    def chunks(self, channels: set[int] | None = None) -> Iterator[ChunkData]:
        for info in self.chunk_infos():
            yield self.read_chunk(info, channels)


def _in_time_order(arr: np.ndarray) -> np.ndarray:
    if len(arr) > 1 and (np.diff(arr["t"].astype(np.int64)) < 0).any():
        return arr[np.argsort(arr["t"], kind="stable")]
    return arr


def _scan_records(data: bytes, channels: set[int] | None) -> dict[int, np.ndarray]:
    """Index of a chunk's message records where the file has no message index for it."""
    out: dict[int, list[int]] = {}
    pos, end = 0, len(data)
    while pos + 9 <= end:
        op, n = _REC.unpack_from(data, pos)
        if op == Opcode.MESSAGE:
            cid, _, t = struct.unpack_from("<HIQ", data, pos + 9)
            if channels is None or cid in channels:
                out.setdefault(cid, []).extend((t, pos))
        pos += 9 + n
    return {
        c: _in_time_order(np.asarray(v, dtype="<u8").view(_INDEX_DTYPE)) for c, v in out.items()
    }


def message_lengths(chunk: ChunkData, offsets: np.ndarray) -> np.ndarray:
    """Payload (CDR) length of each message record at ``offsets`` in the chunk."""
    buf = np.frombuffer(chunk.data, dtype=np.uint8)
    win = np.lib.stride_tricks.sliding_window_view(buf, 8)
    lens = win[offsets.astype(np.int64) + 1].view("<u8")[:, 0]
    return lens.astype(np.int64) - (_MESSAGE_HEAD - 9)


def payload_offset(offsets: np.ndarray) -> np.ndarray:
    """Offsets of the payloads of the message records at ``offsets``."""
    return offsets.astype(np.int64) + _MESSAGE_HEAD


def recover(path: Path) -> tuple[bool, Summary]:
    """Make a footer-less MCAP file (its writer was killed) whole, in place.

    Every whole chunk's messages are written again, in file order with their channels, schemas,
    times and sequence numbers, by ``mcap.writer.Writer`` into a new file that then replaces the
    torn one (so recovery needs the file's size in free disk). Returns (changed, summary). A
    complete file is left as it is.
    """
    with McapReader(path) as r:
        if r.complete:
            return False, r.summary
        s = r.summary
        tmp = path.with_name(path.name + ".recover")
        compression = next((c.compression for c in s.chunks), "zstd")
        with tmp.open("wb") as f:
            w = writer(f, compression if compression in COMPRESSIONS else "zstd")
            schema_ids = {
                sid: w.register_schema(x.name, x.encoding, x.data) for sid, x in s.schemas.items()
            }
            channel_ids = {
                cid: w.register_channel(
                    ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), ch.metadata
                )
                for cid, ch in s.channels.items()
            }
            for info in s.chunks:
                for rec in breakup_chunk(r._chunk(info)):
                    if isinstance(rec, Message) and rec.channel_id in channel_ids:
                        w.add_message(
                            channel_ids[rec.channel_id],
                            rec.log_time,
                            rec.data,
                            rec.publish_time,
                            rec.sequence,
                        )
                w.flush()  # type: ignore[no-untyped-call]  # one chunk per chunk of the file
            w.finish()  # type: ignore[no-untyped-call]
    os.replace(tmp, path)
    with McapReader(path) as back:
        return True, back.summary
