"""Parameters the control node modules read themselves, beside their cores' parameter sets."""

from __future__ import annotations

from dataclasses import dataclass

from ebooster_common.paramspec import param


@dataclass(frozen=True)
class ControllerNodeOptions:
    """The pressure controller node's handling of its target stream."""

    target_timeout: float = param(
        "s",
        "no pressure target for this long: the last one is held and the loss is counted on "
        "/diagnostics (target_timeouts)",
        0.005,
        10.0,
    )
