"""The one Zenoh adapter: every zenoh call of ltlswarm goes through `ZenohBus`.

zenoh-python has no asyncio API, so this module bridges it:
- subscriber, queryable, liveliness and get-reply callbacks run on Zenoh's threads; they
  only copy the sample into plain Python values and hand it to the event loop with
  `loop.call_soon_threadsafe` — never block, never call back into Zenoh there;
- `get` uses a callback handler whose drop hook resolves an asyncio future, so nothing
  blocks; opening and closing a session (which may block) go through `asyncio.to_thread`;
- get-reply and queryable callbacks run directly on Zenoh's thread (`indirect=False`):
  with the default, zenoh-python starts a Python thread for every get (profiled: most of a
  request's cost). They only copy and enqueue, so they never hold Zenoh up. Subscribers
  keep Zenoh's own callback thread, which absorbs bursts better;
- every put and reply carries `Encoding("application/msgpack")`;
- `close()` undeclares everything and closes the session (a session left open with a
  callback subscriber hangs interpreter exit); `async with await ZenohBus.open(...)`.
Actors see only the plain types of `actors.runtime.bus_types` (the `Bus` protocol, which
the in-memory bus implements too) — no zenoh types.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections import deque
from collections.abc import Callable
from typing import Any, Literal

import structlog
import zenoh

from ltlswarm.actors.runtime.bus_types import (
    BusQuery,
    BusReply,
    BusSample,
    Declared,
    ZenohSettings,
)
from ltlswarm.protocols.codec import MSGPACK_ENCODING

log = structlog.get_logger("ltlswarm.bus")
MSGPACK = zenoh.Encoding(MSGPACK_ENCODING)
_DROP, _BLOCK = zenoh.CongestionControl.DROP, zenoh.CongestionControl.BLOCK
_DRAIN_BURST = 512  # handed-over items run per loop turn before yielding to other work


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    """The zenoh.Config `settings` describe (order: see `ZenohSettings`)."""
    config = (zenoh.Config.from_file(settings.config_file) if settings.config_file
              else zenoh.Config())
    config.insert_json5("mode", json.dumps(settings.mode))
    if settings.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    if settings.listen:
        config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    for path, value in settings.cfg:
        try:
            config.insert_json5(path, value)
        except Exception:
            config.insert_json5(path, json.dumps(value))
    return config


class BusOpenError(OSError):
    """The Zenoh session could not be opened (a port in use, a bad endpoint); says which."""


class ZenohBus:
    """A Zenoh session bridged to one asyncio loop. Open with `await ZenohBus.open(settings)`."""

    def __init__(self, session: zenoh.Session, loop: asyncio.AbstractEventLoop) -> None:
        self._session = session
        self._loop = loop
        self._declared: set[Declared] = set()
        self._queries: set[asyncio.Future[None]] = set()  # gets and liveliness gets in flight
        self._closed = False
        self.zid = str(session.zid())
        # hand-over from Zenoh threads: items queue here; one loop wake-up drains a burst
        self._pending: deque[tuple[Callable[[Any], Any], Any]] = deque()
        self._lock = threading.Lock()
        self._drain_scheduled = False

    @classmethod
    async def open(cls, settings: ZenohSettings) -> ZenohBus:
        """Open a session (off the loop: connecting may block)."""
        config = zenoh_config(settings)
        try:
            session = await asyncio.to_thread(zenoh.open, config)
        except zenoh.ZError as error:  # e.g. the listen port is taken by another run
            raise BusOpenError(f"cannot open the Zenoh session (listen {list(settings.listen)}, "
                               f"connect {list(settings.connect)}): "
                               f"{str(error).split(' at /')[0]}") from error
        return cls(session, asyncio.get_running_loop())

    async def __aenter__(self) -> ZenohBus:
        return self

    async def __aexit__(self, *_exc: object) -> None:
        await self.close()

    @property
    def session(self) -> zenoh.Session:
        """The raw session (for `bench bus`'s plain zenoh-python baseline only)."""
        return self._session

    @property
    def closed(self) -> bool:
        """True once close() ran."""
        return self._closed

    async def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for declared in list(self._declared):
            declared.close()
        for waiting in list(self._queries):  # gets in flight end now, with what they have
            _finish(waiting)
        await asyncio.to_thread(self._session.close)

    # publishing
    def put(
        self, key: str, payload: bytes, *, droppable: bool = False, attachment: bytes | None = None
    ) -> None:
        """Publish a msgpack payload on `key`.

        `droppable=True` (periodic telemetry) lets Zenoh drop it when its queues are full;
        otherwise the put waits for queue space, so plans, dispatches and events are not lost.
        """
        if self._closed:
            raise RuntimeError("bus is closed")
        congestion = _DROP if droppable else _BLOCK
        self._session.put(
            key, payload, encoding=MSGPACK, congestion_control=congestion, attachment=attachment
        )

    def put_raw(
        self, key: str, payload: bytes, encoding: str = MSGPACK_ENCODING, block: bool = False
    ) -> None:
        """Publish arbitrary bytes (tests and fuzzing send hostile payloads with it).

        `block=True` waits for queue space instead of dropping under load (exact counts).
        """
        congestion = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        self._session.put(
            key, payload, encoding=zenoh.Encoding(encoding), congestion_control=congestion
        )

    # receiving
    def subscribe(self, key_expr: str, handler: Callable[[BusSample], None]) -> Declared:
        """Call `handler(sample)` on the loop for each sample on `key_expr`."""

        def on_sample(sample: zenoh.Sample) -> None:
            self._hand_over(handler, _to_bus_sample(sample))

        subscriber = self._session.declare_subscriber(key_expr, on_sample)
        return self._remember(subscriber, f"subscriber {key_expr}")

    def queryable(self, key_expr: str, handler: Callable[[BusQuery], None]) -> Declared:
        """Call `handler(query)` on the loop for each query on `key_expr`; it must answer."""
        concrete = "*" not in key_expr

        def on_query(query: zenoh.Query) -> None:
            asked = str(query.key_expr)
            payload = query.payload.to_bytes() if query.payload is not None else None
            bus_query = _bus_query(query, asked, payload, key_expr if concrete else asked)
            if not self._hand_over(handler, bus_query):
                query.drop()

        queryable = self._session.declare_queryable(
            key_expr, zenoh.handlers.Callback(on_query, indirect=False)
        )
        return self._remember(queryable, f"queryable {key_expr}")

    async def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[BusReply]:
        """Query `selector`; gather replies until every queryable answered or `timeout`."""
        done: asyncio.Future[None] = self._loop.create_future()
        replies: list[BusReply] = []

        def on_reply(reply: zenoh.Reply) -> None:
            self._hand_over(replies.append, _to_bus_reply(reply))

        def on_done() -> None:
            self._hand_over(_finish, done)

        kwargs: dict[str, Any] = {"timeout": timeout}
        if payload is not None:
            kwargs.update(payload=payload, encoding=MSGPACK)
        self._session.get(
            selector, zenoh.handlers.Callback(on_reply, on_done, indirect=False), **kwargs
        )
        await self._wait_done(done, timeout + 1.0, selector)
        return list(replies)

    # liveliness
    def declare_token(self, key: str) -> Declared:
        """Declare a liveliness token; it vanishes when closed or when this process dies."""
        token = self._session.liveliness().declare_token(key)
        return self._remember(token, f"token {key}")

    def subscribe_liveliness(
        self, key_expr: str, handler: Callable[[str, bool], None], history: bool = True
    ) -> Declared:
        """Call `handler(key, alive)` on the loop for tokens appearing/vanishing on `key_expr`."""

        def on_sample(sample: zenoh.Sample) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            self._hand_over(lambda pair: handler(*pair), (str(sample.key_expr), alive))

        subscriber = self._session.liveliness().declare_subscriber(
            key_expr, on_sample, history=history
        )
        return self._remember(subscriber, f"liveliness subscriber {key_expr}")

    async def alive_tokens(self, key_expr: str, timeout: float = 2.0) -> list[str]:
        """Keys of the liveliness tokens currently alive on `key_expr`."""
        done: asyncio.Future[None] = self._loop.create_future()
        keys: list[str] = []

        def on_reply(reply: zenoh.Reply) -> None:
            if reply.ok is not None:
                self._hand_over(keys.append, str(reply.ok.key_expr))

        def on_done() -> None:
            self._hand_over(_finish, done)

        self._session.liveliness().get(
            key_expr, zenoh.handlers.Callback(on_reply, on_done, indirect=False), timeout=timeout
        )
        await self._wait_done(done, timeout + 1.0, key_expr)
        return sorted(keys)

    # internals
    async def _wait_done(self, done: asyncio.Future[None], limit: float, what: str) -> None:
        """Wait for a query's end; Zenoh's own timeout should end it first."""

        def give_up() -> None:
            if not done.done():
                log.warning("bus.query_unfinished", selector=what, limit=limit)
                done.set_result(None)

        guard = self._loop.call_later(limit, give_up)
        self._queries.add(done)
        try:
            await done
        finally:
            guard.cancel()
            self._queries.discard(done)

    def _hand_over(self, handler: Callable[[Any], Any], item: Any) -> bool:
        """From a Zenoh thread: schedule `handler(item)` on the loop. False if impossible.

        Items keep their order; a burst costs one loop wake-up, not one per sample.
        """
        if self._closed or self._loop.is_closed():
            return False
        self._pending.append((handler, item))
        with self._lock:
            if self._drain_scheduled:
                return True
            self._drain_scheduled = True
        try:
            self._loop.call_soon_threadsafe(self._drain)
        except RuntimeError:  # the loop closed between the check and the call
            return False
        return True

    def _drain(self) -> None:
        """On the loop: run the handed-over items (at most a bounded burst per turn)."""
        with self._lock:
            self._drain_scheduled = False
        for _ in range(_DRAIN_BURST):
            try:
                handler, item = self._pending.popleft()
            except IndexError:
                return
            _run_handler(handler, item)
        with self._lock:  # more left: continue on the next loop turn, after other work
            if self._drain_scheduled:
                return
            self._drain_scheduled = True
        self._loop.call_soon(self._drain)

    def _remember(self, entity: Any, what: str) -> Declared:
        def undeclare() -> None:
            self._declared.discard(declared)
            try:
                entity.undeclare()
            except Exception as error:
                log.debug("bus.undeclare_failed", what=what, error=repr(error))

        declared = Declared(undeclare, what)
        self._declared.add(declared)
        return declared

def _finish(done: asyncio.Future[None]) -> None:
    if not done.done():
        done.set_result(None)


def _run_handler(handler: Callable[[Any], Any], item: Any) -> None:
    try:
        handler(item)
    except Exception:  # a handler bug must not kill the loop's callback machinery
        log.exception("bus.handler_failed", handler=getattr(handler, "__qualname__", "?"))


def _to_bus_sample(sample: zenoh.Sample) -> BusSample:
    kind: Literal["put", "delete"] = "put" if sample.kind == zenoh.SampleKind.PUT else "delete"
    return BusSample(
        key=str(sample.key_expr),
        payload=sample.payload.to_bytes(),
        kind=kind,
        encoding=str(sample.encoding),
        attachment=sample.attachment.to_bytes() if sample.attachment is not None else None,
    )


def _to_bus_reply(reply: zenoh.Reply) -> BusReply:
    if reply.ok is not None:
        return BusReply(ok=True, key=str(reply.ok.key_expr), payload=reply.ok.payload.to_bytes())
    error = reply.err
    return BusReply(ok=False, key="", payload=error.payload.to_bytes() if error else b"")


def _bus_query(query: zenoh.Query, asked: str, payload: bytes | None, reply_key: str) -> BusQuery:
    """A BusQuery answering through `query` (replies carry the msgpack encoding)."""

    def send(ok: bool, data: bytes) -> None:
        try:
            if ok:
                query.reply(reply_key, data, encoding=MSGPACK)
            else:
                query.reply_err(data, encoding=MSGPACK)
        except Exception as error:
            log.warning("bus.reply_failed", key=asked, error=repr(error))

    return BusQuery(asked, payload, send, query.drop)
