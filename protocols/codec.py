"""msgpack codec for messages: `encode(message) -> bytes`, `decode(payload) -> Message`.

Wire form (one msgpack map): `{"v": SCHEMA_VERSION, "type": <tag>, "body": {<fields>}}`.
Decoding checks, in order: size, msgpack well-formedness, the envelope, the schema version,
the type tag, then every field; any failure raises `MessageError` naming the field
(`payload`, `v`, `type`, `body.<field>...`) with a `reason` code for metrics.
"""

from __future__ import annotations

import json
from typing import Any, TypeVar, overload

import msgpack

from ltlswarm.protocols.schema import MESSAGE_TYPES, Message, MessageError, from_plain

SCHEMA_VERSION = 1
MSGPACK_ENCODING = "application/msgpack"  # the Zenoh encoding every put carries
MAX_PAYLOAD_BYTES = 1 << 20  # larger payloads are rejected unread

_M = TypeVar("_M", bound=Message)


def encode(msg: Message) -> bytes:
    """Serialize one message with its type tag and the schema version."""
    if not isinstance(msg, Message) or not msg.TAG:
        raise TypeError(f"not a registered message: {type(msg).__name__}")
    envelope = {"v": SCHEMA_VERSION, "type": msg.TAG, "body": msg.to_plain()}
    return msgpack.packb(envelope, use_bin_type=True)


def decode_plain(payload: bytes) -> dict[str, Any]:
    """Unpack and check the envelope only; return it as a plain dict (no field validation)."""
    if not isinstance(payload, bytes | bytearray | memoryview):
        raise MessageError(
            "payload", f"expected bytes, got {type(payload).__name__}", "not_msgpack"
        )
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise MessageError(
            "payload", f"{len(payload)} bytes exceeds {MAX_PAYLOAD_BYTES}", "too_large"
        )
    try:
        envelope = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except (ValueError, TypeError, OverflowError, RecursionError, msgpack.UnpackException) as error:
        raise MessageError(
            "payload", f"not msgpack ({type(error).__name__})", "not_msgpack"
        ) from None
    if not isinstance(envelope, dict):
        raise MessageError(
            "payload", f"expected a map envelope, got {type(envelope).__name__}", "not_envelope"
        )
    extra = set(envelope) - {"v", "type", "body"}
    if extra:
        raise MessageError(
            str(sorted(map(str, extra))[0]), "unknown envelope field", "not_envelope"
        )
    version = envelope.get("v")
    if type(version) is not int:
        raise MessageError("v", f"missing or not an integer: {version!r}", "bad_version")
    if version != SCHEMA_VERSION:
        raise MessageError("v", f"schema version {version} is not {SCHEMA_VERSION}", "bad_version")
    tag = envelope.get("type")
    if not isinstance(tag, str) or tag not in MESSAGE_TYPES:
        raise MessageError("type", f"unknown message type {tag!r}", "unknown_type")
    if "body" not in envelope:
        raise MessageError("body", "missing", "not_envelope")
    return envelope


@overload
def decode(payload: bytes) -> Message: ...
@overload
def decode(payload: bytes, expected: type[_M] | tuple[type[_M], ...]) -> _M: ...
@overload
def decode(payload: bytes, expected: None) -> Message: ...


def decode(payload: bytes, expected: Any = None) -> Any:
    """Decode and validate one message; with `expected`, also require its type."""
    envelope = decode_plain(payload)
    cls = MESSAGE_TYPES[envelope["type"]]
    if expected is not None and not issubclass(cls, expected):
        names = expected.__name__ if isinstance(expected, type) else [e.__name__ for e in expected]
        raise MessageError("type", f"{cls.__name__} where {names} expected", "wrong_message")
    return from_plain(cls, envelope["body"], "body")


def to_json(msg: Message) -> str:
    """One-line JSON of a message: `{"type": tag, ...fields}` (for watch tools and logs)."""
    return json.dumps({"type": msg.TAG, **msg.to_plain()}, separators=(",", ":"), sort_keys=False)


def describe_payload(payload: bytes) -> str:
    """JSON line for any payload: the decoded message, or an error record naming the field."""
    try:
        return to_json(decode(payload))
    except MessageError as error:
        return json.dumps(
            {
                "type": "invalid",
                "reason": error.reason,
                "field": error.field,
                "problem": error.problem,
                "bytes": len(payload),
            },
            separators=(",", ":"),
        )
