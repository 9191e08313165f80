"""What actors see of a bus: plain-value samples, queries and replies, and the `Bus` protocol.

Two buses implement `Bus`: `actors.runtime.bus.ZenohBus` (the one Zenoh adapter) and
`actors.runtime.memory.MemoryBus` (in-process, for tests and lockstep runs). Actors, the
supervisor and the outbox are written against this protocol only, so the same actor runs
on either. `ZenohSettings` says how to open a Zenoh session (the option chain of the
zenoh-python examples); only the Zenoh adapter turns it into a `zenoh.Config`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Literal, Protocol

Mode = Literal["peer", "client", "router"]


@dataclass(frozen=True)
class ZenohSettings:
    """How to open a session, applied in the zenoh-python examples' order.

    Order: `config_file` (or defaults), then `mode`, `connect`, `listen`, multicast
    scouting, then each `cfg` (KEY, JSON5 VALUE) pair last, so --cfg overrides everything.
    """

    mode: Mode = "peer"  # peer, client or router
    connect: tuple[str, ...] = ()  # endpoints to connect to, e.g. tcp/127.0.0.1:7447
    listen: tuple[str, ...] = ()  # endpoints to listen on
    config_file: str | None = None  # a zenoh JSON5 config file
    cfg: tuple[tuple[str, str], ...] = ()  # (path, json5 value) overrides
    multicast_scouting: bool = False  # off by default: loopback and explicit endpoints


def loopback_peer(
    listen_port: int | None = None, connect_ports: Iterable[int] = ()
) -> ZenohSettings:
    """Peer settings on 127.0.0.1 only, multicast scouting off (single-process runs, tests)."""
    return ZenohSettings(
        mode="peer",
        listen=(f"tcp/127.0.0.1:{listen_port}",) if listen_port is not None else (),
        connect=tuple(f"tcp/127.0.0.1:{port}" for port in connect_ports),
    )


def client_of(*endpoints: str) -> ZenohSettings:
    """Client settings connecting to the given router endpoints."""
    return ZenohSettings(mode="client", connect=tuple(endpoints))


def router_on(*endpoints: str) -> ZenohSettings:
    """Router settings listening on the given endpoints."""
    return ZenohSettings(mode="router", listen=tuple(endpoints))


@dataclass(frozen=True)
class BusSample:
    """A received sample as plain values."""

    key: str  # the concrete key it was put on
    payload: bytes  # raw payload (empty for deletes)
    kind: Literal["put", "delete"]  # put or delete
    encoding: str  # the encoding the sender declared
    attachment: bytes | None = None  # the sender's attachment (a reliable send's DeliveryTag)


@dataclass(frozen=True)
class BusReply:
    """One reply to a get: ok with a key and payload, or an error payload."""

    ok: bool  # False for a ReplyError
    key: str  # key of the reply ("" for errors)
    payload: bytes  # reply payload


@dataclass
class BusQuery:
    """An incoming query; answer once with `reply` or `reply_error` (later calls are ignored).

    `_send(ok, payload)` delivers one reply and `_done()` ends the query; the bus that made
    the query supplies both."""

    key: str  # the key expression asked for
    payload: bytes | None  # the query's payload, if any
    _send: Callable[[bool, bytes], None] = field(repr=False)
    _done: Callable[[], None] = field(repr=False)
    answered: bool = False

    def reply(self, payload: bytes) -> None:
        """Answer with a msgpack payload and finish the query."""
        self._finish(True, payload)

    def reply_error(self, payload: bytes) -> None:
        """Answer with an error payload and finish the query."""
        self._finish(False, payload)

    def drop(self) -> None:
        """Finish without an answer (the asker's get ends with what it has)."""
        if not self.answered:
            self.answered = True
            self._done()

    def _finish(self, ok: bool, payload: bytes) -> None:
        if self.answered:
            return
        self.answered = True
        try:
            self._send(ok, payload)
        finally:
            self._done()


class Declared:
    """Handle of a declared subscriber, queryable or token; `close()` undeclares it."""

    def __init__(self, undeclare: Callable[[], None], what: str) -> None:
        self._undeclare: Callable[[], None] | None = undeclare
        self.what = what

    def close(self) -> None:
        """Undeclare (idempotent)."""
        undeclare, self._undeclare = self._undeclare, None
        if undeclare is not None:
            undeclare()


class Bus(Protocol):
    """The bus interface every actor uses (see the module docstring)."""

    zid: str

    @property
    def closed(self) -> bool:
        """True once close() ran."""
        ...

    async def close(self) -> None:
        """Undeclare everything and end the session (idempotent)."""

    def put(
        self, key: str, payload: bytes, *, droppable: bool = False, attachment: bytes | None = None
    ) -> None:
        """Publish a msgpack payload on `key` (`droppable`: telemetry that may be dropped)."""

    def put_raw(
        self, key: str, payload: bytes, encoding: str = ..., block: bool = False
    ) -> None:
        """Publish arbitrary bytes (tests and fuzzing send hostile payloads with it)."""

    def subscribe(self, key_expr: str, handler: Callable[[BusSample], None]) -> Declared:
        """Call `handler(sample)` on the loop for each sample on `key_expr`."""
        ...

    def queryable(self, key_expr: str, handler: Callable[[BusQuery], None]) -> Declared:
        """Call `handler(query)` on the loop for each query on `key_expr`; it must answer."""
        ...

    async def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[BusReply]:
        """Query `selector`; gather replies until every queryable answered or `timeout`."""
        ...

    def declare_token(self, key: str) -> Declared:
        """Declare a liveliness token; it vanishes when closed or when the session ends."""
        ...

    def subscribe_liveliness(
        self, key_expr: str, handler: Callable[[str, bool], None], history: bool = True
    ) -> Declared:
        """Call `handler(key, alive)` on the loop for tokens appearing/vanishing."""
        ...

    async def alive_tokens(self, key_expr: str, timeout: float = 2.0) -> list[str]:
        """Keys of the liveliness tokens currently alive on `key_expr`."""
        ...
