"""The simulated vehicle's parameter table (a small ArduPilot-like subset)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

log = structlog.get_logger(__name__)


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


def handle_param_message(server: Any, link: Any, msg: Any) -> None:
    """PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET, answered with PARAM_VALUE.

    Unknown names are ignored (as ArduPilot does); an out-of-range PARAM_SET keeps the
    old value, says why in a STATUSTEXT, and echoes the unchanged value."""
    params: dict[str, Param] = server.params
    names = list(params)
    kind = msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        for index, name in enumerate(names):
            _send_param(link, params, name, index)
        return
    name = msg.param_id.rstrip("\0") if isinstance(msg.param_id, str) else ""
    if kind == "PARAM_REQUEST_READ" and msg.param_index >= 0:
        if msg.param_index >= len(names):
            return
        name = names[msg.param_index]
    if name not in params:
        log.info("param_unknown", name=name)
        return
    if kind == "PARAM_SET":
        try:
            value = checked_value(params[name], float(msg.param_value))
        except ValueError as exc:
            link.statustext(f"param {name}: {exc}", mavlink.MAV_SEVERITY_WARNING)
        else:
            params[name].value = value
            _apply_param(server, name, value)
    _send_param(link, params, name, names.index(name))


def _send_param(link: Any, params: dict[str, Param], name: str, index: int) -> None:
    link.mav.param_value_send(name.encode(), params[name].value,
                              mavlink.MAV_PARAM_TYPE_REAL32, len(params), index)


def _apply_param(server: Any, name: str, value: float) -> None:
    vehicle = server.vehicle
    if name == "WPNAV_SPEED":
        vehicle.change_speed(value / 100.0)
    elif name == "WP_SPEED":
        vehicle.change_speed(value)
    elif name == "WPNAV_SPEED_UP":
        vehicle.climb_speed = value / 100.0
    elif name == "DISARM_DELAY":
        vehicle.disarm_delay_s = value
    elif name == "SIM_SPEEDUP":
        server.speedup = value
    elif name == "BATT_CAPACITY" and value > 0:
        vehicle.battery.capacity_mah = value
