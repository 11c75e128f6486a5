"""Checks of a bag with the standard tools only: the `mcap` package's reader and
`mcap_ros2.decoder.DecoderFactory` (the ros2msg parser Foxglove's tooling uses), against the
project's own decoder (:class:`ebooster_tools.bag.BagReader`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ebooster_tools.bag import BagReader, bag_files

SEP = "=" * 80


def standard_messages(bag: Path) -> dict[str, list[tuple[int, Any]]]:
    """topic -> [(log_time, decoded message)] for every message of every file, each file read
    in file order; asserts that log_time never decreases within a file."""
    out: dict[str, list[tuple[int, Any]]] = {}
    for path in bag_files(bag):
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            last = 0
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            ):
                assert schema is not None and schema.encoding == "ros2msg", channel.topic
                assert message.log_time >= last, (
                    f"{path.name}: log_time {message.log_time} on {channel.topic} is less than "
                    f"the latest {last}"
                )
                last = message.log_time
                out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def assert_schemas_ros2(bag: Path) -> None:
    """Each schema is ros2msg text: no ROS 1 primitive, and every stamped type carries the
    sections of std_msgs/Header and builtin_interfaces/Time."""
    for path in bag_files(bag):
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        assert summary is not None, path
        for schema in summary.schemas.values():
            text = schema.data.decode()
            words = [line.split()[0] for line in text.splitlines() if line.strip()]
            assert "time" not in words and "duration" not in words, schema.name
            if "std_msgs/Header " in text or "\nHeader " in text:
                assert f"{SEP}\nMSG: std_msgs/Header\n" in text, schema.name
                assert f"{SEP}\nMSG: builtin_interfaces/Time\n" in text, schema.name


def _get(msg: Any, path: str) -> Any:
    obj = msg
    for part in path.split("."):
        name, _, idx = part.partition("[")
        obj = getattr(obj, name)
        if idx:
            obj = obj[int(idx[:-1])]
    return obj


def _same_tree(defs: dict[str, Any], ours: Any, std: Any, where: str) -> int:
    """A message deserialised by the project (rosbags dataclasses, numpy arrays) equals the
    one mcap_ros2 decoded, every field of the definition ``defs`` gives, down to the leaves;
    returns the leaves compared."""
    if dataclasses.is_dataclass(ours):
        n = 0
        for name, _ in defs[ours.__msgtype__][1]:
            n += _same_tree(defs, getattr(ours, name), getattr(std, name), f"{where}.{name}")
        return n
    if isinstance(ours, list):
        assert len(ours) == len(std), where
        return sum(
            _same_tree(defs, a, b, f"{where}[{i}]") for i, (a, b) in enumerate(zip(ours, std))
        )
    if isinstance(ours, np.ndarray):
        np.testing.assert_array_equal(ours, np.asarray(list(std), dtype=ours.dtype), where)
        return len(ours)
    assert ours == std, f"{where}: {ours!r} != {std!r}"
    return 1


def compare_with_project_decoder(bag: Path) -> int:
    """Every message of every topic decoded by mcap_ros2 equals, field by field, the project's
    decoding: its deserialiser (whole message, sequences included) and its bulk decoder's
    columns (same count, same log times). Returns the values compared."""
    assert_schemas_ros2(bag)
    std = standard_messages(bag)
    checked = 0
    with BagReader(bag) as r:
        ours = r.read({t: None for t in r.topics})
        defs = r.typestore.fielddefs
        raw: dict[str, list[tuple[int, bytes]]] = {}
        for topic, t, data in r.raw_messages():
            raw.setdefault(topic, []).append((t, data))
        for topic, msgs in raw.items():
            rows = sorted(std[topic], key=lambda x: x[0])  # stable: file order among equal times
            assert [t for t, _ in sorted(msgs, key=lambda x: x[0])] == [t for t, _ in rows]
            for (t, data), (_, m) in zip(sorted(msgs, key=lambda x: x[0]), rows, strict=True):
                mt = r.topics[topic].msgtype
                checked += _same_tree(defs, r.deserialize(data, mt), m, f"{topic}@{t}")
    assert set(std) == set(ours), set(std) ^ set(ours)
    for topic, (t, cols) in ours.items():
        rows = sorted(std[topic], key=lambda x: x[0])  # stable: file order among equal times
        np.testing.assert_array_equal(t, np.array([x[0] for x in rows], dtype=np.int64), topic)
        for name, col in cols.items():
            ref = [_get(m, name) for _, m in rows]
            if col.dtype == object:
                assert list(col) == ref, f"{topic} {name}"
            else:
                np.testing.assert_array_equal(
                    col, np.asarray(ref, dtype=col.dtype), err_msg=f"{topic} {name}"
                )
            checked += len(col)
    return checked
