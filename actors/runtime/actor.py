"""The actor base: lifecycle hooks, an inbox, request/reply with timeout, metrics.

An actor is configured in its constructor and connects in `run(bus)` (called by the
`Supervisor`). `run` declares the actor's liveliness token `alive/<role>/<id>` and its
request queryable `rpc/<id>`, calls `on_start`, then handles inbox items one at a time:
each accepted message becomes an `Envelope` passed to `on_receive`; for a request the
returned message is the reply. Malformed payloads never reach `on_receive`: they are
rejected, counted in `metrics.rejected` by reason and logged once each. On stop or crash,
teardown cancels timers, undeclares everything, answers queued requests with
`ErrorReply("stopped")`, fails the actor's own pending requests, then calls `on_stop`.
An exception in `on_receive` or a timer calls `on_failure` and crashes the actor: the
supervisor decides whether to restart it.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, Coroutine
from typing import Any, ClassVar, TypeVar

import structlog

from ltlswarm.actors.runtime.bus_types import Bus, BusQuery, BusSample, Declared
from ltlswarm.actors.runtime.envelope import ActorMetrics, Crash, Envelope, RequestError
from ltlswarm.actors.runtime.outbox import Courier, DeliverySettings
from ltlswarm.actors.runtime.timebase import monotonic, wall_time
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.codec import decode, encode
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.schema import Message, MessageError
from ltlswarm.protocols.telemetry import (
    ActorStatus,
    ErrorReply,
    Heartbeat,
    Ping,
    Pong,
    Role,
    StatusQuery,
)

_M = TypeVar("_M", bound=Message)
__all__ = ["Actor", "ActorMetrics", "Envelope", "RequestError"]


class Actor:
    """Base class: override `on_start`, `on_receive`, `on_stop`, `on_failure` as needed."""

    role: ClassVar[Role] = "tool"

    def __init__(
        self,
        actor_id: str,
        *,
        keys: KeySpace,
        clock: SimClock | None = None,
        inbox_size: int = 1024,
    ) -> None:
        self.actor_id = actor_id
        self.keys = keys
        self.clock = clock or SimClock(wall_start=wall_time())
        self.metrics = ActorMetrics()
        self.log = structlog.get_logger("ltlswarm.actor").bind(actor_id=actor_id, role=self.role)
        # messages count against `inbox_size`; control items (liveliness changes, crash and
        # stop notices) are never refused, so a flood cannot hide a robot's loss
        self._inbox: asyncio.Queue[Any] = asyncio.Queue()
        self._inbox_size = inbox_size
        self._declared: list[Declared] = []
        self._timers: set[asyncio.Task[Any]] = set()
        self._pending: set[asyncio.Future[Any]] = set()
        self._bus: Bus | None = None
        self._stopping = False
        self.subscribed: list[str] = []  # key expressions given to listen(), in order
        self.served: list[str] = []  # key expressions given to serve(), in order
        self.delivery = DeliverySettings()  # reliable sends (actors.outbox); set before run
        self.courier: Courier | None = None  # made in run()

    # hooks
    async def on_start(self) -> None:
        """Declare subscriptions and timers here (the bus is connected)."""

    async def on_receive(self, envelope: Envelope) -> Message | None:
        """Handle one message; for a request, the returned message is the reply."""
        return None

    async def on_stop(self) -> None:
        """Release what on_start acquired (subscriptions and timers are released already)."""

    async def on_failure(self, error: BaseException) -> None:
        """Called with the exception that crashed the actor, before teardown."""

    def status_detail(self) -> dict[str, str]:
        """Role-specific facts for ActorStatus replies."""
        return {}

    def alive_view(self) -> tuple[str, ...]:
        """Ids this actor believes alive (for ActorStatus)."""
        return ()

    # facilities for subclasses
    @property
    def bus(self) -> Bus:
        """The connected bus (only inside run)."""
        if self._bus is None:
            raise RuntimeError(f"actor {self.actor_id} is not running")
        return self._bus

    def now(self) -> float:
        """Simulated time now."""
        return self.clock.now(wall_time())

    def listen(self, key_expr: str, *accepts: type[Message]) -> None:
        """Deliver messages on `key_expr` (of the given types, or any) to on_receive."""
        expected = accepts or None

        def on_sample(sample: BusSample) -> None:
            if sample.kind != "put":
                self._reject(sample.key, MessageError("payload", "delete sample", "not_msgpack"))
                return
            released = self.courier.receive(sample, expected) if self.courier else None
            for got, wanted in [(sample, expected)] if released is None else released:
                try:
                    msg: Message = decode(got.payload, wanted)
                except MessageError as error:
                    self._reject(got.key, error)
                    continue
                self._enqueue(Envelope(got.key, msg), got.key)

        self._declared.append(self.bus.subscribe(key_expr, on_sample))
        self.subscribed.append(key_expr)

    def serve(self, key_expr: str) -> None:
        """Deliver queries on `key_expr` to on_receive as requests."""

        def on_query(query: BusQuery) -> None:
            try:
                msg = decode(query.payload or b"")
            except MessageError as error:
                self._reject(query.key, error)
                self._answer(query, ErrorReply(code="rejected", message=str(error)))
                return
            if not self._enqueue(Envelope(query.key, msg, query), query.key):
                self._answer(query, ErrorReply(code="busy", message="inbox full"))

        self._declared.append(self.bus.queryable(key_expr, on_query))
        self.served.append(key_expr)

    def watch_liveliness(
        self, key_expr: str, handler: Callable[[str, bool], Awaitable[None]]
    ) -> None:
        """Run `await handler(key, alive)` in the actor's order for each token change."""

        def on_change(key: str, alive: bool) -> None:
            if not self._stopping:
                self._inbox.put_nowait(lambda: handler(key, alive))

        self._declared.append(self.bus.subscribe_liveliness(key_expr, on_change, history=True))

    def publish(self, key: str, msg: Message) -> None:
        """Put one message on `key`."""
        self.bus.put(key, encode(msg), droppable=msg.DROPPABLE)
        self.metrics.sent[msg.TAG] += 1

    def send(self, key: str, msg: Message, to: str) -> None:
        """Put `msg` on `key` reliably for actor `to`: durable outbox, acknowledged, resent."""
        if self.courier is None:
            raise RuntimeError(f"actor {self.actor_id} is not running")
        self.courier.send(key, msg, to)
        self.metrics.sent[msg.TAG] += 1

    def every(self, period: float, tick: Callable[[], Awaitable[None] | None]) -> None:
        """Call `tick()` every `period` wall seconds until the actor stops; errors crash it."""

        async def loop() -> None:
            next_at = monotonic()
            while True:
                next_at += period
                result = tick()
                if result is not None:
                    await result
                await asyncio.sleep(max(0.0, next_at - monotonic()))

        self.spawn(loop())

    def spawn(self, work: Coroutine[Any, Any, Any]) -> asyncio.Task[Any]:
        """Run `work` in the background until it ends or the actor stops; errors crash it."""

        async def guarded() -> None:
            try:
                await work
            except asyncio.CancelledError:
                raise
            except Exception as error:
                self._inbox.put_nowait(Crash(error))

        task = asyncio.get_running_loop().create_task(guarded())
        self._timers.add(task)
        task.add_done_callback(self._timers.discard)
        task.add_done_callback(lambda _: work.close())  # never started (stopped first): no warning
        return task

    def start_heartbeat(self, period: float) -> None:
        """Publish a Heartbeat on `heartbeat/<role>/<id>` every `period` wall seconds."""
        key = self.keys.heartbeat(self.role, self.actor_id)
        beats = iter(range(1, 2**62))

        def beat() -> None:
            self.publish(
                key,
                Heartbeat(
                    actor_id=self.actor_id,
                    role=self.role,
                    time=max(0.0, self.now()),
                    seq=next(beats),
                ),
            )

        self.every(period, beat)

    async def request(
        self,
        key: str,
        msg: Message,
        *,
        timeout: float = 2.0,
        expect: type[_M] = Message,  # type: ignore[assignment]
    ) -> _M:
        """Send a request to the queryable on `key`; return its reply or raise RequestError."""
        future = asyncio.ensure_future(self.bus.get(key, encode(msg), timeout=timeout))
        self._pending.add(future)
        self.metrics.sent[msg.TAG] += 1
        try:
            replies = await future
        except asyncio.CancelledError:
            # Teardown cancels pending request futures: their callers get a RequestError.
            # But when the calling task itself is being cancelled, the cancellation must go
            # on: a caller that retries on RequestError would otherwise never stop.
            task = asyncio.current_task()
            if self._stopping and (task is None or not task.cancelling()):
                raise RequestError(key, "requester stopped", "stopped") from None
            raise
        finally:
            self._pending.discard(future)
        if not replies:
            raise RequestError(key, f"no reply within {timeout} s", "timeout")
        reply = replies[0]
        try:
            answer: Message = decode(reply.payload)
        except MessageError as error:
            raise RequestError(key, f"undecodable reply: {error}", "bad_reply") from None
        if isinstance(answer, ErrorReply):
            raise RequestError(key, answer.message, answer.code)
        if not reply.ok or not isinstance(answer, expect):
            raise RequestError(key, f"unexpected reply {answer.TAG}", "bad_reply")
        return answer

    async def stop(self) -> None:
        """Ask the actor to stop after the message in hand."""
        self._stopping = True
        self._inbox.put_nowait(None)

    # the run loop
    async def run(self, bus: Bus) -> None:
        """Connect, start, process the inbox until stopped; teardown always runs.

        One run per instance (the supervisor builds a fresh one for every start); a stop
        requested before `run` begins ends it right after `on_start`.
        """
        self._bus = bus
        self.log.info("actor.starting")
        try:
            self._declared.append(bus.declare_token(self.keys.alive(self.role, self.actor_id)))
            self.serve(self.keys.rpc(self.actor_id))
            self.courier = Courier(self, self.delivery)
            self._declared.append(bus.subscribe(self.keys.ack(self.actor_id), self.courier.on_ack))
            self.every(self.delivery.tick_wall_s, self.courier.flush)
            await self.on_start()
            await self._process_inbox()
        except asyncio.CancelledError:
            raise
        except Exception as error:
            self.log.error("actor.failed", error=repr(error))
            await self._call_quietly(self.on_failure(error))
            raise
        finally:
            await self._teardown()

    async def _process_inbox(self) -> None:
        while not self._stopping:
            item = await self._inbox.get()
            if item is None:
                return
            if isinstance(item, Crash):
                raise item.error
            if isinstance(item, Envelope):
                await self._handle(item)
            else:
                await item()

    async def _handle(self, envelope: Envelope) -> None:
        self.metrics.received[envelope.message.TAG] += 1
        try:
            reply = await self._builtin(envelope) or await self.on_receive(envelope)
        except Exception as error:
            if envelope.query is not None:
                self._answer(envelope.query, ErrorReply(code="handler_failed", message=repr(error)))
            raise
        if envelope.query is not None:
            self._answer(
                envelope.query,
                reply
                or ErrorReply(
                    code="unsupported",
                    message=f"{self.actor_id} does not answer {envelope.message.TAG}",
                ),
            )

    async def _builtin(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if envelope.query is None or envelope.key != self.keys.rpc(self.actor_id):
            return None
        if isinstance(msg, Ping):
            return Pong(nonce=msg.nonce, sent_at=msg.sent_at, responder=self.actor_id)
        if isinstance(msg, StatusQuery):
            return ActorStatus(
                actor_id=self.actor_id,
                role=self.role,
                time=max(0.0, self.now()),
                received=self.metrics.received_total,
                sent=self.metrics.sent_total,
                rejected=dict(self.metrics.rejected),
                alive=self.alive_view(),
                detail={**self.status_detail(), **(self.courier.detail() if self.courier else {})},
            )
        return None

    async def _teardown(self) -> None:
        # Undeclare first: the token vanishes (peers see the actor gone) and nothing new
        # arrives, whatever the background work still does; then fail our own requests, so
        # work waiting on a reply ends at once, and only then wait for the background work.
        self._stopping = True
        for declared in self._declared:
            declared.close()
        self._declared.clear()
        for future in list(self._pending):
            future.cancel()
        timers = list(self._timers)
        for timer in timers:
            timer.cancel()
        await asyncio.gather(*timers, return_exceptions=True)
        self._timers.clear()
        while not self._inbox.empty():
            item = self._inbox.get_nowait()
            if isinstance(item, Envelope) and item.query is not None:
                self._answer(item.query, ErrorReply(code="stopped", message="actor stopped"))
        await self._call_quietly(self.on_stop())
        if self.courier is not None:
            self.courier.close()
        self._bus = None
        self.log.info("actor.stopped")

    # internals
    def _enqueue(self, item: Any, key: str) -> bool:
        if self._stopping:
            return False
        if self._inbox.qsize() >= self._inbox_size:
            self._reject(key, MessageError("inbox", "inbox full, message dropped", "inbox_full"))
            return False
        self._inbox.put_nowait(item)
        return True

    def _reject(self, key: str, error: MessageError) -> None:
        self.metrics.rejected[error.reason] += 1
        self.log.warning(
            "actor.rejected", key=key, reason=error.reason, field=error.field, problem=error.problem
        )

    def _answer(self, query: BusQuery, reply: Message) -> None:
        query.reply(encode(reply))
        self.metrics.sent[reply.TAG] += 1

    async def _call_quietly(self, hook: Awaitable[None]) -> None:
        try:
            await hook
        except Exception:
            self.log.exception("actor.hook_failed")
