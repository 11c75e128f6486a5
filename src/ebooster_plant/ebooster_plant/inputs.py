"""What the plant takes from its command topics (no ROS): the checks plant_node runs on each
/ebooster/motor_cmd, /vehicle/drive_cmd and /ebooster/pressure_target before the plant core
sees it, each refusal with the /diagnostics key it is counted under."""

from __future__ import annotations

import math

#: A motor command's verdict -> the key plant_node counts it under.
MOTOR_CMD_KEYS = {
    "non_finite": "rejected_motor_cmd",  # non-finite current: not applied
    "fault_mode": "motor_cmd_fault_mode",  # MODE_FAULT: the controller releases the drive
    "stale": "stale_motor_cmd",  # answers a sample older than the watchdog time (rx-lag)
    "future": "future_motor_cmd",  # answers a sample the plant has not published yet
}


def motor_command_rejection(
    current_ref: float, fault_mode: bool, sample_age_ns: int, watchdog_ns: float
) -> tuple[str, str] | None:
    """Why a motor command is not applied, (verdict, text), verdict a key of
    ``MOTOR_CMD_KEYS``; None: apply it. ``sample_age_ns``: the plant's time now minus the
    stamp of the state sample the command answers. Not applied, it is no watchdog refresh:
    the drive's watchdog trips and the HCU backup brakes."""
    if not math.isfinite(current_ref):
        return "non_finite", "non-finite current_ref"
    if fault_mode:
        return "fault_mode", "MODE_FAULT: the controller releases the drive"
    if sample_age_ns > watchdog_ns:
        return "stale", (
            f"/ebooster/motor_cmd answers a sample {sample_age_ns * 1e-6:.1f} ms old: not applied"
        )
    if sample_age_ns < 0:
        return "future", (
            f"/ebooster/motor_cmd answers a sample stamped {-sample_age_ns * 1e-6:.1f} ms ahead "
            "of the plant's time: not applied"
        )
    return None


def drive_command_rejection(torque: float) -> str | None:
    """Why a drive torque request [N m] is refused (counted as ``rejected_drive_cmd``)."""
    if not math.isfinite(torque) or torque < 0.0:
        return f"drive torque {torque} invalid"
    return None


def target_rejection(pressure: float) -> str | None:
    """Why the HCU's copy of a pressure target [Pa] is refused (``rejected_pressure_target``;
    a negative one is taken as no braking by ``Plant.request_pressure``)."""
    if not math.isfinite(pressure):
        return "non-finite pressure"
    return None
