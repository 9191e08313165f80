"""Acknowledged delivery over links that drop: `Outbox`, `Inbox` and the `RendezvousPlan`.

Pure state machines (no I/O, no clock: every call takes the time `now`, in one clock the
caller keeps — the running system uses simulated seconds). The actors' transport
(`ltlswarm.actors.runtime.outbox`) persists the outbox and moves the bytes.

Protocol, per channel (sender -> peer):
- the sender numbers each message `seq = 1, 2, ...` and keeps it pending until the peer
  acknowledges it. The message goes out with a `DeliveryTag` (sender, to, epoch, seq, base =
  the lowest seq the sender still holds, sent_at = first offer time);
- the peer's `Inbox` releases messages to the handler exactly once and IN ORDER: a message
  ahead of a gap is held until the gap is filled; duplicates are dropped. After every
  tagged message it acknowledges cumulatively (`DeliveryAck.upto` = every seq <= upto is
  delivered). A receiver with no state for a channel (first contact, or it restarted)
  starts at the tag's `base`: what is below it was acknowledged before. A new `epoch`
  (the sender lost its store) starts the channel afresh;
- the `Outbox` resends an unacknowledged message with a bounded exponential back-off
  (`RetryPolicy`). After `suspect_after` unanswered attempts it takes the link as DOWN: then
  only the oldest pending message is resent, as a probe, every `max_s`; a new message goes
  out once when offered (overhearing readers see it at once), then waits with the rest. An
  acknowledgement brings the link UP and makes everything pending due at once; so does a
  planned contact of the `RendezvousPlan` with that peer (both ends know the plan).
- Latency bound: a message offered at t reaches its peer by the first of (the link's return
  + max_s + one round trip) and (the next planned contact with the peer).

Other receivers that overhear a tagged message (e.g. other edges reading an edge's
TaskStatus to the cloud) dedupe it (`Inbox.overheard`) and never acknowledge it.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.protocols.delivery import DeliveryAck, DeliveryTag

__all__ = [
    "Contact",
    "DeliveryAck",
    "DeliveryTag",
    "Inbox",
    "Outbox",
    "Pending",
    "RendezvousPlan",
    "RetryPolicy",
    "return_to_base_contact",
]


@dataclass(frozen=True)
class RetryPolicy:
    """Resend timing (in the caller's clock): first after `first_s`, then x`factor`, cap."""

    first_s: float = 10.0
    factor: float = 2.0
    max_s: float = 20.0
    suspect_after: int = 3  # unanswered attempts before the link is taken as down

    def __post_init__(self) -> None:
        if not (0 < self.first_s <= self.max_s) or self.factor < 1.0 or self.suspect_after < 1:
            raise ValueError(f"bad retry policy {self}: need 0 < first_s <= max_s, factor >= 1")

    def delay(self, attempts: int) -> float:
        """Wait after the `attempts`-th transmission."""
        return min(self.max_s, self.first_s * self.factor ** max(0, attempts - 1))


@dataclass(frozen=True)
class Contact:
    """A planned rendezvous: the participants can talk at `place` during [time, time+duration]."""

    time: float
    participants: frozenset[str]
    place: tuple[float, float] | None = None  # where (None: wherever they are, e.g. backhaul)
    duration: float = 0.0
    note: str = ""

    def covers(self, a: str, b: str, now: float) -> bool:
        """True when both take part and `now` is inside the window."""
        return {a, b} <= self.participants and self.time <= now <= self.time + self.duration


class RendezvousPlan:
    """Planned contacts, known to every participant in advance (shared configuration)."""

    def __init__(self, contacts: Iterable[Contact] = ()) -> None:
        self.contacts: list[Contact] = sorted(contacts, key=lambda c: c.time)

    def add(self, contact: Contact) -> None:
        """Plan one more contact."""
        self.contacts.append(contact)
        self.contacts.sort(key=lambda c: c.time)

    def next_contact(self, a: str, b: str, now: float) -> Contact | None:
        """The first contact of `a` with `b` still open at or after `now`, if any."""
        for contact in self.contacts:
            if {a, b} <= contact.participants and contact.time + contact.duration >= now:
                return contact
        return None

    def in_contact(self, a: str, b: str, now: float) -> bool:
        """True during a planned contact of `a` and `b`."""
        return self.contact_at(a, b, now) is not None

    def contact_at(self, a: str, b: str, now: float) -> Contact | None:
        """The planned contact of `a` and `b` going on at `now` (the latest begun), if any."""
        found = None
        for contact in self.contacts:
            if contact.time > now:
                break
            if contact.covers(a, b, now):
                found = contact
        return found

    def latency_bound(self, a: str, b: str, sent_at: float) -> float:
        """Longest wait, from `sent_at`, for a message if the link stays down: until the
        next contact (infinite with none planned)."""
        contact = self.next_contact(a, b, sent_at)
        return math.inf if contact is None else max(0.0, contact.time - sent_at)

    @classmethod
    def periodic(
        cls,
        participants: Iterable[str],
        start: float,
        period: float,
        until: float,
        duration: float = 0.0,
        place: tuple[float, float] | None = None,
    ) -> RendezvousPlan:
        """Contacts every `period` from `start` to `until` (e.g. a backhaul window)."""
        if period <= 0:
            raise ValueError(f"rendezvous period must be > 0, got {period}")
        who = frozenset(participants)
        count = math.floor((until - start) / period) + 1 if until >= start else 0
        return cls(Contact(start + k * period, who, place, duration) for k in range(count))


def return_to_base_contact(
    robot: str,
    edge: str,
    now: float,
    position: tuple[float, float],
    base: tuple[float, float],
    speed_mps: float,
    busy_s: float = 0.0,
    slack_s: float = 30.0,
    window_s: float = 60.0,
) -> Contact:
    """The contact an edge expects from a member it cannot hear: the robot finishes what it
    is doing (`busy_s`), flies/drives back to its base and is there by the returned time;
    the contact stays open `window_s` (past it, the member counts as failed)."""
    travel = math.dist(position, base) / max(speed_mps, 0.1)
    return Contact(
        now + max(0.0, busy_s) + travel + slack_s,
        frozenset({robot, edge}),
        base,
        duration=window_s,
        note=f"{robot} returns to its base",
    )


@dataclass
class Pending:
    """One message waiting for its acknowledgement."""

    peer: str
    seq: int
    key: str
    payload: bytes
    created_at: float
    attempts: int = 0  # transmissions so far
    next_at: float = 0.0  # when it is due again


@dataclass
class _Channel:
    next_seq: int = 1
    pending: OrderedDict[int, Pending] = field(default_factory=OrderedDict)
    down: bool = False
    last_ack: float = -math.inf
    contact: Contact | None = None  # the planned contact last used to flush


@dataclass
class OutboxStats:
    """Counters of one outbox."""

    queued: int = 0  # messages offered
    resent: int = 0  # transmissions beyond the first
    acked: int = 0  # messages acknowledged
    held_while_down: int = 0  # offers made while the link was taken as down
    max_latency: float = 0.0  # longest offer -> acknowledgement seen


class Outbox:
    """The sending side of every channel of one actor (see the module docstring)."""

    def __init__(
        self,
        sender: str,
        epoch: str,
        policy: RetryPolicy | None = None,
        plan: RendezvousPlan | None = None,
    ) -> None:
        self.sender, self.epoch = sender, epoch
        self.policy = policy or RetryPolicy()
        self.plan = plan or RendezvousPlan()
        self.channels: dict[str, _Channel] = {}
        self.stats = OutboxStats()

    def _channel(self, peer: str) -> _Channel:
        return self.channels.setdefault(peer, _Channel())

    def offer(self, peer: str, key: str, payload: bytes, now: float) -> Pending:
        """Queue one message for `peer`; it is due at once (unless the link is down)."""
        channel = self._channel(peer)
        entry = Pending(peer, channel.next_seq, key, payload, now, next_at=now)
        channel.next_seq += 1
        channel.pending[entry.seq] = entry
        self.stats.queued += 1
        if channel.down:  # it goes out once now, then waits for the link or a contact
            self.stats.held_while_down += 1
        return entry

    def restore(self, entries: Iterable[Pending], next_seq: dict[str, int]) -> None:
        """Reload what a previous incarnation left unacknowledged (all due at once)."""
        for peer, seq in next_seq.items():
            channel = self._channel(peer)
            channel.next_seq = max(channel.next_seq, seq)
        for entry in sorted(entries, key=lambda e: (e.peer, e.seq)):
            channel = self._channel(entry.peer)
            channel.pending[entry.seq] = entry
            channel.next_seq = max(channel.next_seq, entry.seq + 1)

    def due(self, now: float) -> list[Pending]:
        """The transmissions to make now; each returned entry counts as sent now."""
        out: list[Pending] = []
        for peer, channel in self.channels.items():
            if not channel.pending:
                continue
            contact = self.plan.contact_at(self.sender, peer, now)
            if contact is not None and contact is not channel.contact:
                channel.contact = contact  # a planned contact begins: everything goes once
                for entry in channel.pending.values():
                    entry.next_at = now
            if channel.down and contact is None:
                probe, *rest = channel.pending.values()
                if probe.next_at == math.inf:
                    probe.next_at = now
                candidates = [probe, *(e for e in rest if e.attempts == 0)]
            else:
                candidates = list(channel.pending.values())
                for entry in candidates:
                    if entry.next_at == math.inf:
                        entry.next_at = now
            for entry in candidates:
                if entry.next_at <= now:
                    self._sent(entry, now)
                    out.append(entry)
                    if channel.down and contact is None and entry is not candidates[0]:
                        entry.next_at = math.inf  # sent once; waits for the link or a contact
            oldest = next(iter(channel.pending.values()))
            if oldest.attempts >= self.policy.suspect_after and not channel.down:
                channel.down = True
                for entry in list(channel.pending.values())[1:]:
                    entry.next_at = math.inf
        return out

    def _sent(self, entry: Pending, now: float) -> None:
        if entry.attempts:
            self.stats.resent += 1
        entry.attempts += 1
        entry.next_at = now + self.policy.delay(entry.attempts)

    def ack(self, peer: str, epoch: str, upto: int, now: float) -> list[Pending]:
        """Apply a cumulative acknowledgement; returns the entries it settled."""
        channel = self.channels.get(peer)
        if channel is None or epoch != self.epoch:
            return []
        settled = [e for seq, e in channel.pending.items() if seq <= upto]
        for entry in settled:
            del channel.pending[entry.seq]
            self.stats.acked += 1
            self.stats.max_latency = max(self.stats.max_latency, now - entry.created_at)
        was_down, channel.down, channel.last_ack = channel.down, False, now
        if was_down:  # the link is back: everything waiting goes now
            for entry in channel.pending.values():
                entry.next_at = now
        return settled

    def tag(self, entry: Pending) -> DeliveryTag:
        """The tag that goes with the entry's current transmission."""
        channel = self._channel(entry.peer)
        base = next(iter(channel.pending)) if channel.pending else entry.seq
        return DeliveryTag(
            sender=self.sender,
            to=entry.peer,
            epoch=self.epoch,
            seq=entry.seq,
            base=min(base, entry.seq),
            sent_at=max(0.0, entry.created_at),
            attempt=max(1, entry.attempts),
        )

    def link_down(self, peer: str) -> bool:
        """True while the channel to `peer` is taken as down (no answers)."""
        channel = self.channels.get(peer)
        return channel is not None and channel.down

    def pending(self, peer: str | None = None) -> list[Pending]:
        """Entries waiting for acknowledgement (of one peer, or all)."""
        channels = [self.channels[peer]] if peer in self.channels else []
        if peer is None:
            channels = list(self.channels.values())
        return [e for c in channels for e in c.pending.values()]

    def next_seq(self) -> dict[str, int]:
        """Per peer, the next sequence number (for persistence)."""
        return {peer: channel.next_seq for peer, channel in self.channels.items()}


@dataclass
class InboxStats:
    """Counters of one inbox."""

    delivered: int = 0  # released to the handler
    duplicates: int = 0  # addressed copies dropped as already seen
    held: int = 0  # arrived ahead of a gap (released later)
    overheard_duplicates: int = 0  # copies for others dropped as already seen
    max_latency: float = 0.0  # longest sent_at -> release


@dataclass
class _InChannel:
    epoch: str
    expected: int
    held: dict[int, tuple[DeliveryTag, Any]] = field(default_factory=dict)


class Inbox:
    """The receiving side of one actor: exactly-once, in-order release per sender."""

    def __init__(self, owner: str, overheard_memory: int = 4096) -> None:
        self.owner = owner
        self.channels: dict[str, _InChannel] = {}
        self.stats = InboxStats()
        self._seen: OrderedDict[tuple[str, str, str, int], None] = OrderedDict()
        self._memory = overheard_memory

    def accept(self, tag: DeliveryTag, item: Any, now: float) -> tuple[list[Any], int]:
        """An addressed message: returns (items to hand over now, in order; ack upto)."""
        if tag.to != self.owner:
            raise ValueError(f"{self.owner} got a message addressed to {tag.to}")
        channel = self.channels.get(tag.sender)
        if channel is None or channel.epoch != tag.epoch:
            channel = self.channels[tag.sender] = _InChannel(tag.epoch, tag.base)
        if tag.base > channel.expected:  # below base was acknowledged already: skip to it
            channel.expected = tag.base
            channel.held = {s: v for s, v in channel.held.items() if s >= tag.base}
        if tag.seq < channel.expected or tag.seq in channel.held:
            self.stats.duplicates += 1
            return [], channel.expected - 1
        channel.held[tag.seq] = (tag, item)
        if tag.seq != channel.expected:
            self.stats.held += 1
        released: list[Any] = []
        while channel.expected in channel.held:
            got_tag, got = channel.held.pop(channel.expected)
            released.append(got)
            channel.expected += 1
            self.stats.delivered += 1
            self.stats.max_latency = max(self.stats.max_latency, now - got_tag.sent_at)
        return released, channel.expected - 1

    def overheard(self, tag: DeliveryTag) -> bool:
        """A message for someone else: True the first time this copy is seen (deliver it)."""
        key = (tag.sender, tag.to, tag.epoch, tag.seq)
        if key in self._seen:
            self._seen.move_to_end(key)
            self.stats.overheard_duplicates += 1
            return False
        self._seen[key] = None
        while len(self._seen) > self._memory:
            self._seen.popitem(last=False)
        return True
