"""The cloud actor: tracks who is alive across the deployment and what each group reports.

It watches every liveliness token (`alive/*/*`), keeps the latest `GroupStatus` of each
group, publishes a `Heartbeat` at `status_hz`, and raises `AdaptationEvent(edge_failure)`
/ `edge_recovered` for edges (robot events come from their edge; the cloud logs them).
`StatusQuery` on `rpc/<cloud>` answers with the alive set and per-group counts.

Extension points for later capabilities (missions, LTL, allocation, store):
`on_member_lost(role, id)`, `on_member_back(role, id)`, `on_group_status(status)`, and
`on_receive` for missions, tasks and events (call `super().on_receive` first).
"""

from __future__ import annotations

from actors.base import Actor, Envelope
from actors.swarm_config import SwarmConfig
from protocols.clock import SimClock
from protocols.keys import KeySpaceError
from protocols.messages import AdaptationEvent
from protocols.schema import Message
from protocols.telemetry import GroupStatus


class CloudActor(Actor):
    """The cloud of a deployment."""

    role = "cloud"

    def __init__(self, actor_id: str, *, config: SwarmConfig, clock: SimClock) -> None:
        super().__init__(actor_id, keys=config.keys, clock=clock)
        self.config = config
        self.alive: dict[str, str] = {}  # actor id -> role, tokens present now
        self.lost: dict[str, str] = {}  # actor id -> role, seen alive then gone
        self.groups: dict[str, GroupStatus] = {}  # group -> latest status
        self._event_seq = 0

    async def on_start(self) -> None:
        self.listen(self.keys.group_status(), GroupStatus)
        self.watch_liveliness(self.keys.alive(), self._on_liveliness)
        self.start_heartbeat(1.0 / self.config.status_hz)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, GroupStatus):
            self.groups[msg.group_id] = msg
            await self.on_group_status(msg)
        return None

    async def on_group_status(self, status: GroupStatus) -> None:
        """A group's aggregate arrived (hook)."""

    async def on_member_lost(self, role: str, actor_id: str) -> None:
        """An actor's liveliness vanished (hook)."""

    async def on_member_back(self, role: str, actor_id: str) -> None:
        """A lost actor is alive again (hook)."""

    async def _on_liveliness(self, key: str, alive: bool) -> None:
        try:
            role, actor_id = self.keys.parse_alive(key)
        except KeySpaceError:
            return
        if alive and actor_id not in self.alive:
            self.alive[actor_id] = role
            if self.lost.pop(actor_id, None) is not None:
                self.log.info("cloud.member_back", member=actor_id, member_role=role)
                if role == "edge":
                    self._event("edge_recovered", actor_id, "liveliness token back")
                await self.on_member_back(role, actor_id)
            else:
                self.log.info("cloud.member_joined", member=actor_id, member_role=role)
        elif not alive and actor_id in self.alive:
            del self.alive[actor_id]
            self.lost[actor_id] = role
            self.log.warning("cloud.member_lost", member=actor_id, member_role=role)
            if role == "edge":
                self._event("edge_failure", actor_id, "liveliness token vanished")
            await self.on_member_lost(role, actor_id)

    def alive_view(self) -> tuple[str, ...]:
        return tuple(sorted(self.alive))

    def status_detail(self) -> dict[str, str]:
        detail = {"alive": str(len(self.alive)), "lost": ",".join(sorted(self.lost))}
        for group, status in sorted(self.groups.items()):
            detail[f"group.{group}"] = f"{status.alive_count}/{len(status.members)}"
        return detail

    def _event(self, kind: str, subject: str, detail: str) -> None:
        self._event_seq += 1
        self.publish(
            self.keys.event(kind),
            AdaptationEvent(
                event_id=f"{self.actor_id}.{self._event_seq}",
                kind=kind,  # type: ignore[arg-type]
                source=self.actor_id,
                subject=subject,
                time=max(0.0, self.now()),
                detail=detail,
            ),
        )
