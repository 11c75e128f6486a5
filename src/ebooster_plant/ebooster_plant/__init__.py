"""Simulated electronic brake booster, HCU, vehicle and world (ROS-free core + plant node)."""

from ebooster_common.paramspec import NodeParams, register


def _plant() -> tuple[type, ...]:
    from ebooster_plant.params import PlantNodeOptions, PlantParams

    return PlantNodeOptions, PlantParams


# Set by scripts/start_graph.sh (plant_node.py).
register(
    NodeParams(
        "plant",
        _plant,
        extra=("lockstep_peers", "start_after_subscribed", "start_after_commanding"),
    )
)
