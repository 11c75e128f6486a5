"""A rosbags type store with the standard Jazzy types and this project's messages (no ROS).

The .msg files are read from the installed ebooster_msgs share directory (found through
AMENT_PREFIX_PATH) or from the source tree, so a bag written with it embeds every definition
and any reader can decode it without a sourced workspace.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, cast

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore


def msg_dirs() -> list[Path]:
    out = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        d = Path(prefix) / "share" / "ebooster_msgs" / "msg"
        if d.is_dir():
            out.append(d)
    src = Path(__file__).resolve().parents[2] / "ebooster_msgs" / "msg"
    if src.is_dir():
        out.append(src)
    return out


def ensure_type(ts: Typestore, msgtype: str) -> bool:
    """Register ``pkg/msg/Name`` (and what it uses) from an installed .msg file if the store
    lacks it; True when the type is known afterwards (a recorder can then embed its definition).
    """
    todo = [msgtype]
    found: dict[str, object] = {}
    while todo:
        name = todo.pop()
        if name in ts.fielddefs or name in found:
            continue
        pkg, _, base = name.partition("/msg/")
        path = next(
            (
                Path(prefix) / "share" / pkg / "msg" / f"{base}.msg"
                for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
                if prefix and (Path(prefix) / "share" / pkg / "msg" / f"{base}.msg").is_file()
            ),
            None,
        )
        if path is None:
            return False
        types = get_types_from_msg(path.read_text(), name)
        found.update(types)
        for _, fields in types.values():
            for _, desc in fields:
                kind, det = cast(tuple[int, Any], desc)
                sub = (
                    det if kind == 2 else det[0][1] if kind in (3, 4) and det[0][0] == 2 else None
                )
                if isinstance(sub, str):
                    todo.append(sub)
    ts.register(found)  # type: ignore[arg-type]
    return msgtype in ts.fielddefs


def msgdef(ts: Typestore, msgtype: str) -> str:
    """The ros2msg definition of ``msgtype`` as rosbag2 embeds it in an MCAP schema: the type's
    own fields, then each type of its dependency closure in a section opened by a line of 80
    ``=`` and ``MSG: pkg/Name`` (``std_msgs/Header`` brings ``builtin_interfaces/Time``).
    rosbags' ``generate_msgdef`` renders ROS 1 text (``time stamp``) unless asked for ROS 2.
    """
    return str(ts.generate_msgdef(msgtype, ros_version=2)[0])


def project_typestore() -> Typestore:
    ts = get_typestore(Stores.ROS2_JAZZY)
    dirs = msg_dirs()
    if not dirs:
        raise FileNotFoundError("ebooster_msgs .msg files not found (is the workspace built?)")
    types = {}
    for f in sorted(dirs[0].glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"ebooster_msgs/msg/{f.stem}"))
    ts.register(types)
    return ts
