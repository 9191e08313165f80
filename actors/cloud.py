"""The cloud actor: tracks who is alive across the deployment and what each group reports.

It watches every liveliness token (`alive/*/*`) and the edges' heartbeats, keeps the latest
`GroupStatus` of each group, and publishes a `Heartbeat` at `status_hz`. An actor counts as
alive while its token is present — and, for an edge, while its heartbeat is fresh (under
`stale_after`, 3 s at 1 Hz), so a hung edge is noticed too. Edges losing or regaining that
raise `AdaptationEvent(edge_failure)` / `edge_recovered` (robot events come from their edge;
the cloud logs them).
`StatusQuery` on `rpc/<cloud>` answers with the alive set and per-group counts.

Extension points for later capabilities (missions, LTL, allocation, store):
`on_member_lost(role, id)`, `on_member_back(role, id)`, `on_group_status(status)`, and
`on_receive` for missions, tasks and events (call `super().on_receive` first).
"""

from __future__ import annotations

import time

from ltlswarm.actors.base import Actor, Envelope
from ltlswarm.actors.events import EventSource
from ltlswarm.actors.swarm_config import SwarmConfig
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpaceError
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import GroupStatus, Heartbeat


class CloudActor(EventSource, Actor):
    """The cloud of a deployment."""

    role = "cloud"

    def __init__(self, actor_id: str, *, config: SwarmConfig, clock: SimClock) -> None:
        super().__init__(actor_id, keys=config.keys, clock=clock)
        self.config = config
        self.alive: dict[str, str] = {}  # actor id -> role, alive now
        self.lost: dict[str, str] = {}  # actor id -> role, seen alive then not
        self.groups: dict[str, GroupStatus] = {}  # group -> latest status
        self.stale_after = max(3.0, 3.0 / config.status_hz)  # wall s without an edge heartbeat
        self._tokens: set[str] = set()  # ids whose liveliness token is present
        self._roles: dict[str, str] = {}  # id -> role, from its token key
        self._last_beat: dict[str, float] = {}  # edge id -> wall monotonic time
        self.unreachable: dict[str, float] = {}  # silent edge (token present) -> expected by
        self.contact_grace_s = 30.0  # simulated seconds past a planned contact's end

    async def on_start(self) -> None:
        self.listen(self.keys.group_status(), GroupStatus)
        self.listen(self.keys.heartbeat("edge", "*"), Heartbeat)
        self.watch_liveliness(self.keys.alive(), self._on_liveliness)
        self.every(0.5, self._check_staleness)
        self.start_heartbeat(1.0 / self.config.status_hz)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, GroupStatus):
            self.groups[msg.group_id] = msg
            await self.on_group_status(msg)
        elif isinstance(msg, Heartbeat) and msg.role == "edge":
            self._last_beat[msg.actor_id] = time.monotonic()
            if msg.actor_id not in self.alive:
                await self._evaluate(msg.actor_id)
        return None

    async def on_group_status(self, status: GroupStatus) -> None:
        """A group's aggregate arrived (hook)."""

    async def on_member_lost(self, role: str, actor_id: str) -> None:
        """An actor is no longer alive (hook; an edge's edge_failure is already published)."""

    async def on_member_back(self, role: str, actor_id: str) -> None:
        """A lost actor is alive again (hook)."""

    async def _on_liveliness(self, key: str, alive: bool) -> None:
        try:
            role, actor_id = self.keys.parse_alive(key)
        except KeySpaceError:
            return
        self._roles[actor_id] = role
        if alive:
            self._tokens.add(actor_id)
        else:
            self._tokens.discard(actor_id)
        await self._evaluate(actor_id)

    async def _check_staleness(self) -> None:
        for actor_id, role in sorted(self.alive.items()):
            if role == "edge":
                await self._evaluate(actor_id)

    async def _evaluate(self, actor_id: str) -> None:
        """Re-derive whether one actor is alive and report a change."""
        role = self._roles.get(actor_id)
        if role is None:
            return
        token = actor_id in self._tokens
        last = self._last_beat.get(actor_id)
        age = float("inf") if last is None else time.monotonic() - last
        alive = token and (role != "edge" or age <= self.stale_after)
        if alive:
            self.unreachable.pop(actor_id, None)
        elif token and actor_id in self.alive and self._expected_back(actor_id):
            return  # out of reach, not failed: a planned contact is still to come
        if alive and actor_id not in self.alive:
            self.alive[actor_id] = role
            if self.lost.pop(actor_id, None) is not None:
                self.log.info("cloud.member_back", member=actor_id, member_role=role)
                if role == "edge":
                    detail = "token present and heartbeat fresh"
                    self.raise_event("edge_recovered", actor_id, detail)
                await self.on_member_back(role, actor_id)
            else:
                self.log.info("cloud.member_joined", member=actor_id, member_role=role)
        elif not alive and actor_id in self.alive:
            del self.alive[actor_id]
            self.lost[actor_id] = role
            why = "liveliness token vanished" if not token else f"no heartbeat for {age:.1f} s"
            self.log.warning("cloud.member_lost", member=actor_id, member_role=role, why=why)
            if role == "edge":
                self.raise_event("edge_failure", actor_id, why)
            await self.on_member_lost(role, actor_id)

    def edge_silent(self, edge_id: str) -> bool:
        """No fresh word from the edge: out of reach with a contact to come, or no
        heartbeat for 1.5 periods (what it sent meanwhile may still be in flight). An edge
        never heard from is not silent: nothing of it can be in flight."""
        last = self._last_beat.get(edge_id)
        period = 1.0 / max(self.config.status_hz, 1e-3)
        return edge_id in self.unreachable or (
            last is not None and time.monotonic() - last > 1.5 * period)

    def _expected_back(self, edge_id: str) -> bool:
        """A silent edge whose token is present is expected at its next planned contact
        (the RendezvousPlan: e.g. backhaul passes); True until that contact is missed."""
        now = max(0.0, self.now())
        due = self.unreachable.get(edge_id)
        if due is None:
            contact = self.delivery.plan.next_contact(self.actor_id, edge_id, now)
            if contact is None:
                return False
            due = contact.time + contact.duration + self.contact_grace_s
            self.unreachable[edge_id] = due
            self.log.warning("cloud.edge_unreachable", edge=edge_id, expected_by=round(due, 1))
        return now <= due

    def alive_view(self) -> tuple[str, ...]:
        return tuple(sorted(self.alive))

    def status_detail(self) -> dict[str, str]:
        detail = {"alive": str(len(self.alive)), "lost": ",".join(sorted(self.lost))}
        for group, status in sorted(self.groups.items()):
            detail[f"group.{group}"] = f"{status.alive_count}/{len(status.members)}"
        return detail
