"""Reliable delivery: link windows, restarts, bad tags and acks, rendezvous, link faults.

The courier works on any bus; these run on the in-memory one in virtual time (the retry
and link timings are then exact, whatever the load); test_bus.py and test_actor.py cover
the Zenoh adapter itself."""

from __future__ import annotations

import asyncio
import sqlite3
from typing import Any

import pytest

from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus_types import Bus
from ltlswarm.actors.runtime.memory import MemoryBus
from ltlswarm.actors.runtime.outbox import DeliverySettings
from ltlswarm.actors.runtime.timebase import monotonic, wall_time
from ltlswarm.planners.cloud.base import CloudSettings
from ltlswarm.planners.cloud.core import CloudCore, Tick
from ltlswarm.planners.edge.base import EdgeSettings
from ltlswarm.planners.edge.core import EdgeCore, StaleCheck
from ltlswarm.planners.effects import Liveliness, Publish, Received
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.links import LinkModel, Outage
from ltlswarm.protocols.messages import AdaptationEvent
from ltlswarm.protocols.rendezvous import Contact, RendezvousPlan
from ltlswarm.protocols.roster import EdgeSpec, RobotSpec, Roster
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import Heartbeat, Ping, Position, RobotState

KEYS = KeySpace("outboxtest")
pytestmark = pytest.mark.virtual_time


class Receiver(Actor):
    """Records the nonces of the Pings it handles, in order."""

    def __init__(self, clock: SimClock, delivery: DeliverySettings) -> None:
        super().__init__("rx", keys=KEYS, clock=clock)
        self.delivery = delivery
        self.got: list[int] = []

    async def on_start(self) -> None:
        self.listen(KEYS.event("ping"), Ping)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        self.got.append(envelope.message.nonce)
        return None


class Sender(Actor):
    """Sends Pings reliably to rx when asked."""

    def __init__(self, clock: SimClock, delivery: DeliverySettings) -> None:
        super().__init__("tx", keys=KEYS, clock=clock)
        self.delivery = delivery

    def ping(self, nonce: int) -> None:
        self.send(KEYS.event("ping"), Ping(nonce=nonce, sent_at=0.0), to="rx")


async def _until(check, timeout: float = 15.0) -> None:
    deadline = monotonic() + timeout
    while not check():
        if monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.05)


async def _start(actor: Actor, bus: Bus) -> asyncio.Task[None]:
    task = asyncio.ensure_future(actor.run(bus))
    await asyncio.sleep(0.3)
    return task


async def _stop(*pairs: tuple[Actor, asyncio.Task[None]]) -> None:
    for actor, task in pairs:
        await actor.stop()
        await asyncio.wait_for(task, 10.0)


def _settings(**extra) -> DeliverySettings:
    return DeliverySettings(retry_wall_s=(0.2, 0.4), tick_wall_s=0.05, **extra)


async def test_messages_sent_while_the_link_is_down_arrive_once_in_order(tmp_path) -> None:
    """Pings put during a link window are dropped by the link model, resent, and handled
    exactly once, in order, after the link returns; the counters say so."""
    clock = SimClock(wall_start=wall_time(), speedup=1.0)
    links = LinkModel()
    settings = _settings(links=links)
    async with MemoryBus() as bus:
        rx, tx = Receiver(clock, settings), Sender(clock, settings)
        rx_task, tx_task = await _start(rx, bus), await _start(tx, bus)
        try:
            tx.ping(1)
            await _until(lambda: rx.got == [1])
            now = clock.now(wall_time())
            links.add(Outage(frozenset({"tx"}), frozenset({"rx"}), now, now + 1.5))
            for nonce in (2, 3, 4):
                tx.ping(nonce)
            await asyncio.sleep(0.5)
            assert rx.got == [1]  # nothing passes while down
            await _until(lambda: rx.got == [1, 2, 3, 4])
            await _until(lambda: tx.courier.detail()["delivery.pending"] == "0")
            await asyncio.sleep(0.5)
            assert rx.got == [1, 2, 3, 4]
            sent, got = tx.courier.detail(), rx.courier.detail()
            assert int(sent["delivery.resent"]) >= 1 and int(got["delivery.dropped_by_link"]) >= 3
            assert float(got["delivery.max_latency_s"]) >= 1.0
        finally:
            await _stop((tx, tx_task), (rx, rx_task))


async def test_a_restarted_sender_resends_its_pending_outbox(tmp_path) -> None:
    """Pings to an absent receiver wait in tx's SQLite outbox; a new tx on the same store
    resends them at start and the receiver gets each once."""
    clock = SimClock(wall_start=wall_time(), speedup=1.0)
    settings = _settings(store_dir=tmp_path)
    async with MemoryBus() as bus:
        tx = Sender(clock, settings)
        tx_task = await _start(tx, bus)
        for nonce in (7, 8, 9):
            tx.ping(nonce)
        await asyncio.sleep(0.3)
        await _stop((tx, tx_task))
        with sqlite3.connect(tmp_path / "tx.sqlite") as db:
            assert [r[0] for r in db.execute("SELECT seq FROM pending ORDER BY seq")] == [1, 2, 3]
        rx = Receiver(clock, settings)
        rx_task = await _start(rx, bus)
        again = Sender(clock, settings)
        again_task = await _start(again, bus)
        try:
            await _until(lambda: rx.got == [7, 8, 9])
            await _until(lambda: again.courier.detail()["delivery.pending"] == "0")
            again.ping(10)
            await _until(lambda: rx.got == [7, 8, 9, 10])
            assert again.courier.detail()["delivery.restored"] == "3"
        finally:
            await _stop((again, again_task), (rx, rx_task))
        with sqlite3.connect(tmp_path / "tx.sqlite") as db:
            assert db.execute("SELECT COUNT(*) FROM pending").fetchone()[0] == 0


async def test_a_bad_delivery_tag_is_rejected_and_the_actor_carries_on(tmp_path) -> None:
    """A sample whose attachment is not a DeliveryTag is rejected (counted), not handled."""
    clock = SimClock(wall_start=wall_time(), speedup=1.0)
    settings = _settings()
    async with MemoryBus() as bus:
        rx, tx = Receiver(clock, settings), Sender(clock, settings)
        rx_task, tx_task = await _start(rx, bus), await _start(tx, bus)
        try:
            from ltlswarm.protocols.codec import encode

            bus.put(KEYS.event("ping"), encode(Ping(nonce=99, sent_at=0.0)), attachment=b"\xc1")
            tx.ping(5)
            await _until(lambda: rx.got == [5])
            assert rx.metrics.rejected["not_msgpack"] == 1
        finally:
            await _stop((tx, tx_task), (rx, rx_task))


async def test_garbage_and_foreign_acks_change_nothing(tmp_path) -> None:
    """Undecodable bytes on ack/tx are rejected (counted); an ack of another epoch or for
    someone else settles nothing; the real ack still does."""
    from ltlswarm.protocols.codec import encode
    from ltlswarm.protocols.delivery import DeliveryAck

    clock = SimClock(wall_start=wall_time(), speedup=1.0)
    settings = _settings()
    async with MemoryBus() as bus:
        tx = Sender(clock, settings)
        tx_task = await _start(tx, bus)
        try:
            tx.ping(1)  # nobody is there to acknowledge it
            bus.put(KEYS.ack("tx"), b"\xc1 junk")
            for epoch, to in (("other", "tx"), (tx.courier.outbox.epoch, "someone")):
                ack = DeliveryAck(sender="rx", to=to, epoch=epoch, upto=5, time=0.0)
                bus.put(KEYS.ack("tx"), encode(ack))
            await _until(lambda: tx.metrics.rejected["not_msgpack"] == 1)
            await asyncio.sleep(0.3)
            assert tx.courier.detail()["delivery.pending"] == "1"
            good = DeliveryAck(
                sender="rx", to="tx", epoch=tx.courier.outbox.epoch, upto=1, time=0.0
            )
            bus.put(KEYS.ack("tx"), encode(good))
            await _until(lambda: tx.courier.detail()["delivery.pending"] == "0")
        finally:
            await _stop((tx, tx_task))


ROSTER = Roster(
    deployment="outboxtest", cloud_id="cloud", edges=(EdgeSpec(edge_id="edge_g1", group="g1"),),
    robots=(RobotSpec(robot_id="r1", robot_type="ugv", group="g1", position=(0.0, 0.0, 0.0),
                      speed=5.0),),
    state_hz=4.0, status_hz=1.0)


def _events(effects: list[Any]) -> list[tuple[str, str]]:
    """(kind, subject) of the AdaptationEvents among `effects`."""
    return [(e.message.kind, e.message.subject) for e in effects
            if isinstance(e, Publish) and isinstance(e.message, AdaptationEvent)]


def _edge_core(contact_grace_s: float = 60.0) -> EdgeCore:
    from helpers.world_helpers import domain

    settings = EdgeSettings(domain=domain(), generator=None, robot_types={"r1": "ugv"},
                            stale_after_s=5.0, contact_grace_s=contact_grace_s)
    return EdgeCore("edge_g1", "g1", ROSTER, settings, incarnation="t",
                    contacts=RendezvousPlan())


def _healthy_member(edge: EdgeCore) -> None:
    """r1's token is present and one state sample arrived at t = 0."""
    edge.handle(Liveliness(KEYS.alive("robot", "r1"), True), 0.0)
    state = RobotState(robot_id="r1", group_id="g1", robot_type="ugv",
                       position=Position(x=0.0, y=0.0), time=0.0)
    edge.handle(Received(KEYS.robot_state("r1"), state), 0.0)
    assert "r1" in edge.members.healthy


def test_a_silent_member_is_unreachable_until_its_rendezvous_then_failed() -> None:
    """Token present, samples stopped: the edge plans a return-to-base contact and raises
    no robot_failure until that contact plus the grace has passed; then it does."""
    edge = _edge_core(contact_grace_s=0.0)
    _healthy_member(edge)
    assert _events(edge.handle(StaleCheck(), 60.0)) == []  # samples stopped a while ago
    contact = edge.planned_contacts["r1"]
    assert "r1" in edge.members.healthy
    assert contact.place == (0.0, 0.0) and contact in edge.contacts.contacts
    effects = edge.handle(StaleCheck(), contact.time + 1.0)
    assert _events(effects) == [("robot_failure", "r1")] and "r1" not in edge.members.healthy


def test_a_vanished_token_is_a_failure_at_once_even_while_unreachable() -> None:
    """Liveliness lost (the process died) is a robot_failure at once, rendezvous or not."""
    edge = _edge_core()
    _healthy_member(edge)
    assert _events(edge.handle(StaleCheck(), 60.0)) == []
    effects = edge.handle(Liveliness(KEYS.alive("robot", "r1"), False), 61.0)
    assert _events(effects) == [("robot_failure", "r1")] and "r1" not in edge.planned_contacts


async def test_link_dropped_during_dispatch_the_subtask_still_runs_once(
    tmp_path, monkeypatch
) -> None:
    """g1's edge <-> robots link goes down as the first dispatch is sent, for 60 simulated s:
    dispatches wait and go when it returns, each robot works its subtask once, Progress
    reaches the edge, the task completes, and no robot is taken for failed."""
    from ltlswarm.actors.deploy.builder import MissionSetup
    from ltlswarm.planners.edge import assignment

    from helpers.mission_helpers import (
        AnsweringOperator,
        ScriptedCloud,
        feature,
        run_mission,
        small_scenario,
    )

    features = feature("f003", "trapped_person", 120, 180)
    setup = MissionSetup.load(small_scenario(tmp_path, features), speedup=20.0)
    cloud = ScriptedCloud(setup)
    operator = AnsweringOperator(setup)
    window: dict[str, float] = {}
    robots: dict[str, Any] = {}
    links: list[LinkModel] = []
    members = frozenset(r.robot_id for r in setup.roster.robots)
    original = assignment.send_dispatch

    def send_under_outage(edge: Any, decision: Any) -> None:
        if "start" not in window and links:  # the first dispatch goes out into a dead link
            now = edge.now
            window.update(start=now, end=now + 60.0)
            links[0].add(Outage(frozenset({"edge_g1"}), members, now, now + 60.0))
        original(edge, decision)

    monkeypatch.setattr(assignment, "send_dispatch", send_under_outage)

    def until(run) -> bool:
        links[:] = [run.links]
        for spec in setup.roster.robots:
            if (actor := run.actor(spec.robot_id)) is not None:
                robots[spec.robot_id] = actor
        return cloud.states().get("f003") == "completed"

    run = await run_mission(setup, {"cloud": lambda: cloud, "operator": lambda: operator},
                            until, run_dir=tmp_path / "run", limit_s=60.0)
    assert "start" in window, "nothing was dispatched"
    assert cloud.states().get("f003") == "completed", [(s.state, s.detail) for s in cloud.statuses]
    running = [s.time for s in cloud.statuses if s.task_id == "f003" and s.state == "running"]
    assert running and running[0] >= window["start"]  # dispatched while the link was down
    applied = [a for a in setup.world.applications() if a.feature_id == "f003"]
    done = [(rid, sid) for rid, robot in robots.items() for sid in robot.completed]
    assert done and len(done) == len(set(done)), done  # no robot ran a subtask twice
    # one world action per executed subtask, no duplicate (a refused action may be retried)
    worked = [a for a in applied if a.ok or a.pending or "has no effect on" in a.cause]
    assert len(worked) == len(done), [(a.skill, a.robots, a.ok, a.cause) for a in applied]
    assert not run.supervisor.failures
    assert run.links.dropped > 0
    failures = [e for e in cloud.events if e.kind == "robot_failure"]
    assert not failures, failures
    completed = [s for s in cloud.statuses if s.task_id == "f003" and s.state == "completed"]
    assert len(completed) == 1 and completed[0].time >= window["end"] - 1.0


def test_a_silent_edge_is_unreachable_until_its_planned_contact_is_missed() -> None:
    """The cloud keeps an edge whose heartbeat stopped (token present) alive while a planned
    contact is ahead; past the contact's end plus the grace it is lost (edge_failure)."""
    from helpers.world_helpers import domain

    contacts = RendezvousPlan()
    contacts.add(Contact(40.0, frozenset({"cloud", "edge_g1"}), duration=10.0))
    cloud = CloudCore(ROSTER, CloudSettings(domain=domain(), heartbeat_stale_s=3.0,
                                            contact_grace_s=30.0),
                      incarnation="t", contacts=contacts)
    cloud.handle(Liveliness(KEYS.alive("edge", "edge_g1"), True), 0.0)
    beat = Heartbeat(actor_id="edge_g1", role="edge", time=0.0, seq=1)
    cloud.handle(Received(KEYS.heartbeat("edge", "edge_g1"), beat), 0.0)
    assert "edge_g1" in cloud.members.healthy
    assert _events(cloud.handle(Tick(), 10.0)) == []  # silent: the contact at 40 s is ahead
    assert cloud.expected_by["edge_g1"] == 40.0 + 10.0 + 30.0
    assert _events(cloud.handle(Tick(), 60.0)) == []
    assert "edge_g1" in cloud.members.healthy
    assert _events(cloud.handle(Tick(), 81.0)) == [("edge_failure", "edge_g1")]
    assert "edge_g1" not in cloud.members.healthy


def test_link_down_faults_are_parsed_and_bad_ones_named() -> None:
    """A link_down entry becomes an Outage (sides, base ranges, contact windows); an unknown
    group, peer or field, or an empty window, is refused naming it."""
    from ltlswarm.actors.deploy.faults import link_outage

    config = ROSTER
    robots = link_outage(
        {"group": "g1", "from_s": 10, "to_s": 50, "base_range_m": 30}, config, "link_down[0]"
    )
    assert robots.side_a == {"edge_g1"} and robots.side_b == {"r1"}
    assert robots.bases == {"r1": (0.0, 0.0)} and robots.base_range_m == 30.0
    cloud = link_outage(
        {
            "group": "g1",
            "peer": "cloud",
            "from_s": 0,
            "to_s": 100,
            "contact_every_s": 30,
            "contact_s": 5,
        },
        config,
        "link_down[1]",
    )
    assert cloud.side_a == {"cloud"} and cloud.windows == ((30.0, 35.0), (60.0, 65.0), (90.0, 95.0))
    bad = [
        ({"group": "g7", "from_s": 0, "to_s": 1}, "group"),
        ({"group": "g1", "peer": "moon", "from_s": 0, "to_s": 1}, "peer"),
        ({"group": "g1", "from_s": 5, "to_s": 1}, "after from_s"),
        ({"group": "g1", "from_s": 0, "to_s": 9, "colour": "red"}, "unknown fields"),
        (
            {"group": "g1", "from_s": 0, "to_s": 9, "contact_every_s": 2, "contact_s": 3},
            "contact_s",
        ),
    ]
    for spec, words in bad:
        with pytest.raises(ValueError, match=words):
            link_outage(spec, config, "link_down[9]")


def test_delivery_totals_sum_counters_and_take_the_longest_latency() -> None:
    """The recorder sums each actor's delivery.* counters, keeps the max latency, lists the
    actors that resent or hold something, and ignores unparsable values."""
    from ltlswarm.actors.recorder.actor import delivery_totals
    from ltlswarm.protocols.telemetry import ActorStatus

    def status(actor: str, **detail: str) -> ActorStatus:
        return ActorStatus(
            actor_id=actor,
            role="robot",
            time=0.0,
            received=0,
            sent=0,
            detail={f"delivery.{k}": v for k, v in detail.items()} | {"mode": "idle"},
        )

    totals = delivery_totals(
        [
            status("a", queued="3", resent="2", max_latency_s="4.5", oldest_pending_s=""),
            status("b", queued="5", resent="0", max_latency_s="9.25", pending="1"),
            status("c", queued="1", resent="x"),
        ]
    )
    assert totals["queued"] == 9 and totals["resent"] == 2 and totals["pending"] == 1
    assert totals["max_latency_s"] == 9.25
    assert sorted(totals["by_actor"]) == ["a", "b"]
