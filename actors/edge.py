"""The edge actor of one robot group: aggregates the group's state, watches who is alive.

It subscribes to every robot's state (keeping its own members'), watches the robots'
liveliness tokens, publishes `GroupStatus` and a `Heartbeat` at `status_hz`, and answers
`query/robot/<id>/state` with the member's latest `RobotState`.

A member is healthy while its liveliness token is present AND its state samples are fresh
(the last one less than `stale_after` wall seconds old, 2 s at 10 Hz). Losing health raises
`AdaptationEvent(robot_failure)` — at once when the process dies (its token vanishes) — and
regaining it raises `robot_recovered`. A member whose token is present but whose samples
stop may just be out of radio range: it becomes `unreachable` (not failed) and the edge
plans a rendezvous (`ltlswarm.protocols.rendezvous.return_to_base_contact`: it finishes its subtask
and returns to its base); only when that contact time plus `contact_grace_s` passes without
a sample is it declared failed (docs/runtime.md, "Degraded communication").

Extension points for later capabilities (subtask generation, assignment):
`on_member_lost(robot_id)`, `on_member_back(robot_id)`, `on_state(state)`, and
`on_receive` for plans, observations and progress (call `super().on_receive` first).
"""

from __future__ import annotations

import time
from collections import Counter

from ltlswarm.actors.base import Actor, Envelope
from ltlswarm.actors.events import EventSource
from ltlswarm.actors.swarm_config import EdgeSpec, SwarmConfig
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpaceError
from ltlswarm.protocols.rendezvous import Contact, return_to_base_contact
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import ErrorReply, GroupStatus, MemberStatus, RobotState


class EdgeActor(EventSource, Actor):
    """The edge of one group."""

    role = "edge"

    def __init__(self, spec: EdgeSpec, *, config: SwarmConfig, clock: SimClock) -> None:
        super().__init__(spec.edge_id, keys=config.keys, clock=clock)
        self.spec = spec
        self.config = config
        self.group = spec.group
        self.member_ids = tuple(r.robot_id for r in config.members(spec.group))
        self.latest: dict[str, RobotState] = {}  # robot id -> latest state sample
        self.samples: Counter[str] = Counter()  # robot id -> state samples received
        self.alive: set[str] = set()  # members whose liveliness token is present
        self.healthy: set[str] = set()  # token present and state fresh
        self.lost: set[str] = set()  # members seen healthy, then not
        self.stale_after = max(2.0, 20.0 / config.state_hz)  # wall seconds without a sample
        self._last_sample: dict[str, float] = {}  # robot id -> wall monotonic time
        self.unreachable: dict[str, Contact] = {}  # silent members -> the contact expected
        self.contacts_made = 0  # unreachable members heard again
        self.contact_grace_s = 60.0  # simulated seconds past the planned contact

    async def on_start(self) -> None:
        self.listen(self.keys.robot_state(), RobotState)
        for robot_id in self.member_ids:
            self.serve(self.keys.robot_state_query(robot_id))
        self.watch_liveliness(self.keys.alive("robot", "*"), self._on_liveliness)
        period = 1.0 / self.config.status_hz
        self.every(period, self.publish_status)
        self.every(0.25, self._check_staleness)
        self.start_heartbeat(period)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, RobotState) and not envelope.is_request:
            if msg.robot_id in self.member_ids:
                self.latest[msg.robot_id] = msg
                self.samples[msg.robot_id] += 1
                self._last_sample[msg.robot_id] = time.monotonic()
                if self.unreachable.pop(msg.robot_id, None) is not None:
                    self.contacts_made += 1
                    self.log.info("edge.member_contact", robot_id=msg.robot_id, group=self.group)
                if msg.robot_id not in self.healthy:
                    await self._evaluate(msg.robot_id)
                await self.on_state(msg)
            return None
        if envelope.is_request and envelope.key.startswith(self.keys.prefix + "/query/robot/"):
            robot_id = self.keys.robot_of(envelope.key)
            state = self.latest.get(robot_id)
            return state or ErrorReply(code="unknown", message=f"no state of {robot_id} yet")
        return None

    async def on_state(self, state: RobotState) -> None:
        """A member's state sample arrived (hook)."""

    async def on_member_lost(self, robot_id: str) -> None:
        """A member lost its health (hook; the robot_failure event is already published)."""

    async def on_member_back(self, robot_id: str) -> None:
        """A lost member is healthy again (hook; robot_recovered is already published)."""

    async def _on_liveliness(self, key: str, alive: bool) -> None:
        try:
            _, robot_id = self.keys.parse_alive(key)
        except KeySpaceError:
            return
        if robot_id not in self.member_ids:
            return
        if alive:
            self.alive.add(robot_id)
        else:
            self.alive.discard(robot_id)
        await self._evaluate(robot_id)

    async def _check_staleness(self) -> None:
        for robot_id in sorted(self.healthy):
            await self._evaluate(robot_id)

    def _sample_age(self, robot_id: str) -> float:
        last = self._last_sample.get(robot_id)
        return float("inf") if last is None else time.monotonic() - last

    async def _evaluate(self, robot_id: str) -> None:
        """Re-derive one member's health and report a change."""
        token = robot_id in self.alive
        age = self._sample_age(robot_id)
        healthy = token and age <= self.stale_after
        if healthy and robot_id not in self.healthy:
            self.healthy.add(robot_id)
            if robot_id in self.lost:
                self.lost.discard(robot_id)
                self.log.info("edge.member_back", robot_id=robot_id, group=self.group)
                self._event("robot_recovered", robot_id, "token present and state fresh again")
                await self.on_member_back(robot_id)
            else:
                self.log.info("edge.member_joined", robot_id=robot_id, group=self.group)
        elif not healthy and robot_id in self.healthy:
            if token and self._expected_back(robot_id):
                return
            self.unreachable.pop(robot_id, None)
            self.healthy.discard(robot_id)
            self.lost.add(robot_id)
            why = "liveliness token vanished" if not token else f"no state for {age:.1f} s"
            self.log.warning("edge.member_lost", robot_id=robot_id, group=self.group, why=why)
            self._event("robot_failure", robot_id, why)
            await self.on_member_lost(robot_id)

    def expected_busy_s(self, robot_id: str) -> float:
        """Simulated seconds the member may still be busy with its subtask (hook)."""
        return 0.0

    def _expected_back(self, robot_id: str) -> bool:
        """A silent member with its token: plan its rendezvous once; True until it is late."""
        now = max(0.0, self.now())
        contact = self.unreachable.get(robot_id)
        if contact is None:
            spec = next(r for r in self.config.robots if r.robot_id == robot_id)
            state = self.latest.get(robot_id)
            where = (state.position.x, state.position.y) if state else spec.position[:2]
            busy = self.expected_busy_s(robot_id)
            contact = return_to_base_contact(
                robot_id, self.actor_id, now, where, spec.position[:2], spec.speed, busy,
                window_s=self.contact_grace_s,
            )
            self.unreachable[robot_id] = contact
            self.delivery.plan.add(contact)
            self.log.warning(
                "edge.member_unreachable", robot_id=robot_id, group=self.group,
                contact_at=round(contact.time, 1), place=contact.place,
            )
        return now <= contact.time + self.contact_grace_s

    def group_status(self) -> GroupStatus:
        """The aggregate of the group now."""
        members = []
        for robot_id in self.member_ids:
            state = self.latest.get(robot_id)
            members.append(
                MemberStatus(
                    robot_id=robot_id,
                    alive=robot_id in self.healthy,
                    last_seen=state.time if state else 0.0,
                    mode=state.mode if state and robot_id in self.healthy else "offline",
                    position=state.position if state else None,
                    samples=self.samples[robot_id],
                    free_at=self.member_free_at(robot_id),
                )
            )
        return GroupStatus(
            group_id=self.group,
            edge_id=self.actor_id,
            time=max(0.0, self.now()),
            members=tuple(members),
        )

    def member_free_at(self, robot_id: str) -> float | None:
        """When the member's committed work should end (None: this edge does not plan)."""
        return None

    def publish_status(self) -> None:
        """Publish GroupStatus."""
        self.publish(self.keys.group_status(self.group), self.group_status())

    def alive_view(self) -> tuple[str, ...]:
        return tuple(sorted(self.healthy))

    def status_detail(self) -> dict[str, str]:
        return {
            "group": self.group,
            "members": str(len(self.member_ids)),
            "alive": str(len(self.healthy)),
            "samples": str(sum(self.samples.values())),
        }

    def _event(self, kind: str, subject: str, detail: str) -> None:
        """An adaptation event of this edge's group."""
        self.raise_event(kind, subject, detail, self.group)
