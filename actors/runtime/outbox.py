"""The durable outbox and the reliable transport of one actor (`Courier`).

`Actor.send(key, msg, to=peer)` hands a state-changing message to the actor's `Courier`:
it is numbered by `ltlswarm.protocols.rendezvous.Outbox`, written to the actor's SQLite outbox
(`OutboxStore`, WAL) and put on `key` with a `DeliveryTag` attachment. The addressed peer's
courier releases it exactly once and in order to the peer's inbox and acknowledges it on
`ack/<sender>`; the sender's courier resends what is not acknowledged (bounded back-off;
while the link is taken as down, one probe at a time, everything at a planned contact or
when an acknowledgement comes back). A restarted actor opens the same store and resends
what was pending. Without a `store_dir` the outbox lives in memory (tests, tools).

`DeliverySettings.links` (a `ltlswarm.protocols.links.LinkModel`) is the simulated radio: every
sample an actor receives from an actor across a downed link is dropped here, at the
actor/bus boundary (telemetry included). `sender_of` names the sender of an untagged
sample from its key (`robot/<id>/...`), and `position_of` gives robot positions for the
base-range exemption.
"""

from __future__ import annotations

import math
import secrets
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import structlog

from ltlswarm.actors.runtime.bus_types import BusSample
from ltlswarm.actors.runtime.timebase import wall_time
from ltlswarm.protocols.codec import decode, encode
from ltlswarm.protocols.links import LinkModel, PositionOf
from ltlswarm.protocols.rendezvous import (
    DeliveryAck,
    DeliveryTag,
    Inbox,
    Outbox,
    Pending,
    RendezvousPlan,
    RetryPolicy,
)
from ltlswarm.protocols.schema import Message, MessageError

log = structlog.get_logger("ltlswarm.outbox")


@dataclass
class DeliverySettings:
    """How an actor's courier works (shared by the actors of one run)."""

    store_dir: str | Path | None = None  # <dir>/<actor>.sqlite; None: in memory
    retry_wall_s: tuple[float, float] = (0.5, 1.0)  # first resend, cap (wall seconds)
    suspect_after: int = 3  # unanswered attempts before a link is taken as down
    tick_wall_s: float = 0.2  # how often due resends are checked
    plan: RendezvousPlan = field(default_factory=RendezvousPlan)  # planned contacts
    links: LinkModel | None = None  # the simulated radio (None: every link is up)
    sender_of: Callable[[str], str | None] = lambda key: None  # untagged sample -> sender
    position_of: PositionOf | None = None  # robot id -> (x, y), for base ranges


class OutboxStore:
    """An actor's pending messages on SQLite (WAL): epoch, next seq per peer, entries."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(
            """
            CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
            CREATE TABLE IF NOT EXISTS channel (peer TEXT PRIMARY KEY, next_seq INTEGER);
            CREATE TABLE IF NOT EXISTS pending (
                peer TEXT NOT NULL, seq INTEGER NOT NULL, key TEXT NOT NULL,
                payload BLOB NOT NULL, created_at REAL NOT NULL, PRIMARY KEY (peer, seq));
            """
        )

    def epoch(self) -> str:
        """This store's incarnation id (made once, kept across restarts)."""
        row = self.db.execute("SELECT value FROM meta WHERE name='epoch'").fetchone()
        if row:
            return str(row[0])
        value = secrets.token_hex(6)
        self.db.execute("INSERT INTO meta VALUES ('epoch', ?)", (value,))
        return value

    def load(self) -> tuple[list[Pending], dict[str, int]]:
        """Pending entries and next sequence numbers left by a previous incarnation."""
        rows = self.db.execute(
            "SELECT peer, seq, key, payload, created_at FROM pending ORDER BY peer, seq"
        ).fetchall()
        entries = [Pending(p, int(s), k, bytes(b), float(c)) for p, s, k, b, c in rows]
        seqs = {p: int(n) for p, n in self.db.execute("SELECT peer, next_seq FROM channel")}
        return entries, seqs

    def add(self, entry: Pending) -> None:
        """Persist one offered entry (and the channel's next seq) in one transaction."""
        with self.db:
            self.db.execute(
                "INSERT OR REPLACE INTO pending VALUES (?, ?, ?, ?, ?)",
                (entry.peer, entry.seq, entry.key, entry.payload, entry.created_at),
            )
            self.db.execute(
                "INSERT OR REPLACE INTO channel VALUES (?, ?)", (entry.peer, entry.seq + 1)
            )

    def settle(self, peer: str, upto: int) -> None:
        """Forget the entries of `peer` up to `upto` (acknowledged)."""
        self.db.execute("DELETE FROM pending WHERE peer = ? AND seq <= ?", (peer, upto))

    def close(self) -> None:
        """Close the database."""
        self.db.close()


class Courier:
    """Reliable send and receive for one actor (see the module docstring)."""

    def __init__(self, actor: Any, settings: DeliverySettings) -> None:
        self.actor = actor
        self.settings = settings
        speedup = getattr(actor.clock, "speedup", 1.0) or 1.0
        first, cap = settings.retry_wall_s
        policy = RetryPolicy(
            first * speedup, 2.0, max(cap, first) * speedup, settings.suspect_after
        )
        self.store: OutboxStore | None = None
        if settings.store_dir is not None:
            self.store = OutboxStore(Path(settings.store_dir) / f"{actor.actor_id}.sqlite")
        epoch = self.store.epoch() if self.store else secrets.token_hex(6)
        self.outbox = Outbox(actor.actor_id, epoch, policy, settings.plan)
        self.inbox = Inbox(actor.actor_id)
        self.restored = 0
        if self.store is not None:
            entries, seqs = self.store.load()
            self.outbox.restore(entries, seqs)
            self.restored = len(entries)
        self.dropped_by_link = 0

    # ------------------------------------------------------------------ sending
    def send(self, key: str, msg: Message, to: str) -> None:
        """Queue `msg` for `to` (persisted first), then transmit it if the link allows."""
        entry = self.outbox.offer(to, key, encode(msg), self._now())
        if self.store is not None:
            self.store.add(entry)
        self.flush()

    def flush(self) -> None:
        """Transmit whatever is due now."""
        bus = self.actor._bus
        if bus is None:
            return
        for entry in self.outbox.due(self._now()):
            tag = self.outbox.tag(entry)
            bus.put(entry.key, entry.payload, attachment=encode(tag))

    def on_ack(self, sample: BusSample) -> None:
        """An acknowledgement on ack/<us> (dropped if the link says it cannot have come)."""
        try:
            ack = decode(sample.payload, DeliveryAck)
        except MessageError as error:
            self.actor._reject(sample.key, error)
            return
        if ack.to != self.actor.actor_id or not self._passes(ack.sender):
            return
        settled = self.outbox.ack(ack.sender, ack.epoch, ack.upto, self._now())
        if settled and self.store is not None:
            self.store.settle(ack.sender, ack.upto)
        self.flush()

    # ------------------------------------------------------------------ receiving
    def receive(self, sample: BusSample, expected: Any) -> list[tuple[BusSample, Any]] | None:
        """Filter one sample: None = not tagged, handle as usual (if the link passes it, else
        []); else the (sample, expected) pairs now released in order."""
        if sample.attachment is None:
            sender = self.settings.sender_of(sample.key)
            if sender is not None and not self._passes(sender):
                return []
            return None
        try:
            tag = decode(sample.attachment, DeliveryTag)
        except MessageError as error:
            self.actor._reject(sample.key, error)
            return []
        if not self._passes(tag.sender):
            return []
        me = self.actor.actor_id
        if tag.to != me:
            return [(sample, expected)] if self.inbox.overheard(tag) else []
        released, upto = self.inbox.accept(tag, (sample, expected), self._now())
        bus = self.actor._bus
        if bus is not None:
            ack = DeliveryAck(
                sender=me, to=tag.sender, epoch=tag.epoch, upto=upto, time=max(0.0, self._now())
            )
            bus.put(self.actor.keys.ack(tag.sender), encode(ack))
        return released

    # ------------------------------------------------------------------ facts
    def link_down(self, peer: str) -> bool:
        """True while our channel to `peer` has gone unanswered (taken as down)."""
        return self.outbox.link_down(peer)

    def detail(self) -> dict[str, str]:
        """Counters for ActorStatus.detail (the report sums them)."""
        out, inb = self.outbox.stats, self.inbox.stats
        pending = self.outbox.pending()
        oldest = min((e.created_at for e in pending), default=None)
        return {
            "delivery.queued": str(out.queued),
            "delivery.resent": str(out.resent),
            "delivery.acked": str(out.acked),
            "delivery.pending": str(len(pending)),
            "delivery.restored": str(self.restored),
            "delivery.delivered": str(inb.delivered),
            "delivery.duplicates_dropped": str(inb.duplicates),
            "delivery.held_out_of_order": str(inb.held),
            "delivery.dropped_by_link": str(self.dropped_by_link),
            "delivery.max_latency_s": f"{max(out.max_latency, inb.max_latency):.3f}",
            "delivery.oldest_pending_s": "" if oldest is None else f"{self._now() - oldest:.1f}",
        }

    def close(self) -> None:
        """Close the store (pending entries stay in it for the next incarnation)."""
        if self.store is not None:
            self.store.close()
            self.store = None

    def _passes(self, sender: str) -> bool:
        links = self.settings.links
        if links is None or sender == self.actor.actor_id:
            return True
        ok = links.passes(sender, self.actor.actor_id, self._now(), self.settings.position_of)
        if not ok:
            self.dropped_by_link += 1
        return ok

    def _now(self) -> float:
        now = self.actor.clock.now(wall_time())
        return now if math.isfinite(now) else 0.0


def sender_from_key(keys: Any, config: Any) -> Callable[[str], str | None]:
    """Who put an untagged sample, from its key: `robot/<id>/...` -> the robot,
    `heartbeat/<role>/<id>` -> that actor, `group/<g>/...` -> the group's edge."""
    edges = {e.group: e.edge_id for e in config.edges}
    head = keys.prefix + "/"

    def sender_of(key: str) -> str | None:
        if not key.startswith(head):
            return None
        parts = key[len(head) :].split("/")
        if len(parts) >= 3 and parts[0] == "robot":
            return parts[1]
        if len(parts) == 3 and parts[0] == "heartbeat":
            return parts[2]
        if len(parts) >= 3 and parts[0] == "group":
            return edges.get(parts[1])
        return None

    return sender_of
