"""The world actor (simulation only): the plant behind a queryable.

`WorldActor(world, keys=..., clock=...)` serves `rpc/<id>` (id "world" by default):
`SenseRequest` -> `SenseReply` (what the robot's sensors see, via `World.perceive`),
`ApplyRequest` -> `ApplyReply` (what the skill did, via `World.apply`). It steps the world
(discovery schedule) once a simulated second and keeps the appearances for the report.
Malformed requests (non-finite position, unknown platform) get an `ErrorReply` naming the
problem; they never crash the actor.
"""

from __future__ import annotations

import math
from typing import Any

from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.planners.world import World, WorldError, to_observation
from ltlswarm.planners.world.types import Appearance
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.mission import ApplyReply, ApplyRequest, SenseReply, SenseRequest
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import ErrorReply


class WorldActor(Actor):
    """Wraps a `World` (see module docstring)."""

    role = "world"

    def __init__(
        self,
        world: World,
        *,
        keys: KeySpace,
        clock: SimClock,
        actor_id: str = "world",
        step_period_s: float = 1.0,
    ) -> None:
        super().__init__(actor_id, keys=keys, clock=clock, inbox_size=4096)
        self.world = world
        self.step_period_s = step_period_s
        self.appearances: list[Appearance] = []
        self.senses = 0
        self.applies = 0

    async def on_start(self) -> None:
        self.step()
        self.every(self.clock.wall_delay(self.step_period_s) or 0.05, self.step)

    def step(self) -> None:
        """Advance the discovery schedule to now."""
        self.appearances += self.world.step(max(0.0, self.now()))

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if not envelope.is_request:
            return None
        try:
            if isinstance(msg, SenseRequest):
                return self.sense(msg)
            if isinstance(msg, ApplyRequest):
                return self.apply(msg)
        except WorldError as error:
            return ErrorReply(code="bad_request", message=str(error))
        return None

    def sense(self, request: SenseRequest) -> SenseReply:
        """What `request.robot_id` sees from `request.position` now."""
        self.senses += 1
        now = max(0.0, self.now())
        position = (request.position.x, request.position.y, request.position.z)
        detections = self.world.perceive(request.robot_id, position, request.robot_type, now)
        return SenseReply(
            robot_id=request.robot_id,
            time=now,
            observations=tuple(to_observation(d) for d in detections),
        )

    def apply(self, request: ApplyRequest) -> ApplyReply:
        """Apply a skill to a feature by the effect rules."""
        self.applies += 1
        now = max(0.0, self.now())
        position = (request.position.x, request.position.y)
        if not all(math.isfinite(v) for v in position):
            raise WorldError(f"position must be finite, got {position}")
        result = self.world.apply(
            request.skill,
            request.resource,
            request.feature_id,
            [request.robot_id],
            now,
            resource_id=request.resource_id,
            positions={request.robot_id: position},
            rejoin=request.rejoin,
            leave=request.leave,
        )
        return ApplyReply(
            request_id=request.request_id,
            ok=result.ok,
            time=now,
            completed=self.world.is_completed(request.feature_id),
            pending=result.pending,
            cause=result.cause,
            effects=tuple(result.effects),
            resource_id=result.resource_id or "",
        )

    def snapshot(self) -> dict[str, Any]:
        """Ground truth for the report."""
        return self.world.snapshot(max(0.0, self.now()))

    def status_detail(self) -> dict[str, str]:
        return {
            "appeared": str(len(self.appearances)),
            "senses": str(self.senses),
            "applies": str(self.applies),
        }
