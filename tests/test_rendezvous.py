"""Delivery protocol (protocols.rendezvous): exactly-once, in-order under any loss pattern."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltlswarm.protocols.links import LinkModel, Outage
from ltlswarm.protocols.rendezvous import (
    Contact,
    DeliveryTag,
    Inbox,
    Outbox,
    Pending,
    RendezvousPlan,
    RetryPolicy,
    return_to_base_contact,
)
from ltlswarm.protocols.schema import MessageError

POLICY = RetryPolicy(first_s=1.0, factor=2.0, max_s=4.0, suspect_after=3)


class Net:
    """An adversarial network between one outbox and one inbox (the test's oracle world)."""

    def __init__(self, policy: RetryPolicy = POLICY, plan: RendezvousPlan | None = None) -> None:
        self.out = Outbox("a", "e1", policy, plan)
        self.inbox = Inbox("b")
        self.now = 0.0
        self.flight: list[tuple[DeliveryTag, bytes]] = []  # data messages on the wire
        self.acks: list[int] = []  # cumulative acks on the wire
        self.handled: list[bytes] = []
        self.sent = 0

    def offer(self) -> None:
        self.sent += 1
        self.out.offer("b", "k", str(self.sent).encode(), self.now)

    def transmit(self) -> None:
        for entry in self.out.due(self.now):
            self.flight.append((self.out.tag(entry), entry.payload))

    def deliver(self, index: int, keep: bool = False) -> None:
        tag, payload = self.flight[index] if keep else self.flight.pop(index)
        released, upto = self.inbox.accept(tag, payload, self.now)
        self.handled += released
        self.acks.append(upto)

    def deliver_ack(self, index: int) -> None:
        self.out.ack("b", "e1", self.acks.pop(index), self.now)

    def heal(self, rounds: int = 200) -> None:
        """The link is up for good: run until everything is acknowledged."""
        for _ in range(rounds):
            if not self.out.pending("b"):
                break
            self.now += POLICY.max_s
            self.transmit()
            while self.flight:
                self.deliver(0)
            while self.acks:
                self.deliver_ack(0)

    def expected(self) -> list[bytes]:
        return [str(i).encode() for i in range(1, self.sent + 1)]


OPS = st.lists(
    st.one_of(
        st.tuples(st.just("offer"), st.just(0)),
        st.tuples(st.just("advance"), st.integers(0, 6)),
        st.tuples(st.just("transmit"), st.just(0)),
        st.tuples(
            st.sampled_from(["deliver", "drop", "dup", "ack", "ack_drop"]), st.integers(0, 50)
        ),
    ),
    max_size=80,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(OPS)
def test_any_loss_duplicate_reorder_pattern_delivers_each_message_once_in_order(ops) -> None:
    """Under drops, duplicates and reordering of data and acks, then a healed link, the
    handler sees every offered message exactly once, in offer order."""
    net = Net()
    for op, arg in ops:
        if op == "offer":
            net.offer()
        elif op == "advance":
            net.now += arg * 0.5
        elif op == "transmit":
            net.transmit()
        elif op in ("deliver", "drop", "dup") and net.flight:
            index = arg % len(net.flight)
            if op == "drop":
                net.flight.pop(index)
            else:
                net.deliver(index, keep=op == "dup")
        elif op in ("ack", "ack_drop") and net.acks:
            index = arg % len(net.acks)
            if op == "ack":
                net.deliver_ack(index)
            else:
                net.acks.pop(index)
        assert net.handled == net.expected()[: len(net.handled)]  # never out of order
    net.heal()
    assert net.handled == net.expected()
    assert not net.out.pending()


@settings(max_examples=100, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=30), st.integers(0, 5))
def test_a_receiver_restart_loses_nothing_unacknowledged(drops, restart_after) -> None:
    """A receiver that restarts (fresh inbox) starts at the sender's base: what was not yet
    acknowledged is delivered to the new incarnation, nothing twice within one."""
    net = Net()
    for index, drop in enumerate(drops):
        net.offer()
        net.transmit()
        if not drop:
            net.deliver(len(net.flight) - 1)
        if index == restart_after:
            before = list(net.handled)
            net.inbox = Inbox("b")
            net.handled = []
            net.acks.clear()
            net.flight.clear()
    net.heal()
    full = net.expected()
    assert net.handled == full[len(full) - len(net.handled) :]  # a suffix, in order
    assert len(set(net.handled)) == len(net.handled)
    if restart_after < len(drops):
        assert set(before) | set(net.handled) >= set(full)  # nothing lost across the restart
    assert not net.out.pending()


def test_backoff_is_bounded_and_link_is_suspected_after_unanswered_attempts() -> None:
    """Resends wait first_s, 2x, ... up to max_s; after suspect_after tries only a probe goes."""
    net = Net()
    for _ in range(3):
        net.offer()
    times: list[float] = []
    for step in range(80):
        net.now = step * 0.25
        was_down = net.out.link_down("b")
        for entry in net.out.due(net.now):
            if entry.seq == 1:
                times.append(net.now)
            else:
                assert not was_down  # once down, only the oldest goes (a probe)
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert gaps[:3] == [1.0, 2.0, 4.0] and all(g == 4.0 for g in gaps[3:])
    assert net.out.link_down("b")
    net.offer()  # offered while down: sent once, then waits
    assert [e.seq for e in net.out.due(net.now + 0.01)] == [4]  # once, then it waits
    assert [e.seq for e in net.out.due(net.now + 0.02)] == []
    net.out.ack("b", "e1", 0, net.now)  # an answer (even acknowledging nothing) = link up
    assert not net.out.link_down("b")
    assert [e.seq for e in net.out.due(net.now)] == [1, 2, 3, 4]


def test_outage_then_return_delivers_within_the_bound() -> None:
    """Link down over [5, 40): every message offered then is delivered by 40 + max_s (+ one
    tick): the latency bound of the module docstring."""
    links = LinkModel([Outage(frozenset({"a"}), frozenset({"b"}), 5.0, 40.0)])
    net = Net()
    offered: dict[bytes, float] = {}
    delivered: dict[bytes, float] = {}
    tick = 0.25
    for step in range(400):
        net.now = step * tick
        if step % 8 == 0 and net.now < 45:
            net.offer()
            offered[str(net.sent).encode()] = net.now
        net.transmit()
        up = links.up("a", "b", net.now)
        while net.flight:
            if up:
                before = len(net.handled)
                net.deliver(0)
                for payload in net.handled[before:]:
                    delivered[payload] = net.now
            else:
                net.flight.pop(0)
        while net.acks:
            net.deliver_ack(0) if up else net.acks.pop(0)
    assert net.handled == net.expected()
    for payload, at in offered.items():
        # offered while the link is down, or before the sender has noticed its return
        late = 5.0 <= at < 40.0 + POLICY.max_s
        bound = 40.0 + POLICY.max_s + tick if late else at + tick
        assert delivered[payload] <= bound, (payload, at, delivered[payload])


def test_planned_contact_carries_messages_when_the_link_never_returns() -> None:
    """The link is down for good except during a planned contact: the messages go then."""
    plan = RendezvousPlan([Contact(30.0, frozenset({"a", "b"}), duration=2.0)])
    links = LinkModel(
        [Outage(frozenset({"a"}), frozenset({"b"}), 0.0, 1e9, windows=((30.0, 32.0),))]
    )
    net = Net(plan=plan)
    for step in range(200):
        net.now = step * 0.25
        if step in (4, 40, 80):
            net.offer()
        net.transmit()
        up = links.up("a", "b", net.now)
        while net.flight:
            net.deliver(0) if up else net.flight.pop(0)
        while net.acks:
            net.deliver_ack(0) if up else net.acks.pop(0)
    assert net.handled == net.expected()
    assert plan.latency_bound("a", "b", 1.0) == 29.0
    assert math.isinf(plan.latency_bound("a", "b", 40.0))


def test_a_new_sender_epoch_restarts_the_channel() -> None:
    """A sender that lost its store (new epoch, seq from 1) is not taken for a duplicate."""
    inbox = Inbox("b")
    old = DeliveryTag(sender="a", to="b", epoch="e1", seq=1, base=1, sent_at=0.0)
    assert inbox.accept(old, "x", 0.0) == (["x"], 1)
    new = DeliveryTag(sender="a", to="b", epoch="e2", seq=1, base=1, sent_at=0.0)
    assert inbox.accept(new, "y", 1.0) == (["y"], 1)
    assert inbox.accept(new, "y", 1.0) == ([], 1) and inbox.stats.duplicates == 1


def test_overheard_copies_are_deduplicated_and_addressing_is_checked() -> None:
    """Someone else's message is delivered once per copy id; an inbox refuses others' mail
    in accept()."""
    inbox = Inbox("c")
    tag = DeliveryTag(sender="a", to="b", epoch="e1", seq=3, base=1, sent_at=0.0)
    assert inbox.overheard(tag) and not inbox.overheard(tag)
    other = DeliveryTag(sender="a", to="d", epoch="e1", seq=3, base=1, sent_at=0.0)
    assert inbox.overheard(other)  # same seq on another channel is another message
    with pytest.raises(ValueError, match="addressed to b"):
        inbox.accept(tag, "x", 0.0)


def test_bad_tags_and_plans_are_rejected_with_the_field_named() -> None:
    """base above seq, seq 0 and empty periods are refused with a clear error."""
    with pytest.raises(MessageError, match="base"):
        DeliveryTag(sender="a", to="b", epoch="e", seq=2, base=3, sent_at=0.0)
    with pytest.raises(MessageError, match="base"):
        DeliveryTag(sender="a", to="b", epoch="e", seq=0, base=0, sent_at=0.0)
    with pytest.raises(ValueError, match="period"):
        RendezvousPlan.periodic({"a"}, 0.0, 0.0, 10.0)
    with pytest.raises(ValueError, match="retry policy"):
        RetryPolicy(first_s=5.0, max_s=1.0)
    with pytest.raises(ValueError, match="start < end"):
        Outage(frozenset({"a"}), frozenset({"b"}), 10.0, 5.0)


def test_periodic_plan_and_return_to_base_contact() -> None:
    """Periodic contacts every period; a robot 300 m out at 5 m/s, busy 20 s, is expected
    back at its base 20 + 60 + slack seconds later."""
    plan = RendezvousPlan.periodic({"cloud", "edge_g1"}, 100.0, 60.0, 300.0, duration=5.0)
    assert [c.time for c in plan.contacts] == [100.0, 160.0, 220.0, 280.0]
    assert plan.next_contact("edge_g1", "cloud", 101.0).time == 100.0  # still open
    assert plan.next_contact("edge_g1", "cloud", 106.0).time == 160.0
    assert plan.in_contact("cloud", "edge_g1", 163.0) and not plan.in_contact("cloud", "x", 163.0)
    contact = return_to_base_contact(
        "r1", "edge_g1", 50.0, (300.0, 0.0), (0.0, 0.0), 5.0, 20.0, 10.0
    )
    assert contact.time == pytest.approx(50.0 + 20.0 + 60.0 + 10.0)
    assert contact.place == (0.0, 0.0) and contact.participants == {"r1", "edge_g1"}


def test_link_model_base_range_and_windows() -> None:
    """An outage blocks both directions in its window, except near the robot's base or in a
    planned window; other pairs are unaffected."""
    outage = Outage(
        frozenset({"edge"}),
        frozenset({"r1", "r2"}),
        10.0,
        50.0,
        bases={"r1": (0.0, 0.0), "r2": (0.0, 0.0)},
        base_range_m=40.0,
        windows=((20.0, 25.0),),
    )
    model = LinkModel([outage])
    where = {"r1": (100.0, 0.0), "r2": (30.0, 0.0)}
    assert model.up("edge", "r1", 5.0, where.get)
    assert not model.up("edge", "r1", 10.0, where.get) and not model.up(
        "r1", "edge", 49.9, where.get
    )
    assert model.up("edge", "r2", 30.0, where.get)  # within the base range
    assert model.up("edge", "r1", 22.0, where.get)  # planned window
    assert model.up("edge", "r1", 50.0, where.get) and model.up("r1", "r2", 30.0, where.get)
    assert not model.passes("edge", "r1", 30.0, where.get) and model.dropped == 1


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.sampled_from(["offer", "transmit", "deliver", "drop", "ack", "ack_drop", "restart"]),
        max_size=60,
    ),
    st.lists(st.integers(0, 40), max_size=3),
)
def test_sender_restarts_from_its_store_and_planned_contacts_keep_exactly_once(ops, contacts):
    """A sender that restarts from what it persisted (pending entries + next seq, same
    epoch), with planned contacts in between, still delivers every message once, in order."""
    plan = RendezvousPlan(Contact(float(t), frozenset({"a", "b"}), duration=1.0) for t in contacts)
    net = Net(plan=plan)
    for op in ops:
        net.now += 0.5
        if op == "offer":
            net.offer()
        elif op == "transmit":
            net.transmit()
        elif op in ("deliver", "drop") and net.flight:
            net.deliver(0) if op == "deliver" else net.flight.pop(0)
        elif op in ("ack", "ack_drop") and net.acks:
            net.deliver_ack(0) if op == "ack" else net.acks.pop(0)
        elif op == "restart":
            stored = [
                Pending(e.peer, e.seq, e.key, e.payload, e.created_at) for e in net.out.pending()
            ]
            seqs = net.out.next_seq()
            net.out = Outbox("a", "e1", POLICY, plan)
            net.out.restore(stored, seqs)
        assert net.handled == net.expected()[: len(net.handled)]
    net.heal()
    assert net.handled == net.expected()
