"""The quadruped bridge protocol: length-prefixed msgpack over TCP, with no I/O here.

Frame: a 4-byte big-endian unsigned length, then that many bytes of msgpack. Requests
are maps `{"id": int, "cmd": str, "args": {...}}`; replies `{"id": int, "ok": bool,
"reason": str, "state": {...}}` (`reason` explains a refusal; `state` is the robot
state, sent with every reply). Frames above `MAX_FRAME` bytes cannot be resynchronised
after, so the server answers with an error and closes that connection; anything else
malformed is refused with a reason and the connection stays usable.

Commands (`Command`, parsed by `COMMANDS`) and their argument limits:
- stand_up, stand_down, balance_stand, stop, get_state — no arguments;
- move(vx, vy, vyaw) — body-frame m/s, m/s, rad/s, each within the robot's limits;
- operate(target, seconds) — operate the fixed resource `target` in place; tool(name,
  seconds) — run the onboard tool `name`: timed skill primitives (simulated seconds,
  0 ≤ s ≤ 3600). Target and name are any strings of 1..64 characters (which of them a
  skill may use is the domain's business: `ltlswarm.drivers.primitives`).
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass, field
from typing import Any

import msgpack

MAX_FRAME = 64 * 1024
HEADER = struct.Struct(">I")
MAX_SKILL_SECONDS = 3600.0
MAX_NAME = 64


class ProtocolError(ValueError):
    """A request that is not well-formed; the message says what is wrong."""


class FrameTooLarge(ProtocolError):
    """A length prefix beyond MAX_FRAME: the stream cannot be trusted any more."""


@dataclass(frozen=True)
class Limits:
    """Velocity limits of the robot (table S2: 2 m/s)."""

    vx: float = 2.0
    vy: float = 1.0
    vyaw: float = 2.0


DEFAULT_LIMITS = Limits()


class Command(enum.StrEnum):
    """The bridge's commands; each value is the command's name on the wire."""

    STAND_UP = enum.auto()
    STAND_DOWN = enum.auto()
    BALANCE_STAND = enum.auto()
    STOP = enum.auto()
    GET_STATE = enum.auto()
    MOVE = enum.auto()
    OPERATE = enum.auto()
    TOOL = enum.auto()


POSTURES = frozenset({Command.STAND_UP, Command.STAND_DOWN, Command.BALANCE_STAND})


@dataclass(frozen=True)
class Request:
    """A validated request."""

    id: int
    cmd: Command
    args: dict[str, Any] = field(default_factory=dict)


def encode_frame(obj: Any) -> bytes:
    """One frame carrying `obj`."""
    body = msgpack.packb(obj, use_bin_type=True)
    if len(body) > MAX_FRAME:
        raise FrameTooLarge(f"frame of {len(body)} bytes exceeds {MAX_FRAME}")
    return HEADER.pack(len(body)) + body


class FrameDecoder:
    """Accumulates bytes and yields complete frame bodies (still msgpack bytes)."""

    def __init__(self, max_frame: int = MAX_FRAME) -> None:
        self.max_frame = max_frame
        self._buffer = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """Complete frame bodies in `data`; FrameTooLarge on an impossible length."""
        self._buffer.extend(data)
        bodies: list[bytes] = []
        while len(self._buffer) >= HEADER.size:
            (length,) = HEADER.unpack_from(self._buffer)
            if length > self.max_frame:
                raise FrameTooLarge(f"frame length {length} exceeds {self.max_frame}")
            if len(self._buffer) < HEADER.size + length:
                break
            bodies.append(bytes(self._buffer[HEADER.size:HEADER.size + length]))
            del self._buffer[:HEADER.size + length]
        return bodies


def decode_body(body: bytes) -> Any:
    """The msgpack object in a frame body; ProtocolError if it is not msgpack."""
    try:
        return msgpack.unpackb(body, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise ProtocolError(f"frame is not valid msgpack: {type(exc).__name__}") from exc


def _number(args: dict[str, Any], key: str, low: float, high: float,
            default: float | None = None) -> float:
    value = args.get(key, default)
    if value is None:
        raise ProtocolError(f"missing argument {key!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProtocolError(f"argument {key!r} must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ProtocolError(f"argument {key!r} must be finite, got {value}")
    if not low <= value <= high:
        raise ProtocolError(f"argument {key!r}={value} out of range [{low}, {high}]")
    return float(value)


def _no_args(args: dict[str, Any], limits: Limits) -> dict[str, Any]:
    return {}


def _move(args: dict[str, Any], limits: Limits) -> dict[str, Any]:
    return {"vx": _number(args, "vx", -limits.vx, limits.vx, 0.0),
            "vy": _number(args, "vy", -limits.vy, limits.vy, 0.0),
            "vyaw": _number(args, "vyaw", -limits.vyaw, limits.vyaw, 0.0)}


def _timed(args: dict[str, Any], limits: Limits) -> dict[str, Any]:
    return {"seconds": _number(args, "seconds", 0.0, MAX_SKILL_SECONDS, 5.0)}


def _name(args: dict[str, Any], key: str) -> str:
    value = args.get(key)
    if not isinstance(value, str) or not 0 < len(value) <= MAX_NAME:
        raise ProtocolError(f"argument {key!r} needs a name (string of 1..{MAX_NAME} characters)")
    return value


def _operate(args: dict[str, Any], limits: Limits) -> dict[str, Any]:
    return {"target": _name(args, "target"), **_timed(args, limits)}


def _tool(args: dict[str, Any], limits: Limits) -> dict[str, Any]:
    return {"name": _name(args, "name"), **_timed(args, limits)}


COMMANDS = {
    Command.STAND_UP: _no_args, Command.STAND_DOWN: _no_args, Command.BALANCE_STAND: _no_args,
    Command.STOP: _no_args, Command.GET_STATE: _no_args, Command.MOVE: _move,
    Command.OPERATE: _operate, Command.TOOL: _tool,
}


ARGUMENTS: dict[Command, frozenset[str]] = {
    Command.MOVE: frozenset({"vx", "vy", "vyaw"}),
    Command.OPERATE: frozenset({"target", "seconds"}),
    Command.TOOL: frozenset({"name", "seconds"}),
}


def parse_request(obj: Any, limits: Limits = DEFAULT_LIMITS) -> Request:
    """A Request from a decoded frame; ProtocolError naming what is wrong."""
    if not isinstance(obj, dict):
        raise ProtocolError(f"request must be a map, got {type(obj).__name__}")
    request_id = obj.get("id", 0)
    if isinstance(request_id, bool) or not isinstance(request_id, int):
        raise ProtocolError("request id must be an integer")
    cmd = obj.get("cmd")
    if not isinstance(cmd, str):
        raise ProtocolError("request needs a 'cmd' string")
    if cmd not in COMMANDS:
        raise ProtocolError(f"unknown command {cmd!r}; known: {', '.join(sorted(COMMANDS))}")
    command = Command(cmd)
    args = obj.get("args", {})
    if not isinstance(args, dict):
        raise ProtocolError("'args' must be a map")
    unknown = set(args) - ARGUMENTS.get(command, frozenset())
    if unknown:
        raise ProtocolError(f"unknown arguments {sorted(map(str, unknown))} for {command}")
    return Request(request_id, command, COMMANDS[command](args, limits))


def request_id_of(obj: Any) -> int:
    """Best-effort id of a (possibly malformed) request, for the error reply."""
    if isinstance(obj, dict):
        value = obj.get("id")
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    return 0
