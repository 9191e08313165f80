"""Decoder plug-in for the `zenoh-cli` package (entry point group `zenoh_cli.codecs.decoders`).

zenoh-cli 0.7.0 loads each entry point of that group as a function
`decoder(key_expr, payload: bytes) -> str` and prints what it returns; so
`zenoh subscribe -k 'ltlswarm/**' --decoder msgpack` prints one JSON line per message.
Payloads that are not our messages print as an `{"type": "invalid", ...}` record instead of
raising, so one bad sample never stops the subscription.
"""

from __future__ import annotations

from typing import Any

from ltlswarm.protocols.codec import describe_payload


def decode_msgpack(key_expr: Any, payload: bytes) -> str:
    """Decode one ltlswarm msgpack payload into a JSON line (the key is not needed)."""
    return describe_payload(bytes(payload))
