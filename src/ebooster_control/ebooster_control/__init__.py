"""Inverse brake model and cascaded pressure-position controller (ROS-free cores + nodes)."""

from ebooster_common.paramspec import NodeParams, register


def _pressure_controller() -> tuple[type, ...]:
    from ebooster_control.cascade import ControllerParams
    from ebooster_control.monitor import MonitorConfig
    from ebooster_control.node_options import ControllerNodeOptions

    return ControllerParams, MonitorConfig, ControllerNodeOptions


def _inverse_model() -> tuple[type, ...]:
    from ebooster_control.inverse_model import InverseModelParams

    return (InverseModelParams,)


register(NodeParams("pressure_controller", _pressure_controller))
register(NodeParams("inverse_model", _inverse_model))
