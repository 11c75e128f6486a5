"""Bag recording, command publishing and analysis tools of the ebooster graph."""

from ebooster_common.paramspec import NodeParams, register


def _recorder() -> tuple[type, ...]:
    from ebooster_tools.recorder import RecorderOptions

    return (RecorderOptions,)


register(NodeParams("recorder", _recorder))
