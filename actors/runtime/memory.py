"""An in-process bus: the `Bus` protocol without Zenoh, for tests and lockstep runs.

`MemoryNetwork()` is a little Zenoh of its own: any number of sessions (`network.session()`,
each a `MemoryBus`) see each other's puts, queryables and liveliness tokens. Deliveries go
through the event loop (`call_soon`), never straight into the caller, so a handler runs
after the put that caused it returns — as with Zenoh, whose callbacks come from its
threads. Order is kept per session. Key expressions follow Zenoh's rules for the parts
ltlswarm uses: chunks separated by `/`, `*` matches one chunk, `**` any number (zero
included). Closing a session undeclares its subscribers and queryables and drops its
liveliness tokens, which the others see vanish: what a process death looks like.

On a `VirtualTimeLoop` (actors.runtime.timebase) a whole deployment on one network runs
in virtual time, deterministic in its order of events.
"""

from __future__ import annotations

import asyncio
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

from ltlswarm.actors.runtime.bus_types import BusQuery, BusReply, BusSample, Declared
from ltlswarm.protocols.codec import MSGPACK_ENCODING

_session_ids = itertools.count(1)


@lru_cache(maxsize=4096)
def _chunks(key: str) -> tuple[str, ...]:
    return tuple(key.split("/"))


@lru_cache(maxsize=65536)
def matches(key_expr: str, key: str) -> bool:
    """True when the concrete `key` is in the key expression `key_expr` (`*`, `**`)."""
    return _match(_chunks(key_expr), _chunks(key))


def _match(pattern: tuple[str, ...], key: tuple[str, ...]) -> bool:
    if not pattern:
        return not key
    head, rest = pattern[0], pattern[1:]
    if head == "**":
        return any(_match(rest, key[i:]) for i in range(len(key) + 1))
    if not key:
        return False
    return (head == "*" or head == key[0]) and _match(rest, key[1:])


@dataclass(eq=False)
class _Subscriber:
    key_expr: str
    handler: Callable[[BusSample], None]
    session: MemoryBus


@dataclass(eq=False)
class _Queryable:
    key_expr: str
    handler: Callable[[BusQuery], None]
    session: MemoryBus


@dataclass(eq=False)
class _LivelinessWatch:
    key_expr: str
    handler: Callable[[str, bool], None]
    session: MemoryBus


@dataclass(eq=False)
class MemoryNetwork:
    """The shared medium of a set of `MemoryBus` sessions (see the module docstring)."""

    subscribers: list[_Subscriber] = field(default_factory=list)
    queryables: list[_Queryable] = field(default_factory=list)
    watches: list[_LivelinessWatch] = field(default_factory=list)
    tokens: dict[str, int] = field(default_factory=dict)  # key -> declarations alive
    delivered: int = 0  # samples handed to subscribers (for benches and tests)

    def session(self) -> MemoryBus:
        """A new session on this network."""
        return MemoryBus(self)

    def _token_changed(self, key: str, alive: bool) -> None:
        for watch in list(self.watches):
            if matches(watch.key_expr, key):
                watch.session._later(watch.handler, key, alive)


class MemoryBus:
    """One session of a `MemoryNetwork`; implements `actors.runtime.bus_types.Bus`."""

    def __init__(self, network: MemoryNetwork | None = None) -> None:
        self.network = network or MemoryNetwork()
        self.zid = f"memory-{next(_session_ids)}"
        self._declared: set[Declared] = set()
        self._closed = False
        self._loop: asyncio.AbstractEventLoop | None = None

    @classmethod
    async def open(cls, network: MemoryNetwork | None = None) -> MemoryBus:
        """A session on `network` (a fresh network when None)."""
        return cls(network)

    async def __aenter__(self) -> MemoryBus:
        return self

    async def __aexit__(self, *_exc: object) -> None:
        await self.close()

    @property
    def closed(self) -> bool:
        """True once close() ran."""
        return self._closed

    async def close(self) -> None:
        """Undeclare everything (the others see this session's tokens vanish)."""
        if self._closed:
            return
        self._closed = True
        for declared in list(self._declared):
            declared.close()

    # publishing
    def put(
        self, key: str, payload: bytes, *, droppable: bool = False, attachment: bytes | None = None
    ) -> None:
        """Deliver `payload` to every subscriber whose key expression matches `key`."""
        self._check_open()
        self._deliver(BusSample(key, payload, "put", MSGPACK_ENCODING, attachment))

    def put_raw(
        self, key: str, payload: bytes, encoding: str = MSGPACK_ENCODING, block: bool = False
    ) -> None:
        """Deliver arbitrary bytes (tests and fuzzing)."""
        self._check_open()
        self._deliver(BusSample(key, payload, "put", encoding))

    def _deliver(self, sample: BusSample) -> None:
        for subscriber in list(self.network.subscribers):
            if matches(subscriber.key_expr, sample.key):
                self.network.delivered += 1
                subscriber.session._later(subscriber.handler, sample)

    # receiving
    def subscribe(self, key_expr: str, handler: Callable[[BusSample], None]) -> Declared:
        """Call `handler(sample)` on the loop for each sample on `key_expr`."""
        self._check_open()
        entry = _Subscriber(key_expr, handler, self)
        self.network.subscribers.append(entry)
        return self._remember(lambda: _discard(self.network.subscribers, entry),
                              f"subscriber {key_expr}")

    def queryable(self, key_expr: str, handler: Callable[[BusQuery], None]) -> Declared:
        """Call `handler(query)` on the loop for each query on `key_expr`."""
        self._check_open()
        entry = _Queryable(key_expr, handler, self)
        self.network.queryables.append(entry)
        return self._remember(lambda: _discard(self.network.queryables, entry),
                              f"queryable {key_expr}")

    async def get(
        self, selector: str, payload: bytes | None = None, timeout: float = 2.0
    ) -> list[BusReply]:
        """Query every matching queryable; replies until all answered or `timeout`."""
        self._check_open()
        targets = [q for q in self.network.queryables
                   if matches(q.key_expr, selector) or matches(selector, q.key_expr)]
        replies: list[BusReply] = []
        if not targets:
            return replies
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        open_count = [len(targets)]

        def finished() -> None:
            open_count[0] -= 1
            if open_count[0] == 0 and not done.done():
                done.set_result(None)

        for target in targets:
            reply_key = target.key_expr if "*" not in target.key_expr else selector

            def send(ok: bool, data: bytes, key: str = reply_key) -> None:
                replies.append(BusReply(ok, key if ok else "", data))

            query = BusQuery(selector, payload, send, _once(finished))
            target.session._later(target.handler, query)
        # asyncio.wait, not wait_for: on Python 3.11 wait_for returns the result instead of
        # raising when the caller is cancelled just as the replies complete, and the
        # caller's cancellation is lost (an actor's stop then waits for a loop that goes on)
        await asyncio.wait({done}, timeout=timeout)
        return list(replies)

    # liveliness
    def declare_token(self, key: str) -> Declared:
        """Declare a liveliness token; it vanishes when closed or when the session closes."""
        self._check_open()
        tokens = self.network.tokens
        tokens[key] = tokens.get(key, 0) + 1
        if tokens[key] == 1:
            self.network._token_changed(key, True)

        def undeclare() -> None:
            tokens[key] -= 1
            if tokens[key] == 0:
                del tokens[key]
                self.network._token_changed(key, False)

        return self._remember(undeclare, f"token {key}")

    def subscribe_liveliness(
        self, key_expr: str, handler: Callable[[str, bool], None], history: bool = True
    ) -> Declared:
        """Call `handler(key, alive)` for tokens appearing/vanishing (and those alive now)."""
        self._check_open()
        entry = _LivelinessWatch(key_expr, handler, self)
        self.network.watches.append(entry)
        if history:
            for key in sorted(self.network.tokens):
                if matches(key_expr, key):
                    self._later(handler, key, True)
        return self._remember(lambda: _discard(self.network.watches, entry),
                              f"liveliness subscriber {key_expr}")

    async def alive_tokens(self, key_expr: str, timeout: float = 2.0) -> list[str]:
        """Keys of the liveliness tokens currently alive on `key_expr`."""
        await asyncio.sleep(0)
        return sorted(k for k in self.network.tokens if matches(key_expr, k))

    # internals
    def _later(self, handler: Callable[..., None], *args: object) -> None:
        """Run `handler(*args)` on this session's loop, after the current callback."""
        if self._closed:
            return
        loop = self._loop
        if loop is None or loop.is_closed():
            loop = self._loop = asyncio.get_running_loop()
        loop.call_soon(_run, handler, args)

    def _remember(self, undeclare: Callable[[], None], what: str) -> Declared:
        def undeclare_once() -> None:
            self._declared.discard(declared)
            undeclare()

        declared = Declared(undeclare_once, what)
        self._declared.add(declared)
        return declared

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("bus is closed")


def _discard(entries: list, entry: object) -> None:
    if entry in entries:
        entries.remove(entry)


def _once(work: Callable[[], None]) -> Callable[[], None]:
    called = [False]

    def call() -> None:
        if not called[0]:
            called[0] = True
            work()

    return call


def _run(handler: Callable[..., None], args: tuple[object, ...]) -> None:
    import structlog

    try:
        handler(*args)
    except Exception:  # a handler bug must not break the loop's callback machinery
        structlog.get_logger("ltlswarm.bus").exception(
            "bus.handler_failed", handler=getattr(handler, "__qualname__", "?"))
