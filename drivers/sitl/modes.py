"""ArduPilot custom-mode numbers and MAV_TYPEs for the simulated copter and rover.

The numbers are ArduPilot's (ArduCopter `mode.h`, Rover `mode.h`), the same that
pymavlink's `mode_mapping_acm` / `mode_mapping_rover` give ground stations.
"""

from __future__ import annotations

COPTER_MODES: dict[str, int] = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5,
    "RTL": 6, "CIRCLE": 7, "LAND": 9, "BRAKE": 17, "SMART_RTL": 21,
}
ROVER_MODES: dict[str, int] = {
    "MANUAL": 0, "ACRO": 1, "STEERING": 3, "HOLD": 4, "LOITER": 5, "AUTO": 10,
    "RTL": 11, "SMART_RTL": 12, "GUIDED": 15, "INITIALISING": 16,
}
MODES: dict[str, dict[str, int]] = {"copter": COPTER_MODES, "rover": ROVER_MODES}

# MAV_TYPE values sent in HEARTBEAT (QUADROTOR, GROUND_ROVER).
MAV_TYPE = {"copter": 2, "rover": 10}

# Modes in which ArduPilot refuses to arm.
NO_ARM_MODES: dict[str, frozenset[str]] = {
    "copter": frozenset({"AUTO", "RTL", "LAND", "CIRCLE", "SMART_RTL", "BRAKE"}),
    "rover": frozenset({"RTL", "SMART_RTL", "INITIALISING"}),
}
# The mode a vehicle is in at boot.
INITIAL_MODE = {"copter": "STABILIZE", "rover": "MANUAL"}
# Modes in which the vehicle holds position (no target, no pilot input).
HOLDING = {"copter": "LOITER", "rover": "HOLD"}


def mode_name(vehicle_type: str, number: int) -> str | None:
    """The mode name of `number` for this vehicle type, or None when unknown."""
    for name, value in MODES[vehicle_type].items():
        if value == number:
            return name
    return None
