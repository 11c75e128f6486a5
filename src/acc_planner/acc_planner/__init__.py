"""Full-speed-range ACC planner (ROS-free core + node)."""

from ebooster_common.paramspec import NodeParams, register


def _acc_planner() -> tuple[type, ...]:
    from acc_planner.planner import AccParams

    return (AccParams,)


def _emergency_brake() -> tuple[type, ...]:
    from acc_planner.emergency import EmergencyParams

    return (EmergencyParams,)


register(NodeParams("acc_planner", _acc_planner))
register(NodeParams("emergency_brake", _emergency_brake))
