"""The mission robot: senses through the world actor, executes subtasks, acts on the world.

`MissionRobot` extends `RobotActor` (state at `state_hz`, dispatch subscription):

- **Sensing**: every `sense_period_s` simulated seconds it asks the world
  (`SenseRequest` on `rpc/<world>`) what it sees and publishes an `Observation` for each
  feature it has not reported before (or now sees as another type).
- **Rendezvous**: while idle and cut off from its edge (`edge_silent()`), it goes back to
  its start position, its group's base, where the edge expects it (docs/runtime.md).
- **Execution** of a `Dispatch`: travel to the subtask's location, wait for `start_at`
  (kinematic body at the robot type's speed), then
  - an exploration subtask (skill `*_exploration`, `resource` set) visits the
    `search_pattern` around the location, sensing at each point, and succeeds as soon as
    it sees an instance of the resource (within `accept_radius_m[resource]` of the
    location; detail = the resource's feature id); it fails with detail
    `exploration_timeout: ...` when the pattern is exhausted or `exploration_budget_s`
    has passed;
  - any other subtask works for the subtask's duration, then sends an `ApplyRequest`
    (feature = the subtask's task id, the world feature id) and reports `succeeded` when
    the world applied it, when the world waits for partner robots (table S3 counts), or when
    the skill has no effect on this task type (inspection, monitoring); else `failed`
    with the world's cause.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Mapping

from ltlswarm.actors.base import RequestError
from ltlswarm.actors.robot import RobotActor
from ltlswarm.actors.scheme_to_subtasks import search_pattern
from ltlswarm.actors.swarm_config import RobotSpec, SwarmConfig
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, Position
from ltlswarm.protocols.mission import ApplyReply, ApplyRequest, SenseReply, SenseRequest
from ltlswarm.protocols.telemetry import Observation

HARMLESS_CAUSES = ("has no effect on",)  # a preparatory skill: the step is still done


class MissionRobot(RobotActor):
    """A robot of the running mission (see module docstring)."""

    def __init__(
        self,
        spec: RobotSpec,
        *,
        config: SwarmConfig,
        clock: SimClock,
        world_id: str = "world",
        sense_period_s: float = 2.0,
        accept_radius_m: Mapping[str, float] | None = None,
        exploration_budget_s: float = 150.0,
        request_timeout_s: float = 3.0,
        patrol: tuple[tuple[float, float], ...] = (),
    ) -> None:
        super().__init__(spec, config=config, clock=clock)
        self.patrol = tuple(patrol)  # waypoints flown in a loop while idle
        self._waypoint = 0
        self._patrol_wall: float | None = None
        self.world_key = config.keys.rpc(world_id)
        self.sense_period_s = sense_period_s
        self.accept_radius_m = dict(accept_radius_m or {})
        self.exploration_budget_s = exploration_budget_s
        self.request_timeout_s = request_timeout_s
        self.reported: dict[str, str] = {}  # feature id -> type last reported
        self.last_seen: tuple[Observation, ...] = ()
        self._request_seq = 0
        self._sensing = False

    async def on_start(self) -> None:
        await super().on_start()
        self.every(self.clock.wall_delay(self.sense_period_s), self.sense_tick)

    def publish_state(self) -> None:
        """Publish the state; an idle robot with a patrol route moves one step along it."""
        self._patrol_step()
        super().publish_state()

    def _patrol_step(self) -> None:
        wall = time.monotonic()
        last, self._patrol_wall = self._patrol_wall, wall
        route = self.patrol
        if self.edge_silent():  # rendezvous: an idle robot that lost its edge goes home
            route = (self.spec.position[:2],)
            if math.dist(route[0], (self.position.x, self.position.y)) < 1.0:
                if self.current is None:
                    self.mode, self.speed = "idle", 0.0
                return
        if not route or self.current is not None or last is None:
            return
        step = self.spec.speed * self.clock.sim_duration(wall - last)
        while step > 0.0:
            tx, ty = route[self._waypoint % len(route)]
            dx, dy = tx - self.position.x, ty - self.position.y
            gap = math.hypot(dx, dy)
            if gap <= step:
                self.position = Position(x=tx, y=ty, z=self.position.z)
                self._waypoint += 1
                step -= gap
                if gap == 0.0:
                    break
                continue
            self.heading = math.atan2(dy, dx)
            self.position = Position(
                x=self.position.x + dx * step / gap,
                y=self.position.y + dy * step / gap,
                z=self.position.z,
            )
            step = 0.0
        self.mode, self.speed = "moving", self.spec.speed

    # ------------------------------------------------------------------ sensing
    async def sense_tick(self) -> None:
        """One periodic sensing step (skipped while another is in flight)."""
        if self._sensing:
            return
        self._sensing = True
        try:
            await self.sense()
        finally:
            self._sensing = False

    async def sense(self) -> tuple[Observation, ...]:
        """Ask the world what we see; publish what is new; return everything seen."""
        try:
            reply = await self.request(
                self.world_key,
                SenseRequest(
                    robot_id=self.actor_id,
                    robot_type=self.spec.robot_type,
                    position=self.position,
                    time=max(0.0, self.now()),
                ),
                timeout=self.request_timeout_s,
                expect=SenseReply,
            )
        except RequestError as error:
            self.log.warning("robot.sense_failed", error=str(error))
            return ()
        self.last_seen = reply.observations
        for observation in reply.observations:
            feature_id = observation.attributes.get("feature_id", observation.observation_id)
            if self.reported.get(feature_id) != observation.feature_type:
                self.reported[feature_id] = observation.feature_type
                self.report_observation(observation)
        return reply.observations

    # ------------------------------------------------------------------ execution
    async def execute(self, dispatch: Dispatch) -> None:
        subtask = dispatch.subtask
        self._progress(dispatch, "pending", 0.0, "")
        if subtask.location is not None:
            self.mode, self.speed = "moving", self.spec.speed
            await self._travel_to(_ground(subtask.location, self.position))
        self.mode, self.speed = "idle", 0.0
        await asyncio.sleep(self.clock.wall_delay(dispatch.start_at - self.now()))
        if subtask.skill.endswith("exploration") and subtask.resource:
            await self._explore(dispatch)
            return
        self.mode, self.speed = "working", 0.0
        self._progress(dispatch, "running", 0.0, "")
        await asyncio.sleep(self.clock.wall_delay(subtask.duration))
        state, detail = await self._apply(dispatch)
        if state == "succeeded":
            self.completed.append(subtask.subtask_id)
        self._progress(dispatch, state, 1.0 if state == "succeeded" else 0.0, detail)

    async def _apply(self, dispatch: Dispatch) -> tuple[str, str]:
        subtask = dispatch.subtask
        self._request_seq += 1
        try:
            reply = await self.request(
                self.world_key,
                ApplyRequest(
                    request_id=f"{self.actor_id}.{self._request_seq}",
                    robot_id=self.actor_id,
                    skill=subtask.skill,
                    feature_id=subtask.task_id,
                    position=self.position,
                    time=max(0.0, self.now()),
                    resource=subtask.resource,
                ),
                timeout=self.request_timeout_s,
                expect=ApplyReply,
            )
        except RequestError as error:
            return "failed", f"world unreachable: {error}"
        if reply.ok:
            return "succeeded", "completed" if reply.completed else ",".join(reply.effects)
        if reply.pending:
            return "succeeded", f"joined: {reply.cause}"
        if any(marker in reply.cause for marker in HARMLESS_CAUSES):
            return "succeeded", f"no effect: {reply.cause}"
        return "failed", reply.cause or "the world refused the action"

    async def _explore(self, dispatch: Dispatch) -> None:
        subtask = dispatch.subtask
        assert subtask.location is not None and subtask.resource is not None
        centre = (subtask.location.x, subtask.location.y)
        radius = self.accept_radius_m.get(subtask.resource, math.inf)
        started = self.now()
        self._progress(dispatch, "running", 0.0, f"searching for {subtask.resource}")
        for point in search_pattern(centre):
            if self.now() - started > self.exploration_budget_s:
                break
            self.mode, self.speed = "moving", self.spec.speed
            await self._travel_to(Position(x=point[0], y=point[1], z=self.position.z))
            self.mode, self.speed = "working", 0.0
            for observation in await self.sense():
                at = (observation.position.x, observation.position.y)
                if (
                    observation.kind == "resource"
                    and observation.feature_type == subtask.resource
                    and math.dist(at, centre) <= radius
                ):
                    self.completed.append(subtask.subtask_id)
                    found = observation.attributes.get("feature_id", observation.observation_id)
                    self._progress(dispatch, "succeeded", 1.0, found)
                    return
        self._progress(
            dispatch,
            "failed",
            0.0,
            f"exploration_timeout: no {subtask.resource} found within {radius:g} m "
            f"of ({centre[0]:.0f}, {centre[1]:.0f})",
        )


def _ground(target: Position, current: Position) -> Position:
    """Keep the robot's altitude when the target gives none."""
    return Position(x=target.x, y=target.y, z=current.z if target.z == 0.0 else target.z)
