"""The COMMAND_LONG vocabulary `MavlinkDriver` and its actions share.

`CommandRefused` is what a command the vehicle would not take raises (DENIED, FAILED,
UNSUPPORTED, or no COMMAND_ACK after the retries), with the reason as its message;
`refusal_reason` words it as the driver reports it (command name, result name, and the
vehicle's STATUSTEXT when one came with the ack).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MAV_RESULT: dict[int, str] = {e: v.name for e, v in mavlink.enums["MAV_RESULT"].items()}


class CommandRefused(Exception):
    """A command the vehicle would not take: the reason is the message."""


def command_name(command: int) -> str:
    """MAV_CMD name of a command number (the number itself if unknown)."""
    commands = mavlink.enums["MAV_CMD"]
    return commands[command].name if command in commands else str(command)


def refusal_reason(name: str, result: int, status_text: str | None) -> str:
    """"<command> <result>[: <vehicle's STATUSTEXT>]"."""
    reason = f"{name} {MAV_RESULT.get(result, result)}"
    return f"{reason}: {status_text}" if status_text is not None else reason
