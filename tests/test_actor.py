"""Actor base and supervision over real loopback Zenoh sessions."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from structlog.testing import capture_logs

from ltlswarm.actors.runtime.actor import Actor, Envelope, RequestError
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, loopback_peer
from ltlswarm.actors.runtime.supervisor import RestartPolicy, Supervisor
from ltlswarm.protocols import (
    ActorFailure,
    ActorStatus,
    KeySpace,
    Ping,
    Pong,
    StatusQuery,
    decode,
    encode,
)
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import Heartbeat

from helpers.zenoh_ports import free_port

pytestmark = [pytest.mark.zenoh, pytest.mark.timeout(60)]
KEYS = KeySpace("test-actor")


class Recorder(Actor):
    """Records its lifecycle and every heartbeat; answers Ping requests slowly if asked."""

    role = "tool"

    def __init__(
        self,
        actor_id: str,
        journal: list[str],
        delay: float = 0.0,
        crash_on: int | None = None,
        inbox_size: int = 1024,
    ) -> None:
        super().__init__(actor_id, keys=KEYS, inbox_size=inbox_size)
        self.journal, self.delay, self.crash_on = journal, delay, crash_on

    async def on_start(self) -> None:
        self.journal.append("start")
        self.listen(KEYS.heartbeat("tool", "*"), Heartbeat)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        self.journal.append(f"receive {msg.TAG}")
        if isinstance(msg, Heartbeat) and msg.seq == self.crash_on:
            raise RuntimeError(f"crash on {msg.seq}")
        if self.delay:
            await asyncio.sleep(self.delay)
        return None

    async def on_stop(self) -> None:
        self.journal.append("stop")

    async def on_failure(self, error: BaseException) -> None:
        self.journal.append(f"failure {error}")


async def _pair() -> tuple[Bus, Bus]:
    port = free_port()
    first = await ZenohBus.open(loopback_peer(listen_port=port))
    second = await ZenohBus.open(loopback_peer(connect_ports=[port]))
    await asyncio.sleep(0.3)
    return first, second


async def _until(predicate, timeout: float = 5.0) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while not predicate():
        assert loop.time() < deadline, "condition not met in time"
        await asyncio.sleep(0.02)


@pytest.fixture
async def buses():
    first, second = await _pair()
    yield first, second
    await first.close()
    await second.close()


async def test_lifecycle_hooks_run_in_order(buses) -> None:
    """on_start, then on_receive per message, then on_stop when stopped."""
    first, second = buses
    journal: list[str] = []
    supervisor = Supervisor(first, KEYS)
    supervisor.start("rec", lambda: Recorder("rec", journal))
    await _until(lambda: journal == ["start"])
    await asyncio.sleep(0.2)
    for seq in range(3):
        second.put(
            KEYS.heartbeat("tool", "x"),
            encode(Heartbeat(actor_id="x", role="tool", time=0, seq=seq)),
        )
    await _until(lambda: len(journal) == 4)
    await supervisor.stop_all()
    assert journal == ["start"] + ["receive heartbeat"] * 3 + ["stop"]
    assert supervisor.actors == {}


async def test_request_reply_between_actors_on_two_sessions(buses) -> None:
    """An actor's request reaches another actor's rpc queryable and the reply comes back."""
    first, second = buses
    sup_a, sup_b = Supervisor(first, KEYS), Supervisor(second, KEYS)
    sup_a.start("a", lambda: Recorder("a", []))
    sup_b.start("b", lambda: Recorder("b", []))
    await _until(lambda: "a" in sup_a.actors and "b" in sup_b.actors)
    await asyncio.sleep(0.3)
    pong = await sup_a.actors["a"].request(KEYS.rpc("b"), Ping(nonce=9), expect=Pong)
    assert pong == Pong(nonce=9, sent_at=0.0, responder="b")
    status = await sup_a.actors["a"].request(KEYS.rpc("b"), StatusQuery(), expect=ActorStatus)
    assert status.actor_id == "b" and status.received >= 1
    with pytest.raises(RequestError) as caught:
        await sup_a.actors["a"].request(KEYS.rpc("b"), Heartbeat(actor_id="a", role="tool", time=0))
    assert caught.value.code == "unsupported"
    await sup_a.stop_all()
    await sup_b.stop_all()


async def _start_requester_and_slow(
    buses, journal: list[str], delay: float
) -> tuple[Supervisor, Supervisor]:
    """Actor "a" on the first bus, "slow" (handles each item for `delay` s) on the second."""
    first, second = buses
    sup_a, sup_b = Supervisor(first, KEYS), Supervisor(second, KEYS)
    sup_a.start("a", lambda: Recorder("a", []))
    sup_b.start("slow", lambda: Recorder("slow", journal, delay=delay))
    await _until(lambda: "a" in sup_a.actors and "slow" in sup_b.actors)
    await asyncio.sleep(0.3)
    return sup_a, sup_b


async def test_request_timeout_and_teardown_fail_pending_requests(buses) -> None:
    """No answer means RequestError(timeout); stopping the requester fails what it waits for."""
    second = buses[1]
    journal: list[str] = []
    sup_a, sup_b = await _start_requester_and_slow(buses, journal, delay=3.0)
    requester = sup_a.actors["a"]
    with pytest.raises(RequestError) as caught:
        await requester.request(KEYS.rpc("nobody"), Ping(nonce=1), timeout=0.3)
    assert caught.value.code == "timeout"
    # the slow actor is busy with a heartbeat for 3 s; our ping waits in its inbox
    second.put(KEYS.heartbeat("tool", "x"), encode(Heartbeat(actor_id="x", role="tool", time=0)))
    await _until(lambda: "receive heartbeat" in journal)
    waiting: asyncio.Future[Any] = asyncio.ensure_future(
        requester.request(KEYS.rpc("slow"), Ping(nonce=2), timeout=10.0)
    )
    await asyncio.sleep(0.3)
    await sup_a.stop("a")
    with pytest.raises(RequestError) as caught:
        await asyncio.wait_for(waiting, 2.0)
    assert caught.value.code == "stopped"
    await sup_b.stop_all(timeout=0.5)


class Retrier(Recorder):
    """Asks a silent key forever in a background loop, retrying on every RequestError."""

    def __init__(self, actor_id: str, journal: list[str]) -> None:
        super().__init__(actor_id, journal)
        self.attempts = 0

    async def on_start(self) -> None:
        await super().on_start()

        async def keep_asking() -> None:
            while True:
                self.attempts += 1
                try:
                    await self.request(KEYS.rpc("slow"), Ping(nonce=self.attempts), timeout=10.0)
                except RequestError:
                    continue

        self.spawn(keep_asking())


async def test_a_retrying_background_request_loop_does_not_block_stopping(buses) -> None:
    """Stopping cancels a spawned loop that retries on RequestError: the stop is prompt."""
    second = buses[1]
    journal: list[str] = []
    sup_a, sup_b = Supervisor(buses[0], KEYS), Supervisor(second, KEYS)
    sup_b.start("slow", lambda: Recorder("slow", journal, delay=5.0))
    sup_a.start("retrier", lambda: Retrier("retrier", []))
    await _until(lambda: "retrier" in sup_a.actors and "slow" in sup_b.actors)
    second.put(KEYS.heartbeat("tool", "x"), encode(Heartbeat(actor_id="x", role="tool", time=0)))
    await _until(lambda: "receive heartbeat" in journal)  # "slow" now answers nothing for 5 s
    retrier = sup_a.actors["retrier"]
    await _until(lambda: retrier.attempts >= 1)
    await asyncio.sleep(0.3)
    before = retrier.attempts  # its current request waits for "slow"
    await asyncio.wait_for(sup_a.stop("retrier", timeout=2.0), 4.0)
    assert not sup_a.running("retrier")
    assert retrier.attempts == before  # the loop ended instead of asking again
    await sup_b.stop_all(timeout=0.5)


async def test_queued_requests_are_answered_stopped_at_teardown(buses) -> None:
    """A request still queued when its target stops gets an ErrorReply("stopped")."""
    second = buses[1]
    journal: list[str] = []
    sup_a, sup_b = await _start_requester_and_slow(buses, journal, delay=1.0)
    second.put(KEYS.heartbeat("tool", "x"), encode(Heartbeat(actor_id="x", role="tool", time=0)))
    await _until(lambda: "receive heartbeat" in journal)
    waiting: asyncio.Future[Any] = asyncio.ensure_future(
        sup_a.actors["a"].request(KEYS.rpc("slow"), Ping(nonce=3), timeout=5.0)
    )
    await asyncio.sleep(0.3)
    await sup_b.stop("slow")
    with pytest.raises(RequestError) as caught:
        await asyncio.wait_for(waiting, 3.0)
    assert caught.value.code == "stopped"
    await sup_a.stop_all()


async def test_supervisor_restarts_within_budget_then_gives_up(buses) -> None:
    """Crashes restart the actor, are reported on the events key, and stop after the budget."""
    first, second = buses
    reported: list[ActorFailure] = []
    second.subscribe(
        KEYS.event("actor_failure"), lambda s: reported.append(decode(s.payload, ActorFailure))
    )
    journal: list[str] = []
    supervisor = Supervisor(first, KEYS, RestartPolicy(max_restarts=2, window=30, backoff=0.05))
    supervisor.start("crashy", lambda: Recorder("crashy", journal, crash_on=7))
    crash = encode(Heartbeat(actor_id="x", role="tool", time=0, seq=7))
    for attempt in range(3):
        await _until(lambda n=attempt: journal.count("start") == n + 1)
        await asyncio.sleep(0.2)
        second.put(KEYS.heartbeat("tool", "x"), crash)
        await _until(lambda n=attempt: journal.count("stop") == n + 1)
    await supervisor.wait("crashy")
    assert not supervisor.running("crashy")
    assert journal.count("start") == 3
    assert journal.count("failure crash on 7") == 3
    await _until(lambda: len(reported) == 3)
    assert [(f.restarts, f.gave_up) for f in reported] == [(1, False), (2, False), (2, True)]
    assert all(f.actor_id == "crashy" and "crash on 7" in f.error for f in reported)


async def test_malformed_payloads_are_rejected_counted_and_logged_once(buses) -> None:
    """Bad payloads never reach on_receive: counted by reason, one log line each."""
    first, second = buses
    journal: list[str] = []
    supervisor = Supervisor(first, KEYS)
    supervisor.start("rec", lambda: Recorder("rec", journal))
    await _until(lambda: "rec" in supervisor.actors)
    await asyncio.sleep(0.3)
    key = KEYS.heartbeat("tool", "x")
    bad = [
        b"\xc1",
        b"",
        encode(Ping(nonce=1)),
        encode(Heartbeat(actor_id="x", role="tool", time=0))[:-2],
    ]
    with capture_logs() as logs:
        for payload in bad:
            second.put_raw(key, payload)
        second.put(key, encode(Heartbeat(actor_id="x", role="tool", time=0)))
        await _until(lambda: "receive heartbeat" in journal)
    actor = supervisor.actors["rec"]
    assert actor.metrics.rejected == {"not_msgpack": 3, "wrong_message": 1}
    rejections = [entry for entry in logs if entry["event"] == "actor.rejected"]
    assert len(rejections) == 4
    assert all(entry["actor_id"] == "rec" and entry["reason"] for entry in rejections)
    assert journal == ["start", "receive heartbeat"]
    await supervisor.stop_all()


async def test_full_inbox_drops_messages_but_never_liveliness(buses) -> None:
    """Past inbox_size, messages are rejected as inbox_full; token changes still arrive."""
    first, second = buses
    journal: list[str] = []
    changes: list[tuple[str, bool]] = []

    class Watcher(Recorder):
        async def on_start(self) -> None:
            await super().on_start()

            async def note(key: str, alive: bool) -> None:
                changes.append((key, alive))

            self.watch_liveliness("test-actor-tokens/**", note)

    supervisor = Supervisor(first, KEYS)
    supervisor.start("busy", lambda: Watcher("busy", journal, delay=0.3, inbox_size=3))
    await _until(lambda: "busy" in supervisor.actors)
    await asyncio.sleep(0.3)
    beat = encode(Heartbeat(actor_id="x", role="tool", time=0))
    for _ in range(20):
        second.put(KEYS.heartbeat("tool", "x"), beat)
    second.declare_token("test-actor-tokens/robot/r9")
    actor = supervisor.actors["busy"]
    await _until(lambda: actor.metrics.rejected["inbox_full"] >= 10)
    await _until(lambda: ("test-actor-tokens/robot/r9", True) in changes, timeout=15)
    accepted = journal.count("receive heartbeat")
    await supervisor.stop_all(timeout=1.0)
    assert accepted + actor.metrics.rejected["inbox_full"] <= 20
