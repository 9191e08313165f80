"""The robot actor: a vehicle behind a driver, its sensing, and the subtasks it executes.

Every robot moves through a `Driver` (`drivers.config.make_driver`): the in-process
kinematic body (`drivers.kinematic`), a MAVLink vehicle or a quadruped bridge. The actor:

- publishes `RobotState` at `state_hz` from the driver's state (position; the driver's
  compass heading turned into the protocol's yaw: radians, east = 0, counter-clockwise);
- every `sense_period_s` asks the world what it sees (`SenseRequest` on `rpc/<world>`) and
  publishes an `Observation` per feature it has not reported before (or now sees as
  another type);
- executes each `Dispatch` (`actors.robot.execution`): travel, wait for `start_at`, then a
  search or the work and the world's verdict (`ApplyRequest`); `Progress` goes to its edge
  reliably. A `DispatchCancel` for the current order stops it;
- while idle: patrols its route (aircraft), or — when its edge has gone silent (no
  heartbeat for `edge_silence_s` wall seconds, or its outbox to the edge unanswered) —
  returns to its base, where the edge expects it (the rendezvous, docs/runtime.md);
- if the vehicle fails (link lost, battery empty) the subtask in progress fails with the
  driver's reason and the actor crashes, so its liveliness token vanishes like any robot
  failure (the supervisor may restart it; a vehicle that stays gone ends it for good).
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Mapping
from typing import Any

from ltlswarm.actors.robot.execution import Execution, TravelFailed
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus_types import BusSample
from ltlswarm.actors.runtime.timebase import monotonic
from ltlswarm.drivers.base import Driver, Site
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, DispatchCancel, Position, Progress
from ltlswarm.protocols.roster import RobotSpec, Roster
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import Heartbeat, Observation, RobotMode, RobotState

IDLE_TOLERANCE_M = 3.0  # patrol waypoints and the base count as reached this close
TRAVEL_ATTEMPTS = 3  # gotos a vehicle may refuse before the subtask fails
CONNECT_ATTEMPTS = 20  # a simulator process may still be starting (0.5 s apart)


class RobotActor(Actor):
    """One robot of the swarm (see the module docstring)."""

    role = "robot"

    def __init__(
        self,
        spec: RobotSpec,
        *,
        roster: Roster,
        clock: SimClock,
        driver_config: Mapping[str, Any],
        world_id: str = "world",
        sense_period_s: float = 2.0,
        accept_radius_m: Mapping[str, float] | None = None,
        exploration_budget_s: float = 150.0,
        request_timeout_s: float = 3.0,
        patrol: tuple[tuple[float, float], ...] = (),
    ) -> None:
        super().__init__(spec.robot_id, keys=roster.keys, clock=clock)
        self.spec, self.roster = spec, roster
        self.driver_config = dict(driver_config)
        self.driver: Driver | None = None
        self.position = Position(x=spec.position[0], y=spec.position[1], z=spec.position[2])
        self.heading = 0.0  # yaw, radians, east = 0, counter-clockwise
        self.speed = 0.0
        self.mode: RobotMode = "idle"
        self.current: Dispatch | None = None
        self.completed: list[str] = []  # subtask ids finished, in order
        self.patrol = tuple(patrol)
        self.world_key = roster.keys.rpc(world_id)
        self.sense_period_s = sense_period_s
        self.request_timeout_s = request_timeout_s
        self.reported: dict[str, str] = {}  # feature id -> type last reported
        self.last_seen: tuple[Observation, ...] = ()
        self.edge_id = roster.edge_of(spec.group)  # Progress goes to it reliably
        self.edge_silence_s = 3.0  # wall seconds without the edge's heartbeat: link lost
        self.execution = Execution(self, dict(accept_radius_m or {}), exploration_budget_s)
        self._seq = 0
        self._sensing = False
        self._running: asyncio.Task[None] | None = None
        self._edge_heard: float | None = None  # monotonic time of its last heartbeat

    # ------------------------------------------------------------------ lifecycle
    async def on_start(self) -> None:
        from ltlswarm.drivers.config import make_driver

        self.driver = make_driver(self.driver_config)
        outcome = None
        for _ in range(CONNECT_ATTEMPTS):
            outcome = await self.driver.connect()
            if outcome.ok:
                break
            await asyncio.sleep(0.5)
        if outcome is None or not outcome.ok:
            raise RuntimeError(f"{self.actor_id}: no vehicle ({outcome and outcome.reason})")
        self.listen(self.keys.dispatch_to(self.actor_id), Dispatch, DispatchCancel)
        if self.edge_id is not None:  # only the arrival matters: no decode, no inbox
            beats = self.keys.heartbeat("edge", self.edge_id)
            self._declared.append(self.bus.subscribe(beats, self._on_edge_beat))
        self.spawn(self._follow_states())
        self.spawn(self._idle_loop())
        self.every(1.0 / self.roster.state_hz, self.publish_state)
        self.every(self.clock.wall_delay(self.sense_period_s), self.sense_tick)

    async def on_stop(self) -> None:
        if self.driver is not None:
            try:
                await self.driver.close()
            except Exception as error:  # a vehicle gone already: nothing to release
                self.log.debug("robot.close_failed", error=repr(error))

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, Dispatch) and msg.robot_id == self.actor_id:
            self.accept(msg)
        elif isinstance(msg, DispatchCancel) and msg.robot_id == self.actor_id:
            self.take_back(msg)
        return None

    # ------------------------------------------------------------------ orders
    def accept(self, dispatch: Dispatch) -> None:
        """Take a new order; a running one is cancelled and reported as such."""
        if self._running is not None and not self._running.done():
            self._running.cancel()
            if self.current is not None:
                self.progress(self.current, "cancelled", 0.0, "superseded by a new dispatch")
        self.current = dispatch
        self._running = self.spawn(self._run(dispatch))

    def take_back(self, cancel: DispatchCancel) -> None:
        """The edge takes an order back: stop it if it is still the current one."""
        current = self.current
        if current is None or current.dispatch_id != cancel.dispatch_id:
            return
        if self._running is not None and not self._running.done():
            self._running.cancel()
            self.progress(current, "cancelled", 0.0, cancel.reason or "taken back by the edge")

    async def _run(self, dispatch: Dispatch) -> None:
        try:
            await self.execution.execute(dispatch)
        finally:
            if self.current is dispatch:
                self.current, self.mode, self.speed = None, "idle", 0.0

    def progress(self, dispatch: Dispatch, state: str, fraction: float, detail: str) -> None:
        """Report on the dispatch's subtask to the edge (reliably)."""
        report = Progress(
            robot_id=self.actor_id, subtask_id=dispatch.subtask.subtask_id,
            task_id=dispatch.subtask.task_id, state=state,  # type: ignore[arg-type]
            fraction=fraction, time=max(0.0, self.now()), dispatch_id=dispatch.dispatch_id,
            detail=detail)
        key = self.keys.robot_progress(self.actor_id)
        if self.edge_id is None:
            self.publish(key, report)
        else:
            self.send(key, report, to=self.edge_id)

    # ------------------------------------------------------------------ the body
    async def _follow_states(self) -> None:
        assert self.driver is not None
        async for state in self.driver.states():
            self.position = Position(x=state.x, y=state.y, z=self.position.z)
            self.heading = math.radians(90.0 - state.heading_deg)

    async def travel_to(self, target: Position, attempts: int = TRAVEL_ATTEMPTS) -> None:
        """Drive there through the driver; TravelFailed after `attempts` refusals, and
        RuntimeError when the vehicle is lost."""
        assert self.driver is not None
        outcome = None
        for _ in range(attempts):
            outcome = await self.driver.goto(Site(target.x, target.y), speed=self.spec.speed,
                                             tolerance=2.0)
            if outcome.ok:
                return
            if self.driver.failed.is_set():
                raise RuntimeError(f"vehicle lost: {self.driver.failure_reason}")
            await asyncio.sleep(0.2)
        assert outcome is not None
        raise TravelFailed(f"{outcome.status}: {outcome.reason}")

    def _idle_goal(self, waypoint: int) -> tuple[float, float, bool] | None:
        """Where an idle robot goes: (x, y, returning) — its base while the edge is silent,
        else the patrol's next waypoint; None: stay."""
        if self.edge_silent():
            x, y = self.spec.position[0], self.spec.position[1]
            if math.dist((x, y), (self.position.x, self.position.y)) < IDLE_TOLERANCE_M:
                return None
            return x, y, True
        if not self.patrol:
            return None
        x, y = self.patrol[waypoint % len(self.patrol)]
        return x, y, False

    async def _idle_loop(self) -> None:
        """While idle, go where `_idle_goal` says; a dispatch supersedes it, and so does a
        change of goal (the edge heard again, or lost)."""
        assert self.driver is not None
        waypoint = 0
        while not self.driver.failed.is_set():
            goal = None if self.current is not None else self._idle_goal(waypoint)
            if goal is None:
                if self.current is None:
                    self.mode, self.speed = "idle", 0.0
                await asyncio.sleep(0.2)
                continue
            x, y, returning = goal
            self.mode, self.speed = "moving", self.spec.speed
            trip = asyncio.ensure_future(self.driver.goto(
                Site(x, y), speed=self.spec.speed, tolerance=IDLE_TOLERANCE_M))
            while not trip.done():
                await asyncio.wait({trip}, timeout=0.2)
                if not trip.done() and self.current is None and self.edge_silent() != returning:
                    trip.cancel()  # the goal changed; the next goto supersedes this one
            if trip.cancelled():
                continue
            if trip.result().ok and not returning:
                waypoint += 1
            elif not trip.result().ok:
                await asyncio.sleep(0.2)

    # ------------------------------------------------------------------ the edge link
    def _on_edge_beat(self, sample: BusSample) -> None:
        """Our edge's heartbeat arrived (unless the link model drops it)."""
        if self.courier is None or self.courier.receive(sample, Heartbeat) is None:
            self._edge_heard = monotonic()

    def edge_silent(self) -> bool:
        """True when the link to our edge looks lost (see the module docstring)."""
        if self.edge_id is None:
            return False
        if self.courier is not None and self.courier.link_down(self.edge_id):
            return True
        heard = self._edge_heard
        return heard is not None and monotonic() - heard > self.edge_silence_s

    # ------------------------------------------------------------------ telemetry
    def state(self) -> RobotState:
        """The state sample published now."""
        return RobotState(
            robot_id=self.actor_id, group_id=self.spec.group, robot_type=self.spec.robot_type,
            position=self.position, time=max(0.0, self.now()), heading=self.heading,
            speed=self.speed, mode=self.mode,
            current_subtask=self.current.subtask.subtask_id if self.current else "",
            seq=self._seq)

    def publish_state(self) -> None:
        """Publish one RobotState sample."""
        self._seq += 1
        self.publish(self.keys.robot_state(self.actor_id), self.state())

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
        observations = await self.execution.look()
        self.last_seen = observations
        for observation in observations:
            feature_id = observation.attributes.get("feature_id", observation.observation_id)
            if self.reported.get(feature_id) != observation.feature_type:
                self.reported[feature_id] = observation.feature_type
                self.publish(self.keys.robot_observation(self.actor_id), observation)
        return observations

    def status_detail(self) -> dict[str, str]:
        return {"mode": self.mode, "completed": str(len(self.completed)), "group": self.spec.group}
