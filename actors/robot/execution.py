"""How a robot executes one dispatched subtask, and what it asks the world.

`Execution(robot, accept_radius_m, exploration_budget_s)` works for one `RobotActor`:

- travel to the subtask's location (through the robot's driver), wait for `start_at`;
- a search (an exploration skill with a `resource`) visits the `search_pattern` around the
  location, sensing at each point, and succeeds as soon as it sees an instance of the
  resource within `accept_radius_m[resource]` of the location (detail = its feature id); it
  fails with `exploration_timeout: ...` when the pattern is exhausted or the budget spent;
- any other subtask works for its duration, then sends an `ApplyRequest` (feature = the
  subtask's task id, the world feature id) and reports `succeeded` when the world applied
  it (detail `completed` when the world's state shows the task done) or the skill changes
  nothing on this task type (inspection, monitoring); when the world waits for partner
  robots (the domain's robot counts) it asks again every REJOIN_PERIOD_S until the team
  acted (`succeeded`) or the world's join window passed (`failed`); taken off the step
  meanwhile (a new dispatch, the edge's take-back), it tells the world it left (`leave`);
  else `failed` with the world's cause;
- a travel the vehicle refused or did not finish fails the subtask (`travel failed: ...`);
  the robot never claims to be where it is not.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Coroutine, Mapping
from typing import Any, Protocol

from ltlswarm.actors.runtime.envelope import RequestError
from ltlswarm.planners.edge.schemes import search_pattern
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, Position
from ltlswarm.protocols.mission import ApplyReply, ApplyRequest, SenseReply, SenseRequest
from ltlswarm.protocols.roster import RobotSpec
from ltlswarm.protocols.telemetry import Observation, RobotMode

HARMLESS_CAUSES = ("has no effect on",)  # a preparatory skill: the step is still done
REJOIN_PERIOD_S = 2.0  # simulated seconds between questions about a pending joint action
MAX_JOIN_WAIT_S = 600.0  # a bound of our own; the world's join window ends it first


class TravelFailed(Exception):
    """The vehicle did not get to a subtask's location; the message says why."""


class Robot(Protocol):
    """What an `Execution` uses of its robot actor."""

    actor_id: str
    spec: RobotSpec
    clock: SimClock
    position: Position
    mode: RobotMode
    speed: float
    completed: list[str]
    world_key: str
    request_timeout_s: float
    log: Any

    def now(self) -> float: ...
    def progress(self, dispatch: Dispatch, state: str, fraction: float, detail: str) -> None: ...
    async def travel_to(self, target: Position, attempts: int = 3) -> None: ...
    async def request(self, key: str, msg: Any, *, timeout: float = 2.0,
                      expect: Any = ...) -> Any: ...
    async def sense(self) -> tuple[Observation, ...]: ...
    def spawn(self, work: Coroutine[Any, Any, Any]) -> asyncio.Task[Any]: ...


class Execution:
    """Executes a robot's subtasks (see the module docstring)."""

    def __init__(self, robot: Robot, accept_radius_m: Mapping[str, float],
                 exploration_budget_s: float) -> None:
        self.robot = robot
        self.accept_radius_m = dict(accept_radius_m)
        self.exploration_budget_s = exploration_budget_s
        self._request_seq = 0

    async def execute(self, dispatch: Dispatch) -> None:
        """Perform one subtask, reporting Progress."""
        robot, subtask = self.robot, dispatch.subtask
        robot.progress(dispatch, "pending", 0.0, "")
        try:
            if subtask.location is not None:
                robot.mode, robot.speed = "moving", robot.spec.speed
                await robot.travel_to(_ground(subtask.location, robot.position))
        except TravelFailed as error:
            robot.log.warning("robot.travel_failed", subtask=subtask.subtask_id,
                              reason=str(error))
            robot.progress(dispatch, "failed", 0.0, f"travel failed: {error}")
            return
        robot.mode, robot.speed = "idle", 0.0
        await asyncio.sleep(robot.clock.wall_delay(dispatch.start_at - robot.now()))
        if subtask.kind == "exploration" and subtask.resource:
            await self._explore(dispatch)
            return
        robot.mode, robot.speed = "working", 0.0
        robot.progress(dispatch, "running", 0.0, "")
        await asyncio.sleep(robot.clock.wall_delay(subtask.duration))
        state, detail = await self._apply(dispatch)
        if state == "succeeded":
            robot.completed.append(subtask.subtask_id)
        robot.progress(dispatch, state, 1.0 if state == "succeeded" else 0.0, detail)

    async def look(self) -> tuple[Observation, ...]:
        """What the world says the robot sees now (nothing when the world is silent)."""
        robot = self.robot
        try:
            reply = await robot.request(
                robot.world_key,
                SenseRequest(robot_id=robot.actor_id, robot_type=robot.spec.robot_type,
                             position=robot.position, time=max(0.0, robot.now())),
                timeout=robot.request_timeout_s, expect=SenseReply)
        except RequestError as error:
            robot.log.warning("robot.sense_failed", error=str(error))
            return ()
        return reply.observations

    async def _apply(self, dispatch: Dispatch) -> tuple[str, str]:
        robot = self.robot
        waited = 0.0
        try:
            reply = await self._ask_world(dispatch, rejoin=False)
            while isinstance(reply, ApplyReply) and reply.pending and waited < MAX_JOIN_WAIT_S:
                if waited == 0.0:
                    robot.progress(dispatch, "running", 0.5,
                                   f"waiting for partners: {reply.cause}")
                await asyncio.sleep(robot.clock.wall_delay(REJOIN_PERIOD_S))
                waited += REJOIN_PERIOD_S
                reply = await self._ask_world(dispatch, rejoin=True)
        except asyncio.CancelledError:  # taken off the step: the team must not count us
            robot.spawn(self._ask_world(dispatch, rejoin=True, leave=True))
            raise
        if isinstance(reply, str):
            return "failed", f"world unreachable: {reply}"
        if reply.completed:  # the world's state: the task is done
            return "succeeded", "completed"
        if reply.ok:
            return "succeeded", ",".join(reply.effects) or "applied"
        if reply.pending:
            return "failed", f"no partners: {reply.cause}"
        if any(marker in reply.cause for marker in HARMLESS_CAUSES):
            return "succeeded", f"no effect: {reply.cause}"
        if " m from " in reply.cause:  # where were we, by whose account?
            robot.log.warning("robot.apply_out_of_range", detail=reply.cause,
                              position=(round(robot.position.x), round(robot.position.y)))
        return "failed", reply.cause or "the world refused the action"

    async def _ask_world(self, dispatch: Dispatch, *, rejoin: bool, leave: bool = False
                         ) -> ApplyReply | str:
        """The world's answer to the dispatch's action (or why it could not be asked)."""
        robot, subtask = self.robot, dispatch.subtask
        self._request_seq += 1
        try:
            return await robot.request(
                robot.world_key,
                ApplyRequest(request_id=f"{robot.actor_id}.{self._request_seq}",
                             robot_id=robot.actor_id, skill=subtask.skill,
                             feature_id=subtask.task_id, position=robot.position,
                             time=max(0.0, robot.now()), resource=subtask.resource,
                             rejoin=rejoin, leave=leave),
                timeout=robot.request_timeout_s, expect=ApplyReply)
        except RequestError as error:
            return str(error)

    async def _explore(self, dispatch: Dispatch) -> None:
        robot, subtask = self.robot, dispatch.subtask
        assert subtask.location is not None and subtask.resource is not None
        centre = (subtask.location.x, subtask.location.y)
        radius = self.accept_radius_m.get(subtask.resource, math.inf)
        started = robot.now()
        robot.progress(dispatch, "running", 0.0, f"searching for {subtask.resource}")
        for point in search_pattern(centre):
            if robot.now() - started > self.exploration_budget_s:
                break
            robot.mode, robot.speed = "moving", robot.spec.speed
            try:
                await robot.travel_to(Position(x=point[0], y=point[1], z=robot.position.z))
            except TravelFailed as error:
                robot.progress(dispatch, "failed", 0.0, f"travel failed: {error}")
                return
            robot.mode, robot.speed = "working", 0.0
            for observation in await robot.sense():
                at = (observation.position.x, observation.position.y)
                if (observation.kind == "resource"
                        and observation.feature_type == subtask.resource
                        and math.dist(at, centre) <= radius):
                    robot.completed.append(subtask.subtask_id)
                    found = observation.attributes.get("feature_id", observation.observation_id)
                    robot.progress(dispatch, "succeeded", 1.0, found)
                    return
        near = "near" if math.isinf(radius) else f"within {radius:g} m of"
        robot.progress(dispatch, "failed", 0.0,
                       f"exploration_timeout: no {subtask.resource} found {near} "
                       f"({centre[0]:.0f}, {centre[1]:.0f})")


def _ground(target: Position, current: Position) -> Position:
    """Keep the robot's altitude when the target gives none."""
    return Position(x=target.x, y=target.y, z=current.z if target.z == 0.0 else target.z)
