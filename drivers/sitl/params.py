"""The simulated vehicle's parameter table (a small ArduPilot-like subset)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Param:
    """One parameter: value and the range PARAM_SET may give it."""

    value: float
    low: float
    high: float


def default_params(vehicle_type: str, sysid: int, max_speed: float,
                   capacity_mah: float) -> dict[str, Param]:
    """The parameters of a fresh vehicle, in the order PARAM_REQUEST_LIST sends them."""
    table = {
        "SYSID_THISMAV": Param(sysid, 1, 255),
        "SYSID_MYGCS": Param(255, 1, 255),
        "ARMING_CHECK": Param(1, 0, 0x7FFFFFFF),
        "BATT_CAPACITY": Param(capacity_mah, 0, 1_000_000),
        "BATT_LOW_VOLT": Param(14.0, 0, 100),
        "DISARM_DELAY": Param(10, 0, 127),
        "SIM_SPEEDUP": Param(1, 0.01, 1000),
    }
    if vehicle_type == "copter":
        table |= {
            "WPNAV_SPEED": Param(max_speed * 100, 10, max_speed * 100),
            "WPNAV_SPEED_UP": Param(150, 10, 1000),
            "WPNAV_RADIUS": Param(50, 5, 1000),
            "RTL_ALT": Param(1500, 200, 30000),
        }
    else:
        table |= {
            "WP_SPEED": Param(max_speed, 0.1, max_speed),
            "WP_RADIUS": Param(0.5, 0.05, 100),
        }
    return table


def checked_value(param: Param, value: float) -> float:
    """`value` if finite and in range; ValueError naming the problem otherwise."""
    if not math.isfinite(value):
        raise ValueError(f"value {value} is not finite")
    if not param.low <= value <= param.high:
        raise ValueError(f"value {value} outside {param.low}..{param.high}")
    return value
