"""COMMAND_LONG / COMMAND_INT handling for the simulated vehicle.

`execute(context, command, params)` runs one MAV_CMD and returns the MAV_RESULT and a
reason for the log / STATUSTEXT. Preconditions follow ArduPilot: takeoff needs GUIDED
and armed (and a copter), arming is refused in AUTO/RTL/LAND, unknown commands are
UNSUPPORTED.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.sitl.modes import mode_name
from ltlswarm.drivers.sitl.vehicle import Refusal, Result, SimVehicle

FORCE_MAGIC = 21196  # param2 of ARM_DISARM that forces it, as in ArduPilot


class CommandContext(Protocol):
    """What a command handler may touch besides the vehicle."""

    vehicle: SimVehicle

    def send_message_now(self, name: str) -> None: ...
    def send_message_id(self, message_id: int) -> bool: ...
    def set_interval(self, message_id: int, interval_us: float) -> bool: ...


@dataclass(frozen=True)
class Params:
    """The seven command parameters (x/y/z of COMMAND_INT arrive as 5/6/7)."""

    p1: float
    p2: float
    p3: float
    p4: float
    p5: float
    p6: float
    p7: float


Handler = Callable[[CommandContext, Params], str]


def _arm_disarm(ctx: CommandContext, p: Params) -> str:
    force = round(p.p2) == FORCE_MAGIC
    if round(p.p1) == 1:
        ctx.vehicle.arm(force)
        return "armed"
    if round(p.p1) == 0:
        ctx.vehicle.disarm(force)
        return "disarmed"
    raise ValueError(f"ARM_DISARM param1 must be 0 or 1, got {p.p1}")


def _set_mode(ctx: CommandContext, p: Params) -> str:
    if not int(p.p1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        raise ValueError("only custom modes are supported (param1 must set CUSTOM_MODE_ENABLED)")
    name = mode_name(ctx.vehicle.vehicle_type, round(p.p2))
    if name is None:
        raise ValueError(f"unknown {ctx.vehicle.vehicle_type} mode {p.p2}")
    ctx.vehicle.set_mode(name)
    return f"mode {name}"


def _takeoff(ctx: CommandContext, p: Params) -> str:
    ctx.vehicle.takeoff(p.p7)
    return f"takeoff to {p.p7} m"


def _change_speed(ctx: CommandContext, p: Params) -> str:
    if p.p2 > 0:
        ctx.vehicle.change_speed(p.p2)
    return f"speed {ctx.vehicle.speed_setting} m/s"


def _mission_start(ctx: CommandContext, p: Params) -> str:
    ctx.vehicle.start_mission(max(1, round(p.p1)))
    return "mission started"


def _land(ctx: CommandContext, _p: Params) -> str:
    if not ctx.vehicle.is_copter:
        raise Refusal("land is not supported by a rover")
    ctx.vehicle.set_mode("LAND")
    return "landing"


def _rtl(ctx: CommandContext, _p: Params) -> str:
    ctx.vehicle.set_mode("RTL")
    return "returning to launch"


def _reposition(ctx: CommandContext, p: Params) -> str:
    """DO_REPOSITION (COMMAND_INT: p5/p6 lat/lon ×1e7, p7 relative altitude)."""
    if ctx.vehicle.mode != "GUIDED":
        ctx.vehicle.set_mode("GUIDED")
    alt = p.p7 if math.isfinite(p.p7) else None
    ctx.vehicle.set_global_target(p.p5 / 1e7, p.p6 / 1e7, alt)
    return "repositioning"


def _request_message(ctx: CommandContext, p: Params) -> str:
    if not ctx.send_message_id(round(p.p1)):
        raise Refusal(f"message {p.p1} cannot be requested")
    return "sent"


def _autopilot_capabilities(ctx: CommandContext, _p: Params) -> str:
    ctx.send_message_now("AUTOPILOT_VERSION")
    return "sent"


def _home(ctx: CommandContext, _p: Params) -> str:
    ctx.send_message_now("HOME_POSITION")
    return "sent"


def _message_interval(ctx: CommandContext, p: Params) -> str:
    """param2: interval in µs; -1 stops the message, 0 restores its default rate."""
    if not ctx.set_interval(round(p.p1), p.p2):
        raise Refusal(f"message {p.p1} is not streamed")
    return "interval set"


def _relay_or_servo(ctx: CommandContext, p: Params) -> str:
    ctx.vehicle.relays[round(p.p1)] = round(p.p2)
    return f"output {round(p.p1)} = {round(p.p2)}"


HANDLERS: dict[int, Handler] = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    mavlink.MAV_CMD_DO_SET_MODE: _set_mode,
    mavlink.MAV_CMD_NAV_TAKEOFF: _takeoff,
    mavlink.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    mavlink.MAV_CMD_MISSION_START: _mission_start,
    mavlink.MAV_CMD_NAV_LAND: _land,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,
    mavlink.MAV_CMD_DO_REPOSITION: _reposition,
    mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _autopilot_capabilities,
    mavlink.MAV_CMD_GET_HOME_POSITION: _home,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _message_interval,
    mavlink.MAV_CMD_DO_SET_RELAY: _relay_or_servo,
    mavlink.MAV_CMD_DO_SET_SERVO: _relay_or_servo,
}


def execute(ctx: CommandContext, command: int, params: Params) -> tuple[Result, str]:
    """Run one command; (MAV_RESULT, reason)."""
    handler = HANDLERS.get(command)
    if handler is None:
        return Result.UNSUPPORTED, f"command {command} unsupported"
    if not all(math.isfinite(v) for v in (params.p1, params.p2)):
        return Result.DENIED, "non-finite parameter"
    try:
        return Result.ACCEPTED, handler(ctx, params)
    except Refusal as exc:
        return Result.DENIED, str(exc)
    except ValueError as exc:
        return Result.DENIED, f"bad parameters: {exc}"


def params_of(msg: Any) -> Params:
    """Params of a COMMAND_LONG or COMMAND_INT message."""
    if msg.get_type() == "COMMAND_INT":
        return Params(msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x),
                      float(msg.y), msg.z)
    return Params(msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7)
