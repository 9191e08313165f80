"""The robot actor: publishes its state at 10 Hz and executes dispatched subtasks.

Extension points for later capabilities (drivers, perception):
- `execute(dispatch)` performs one subtask and reports `Progress`; the default is a plain
  kinematic body (fly/drive straight to the subtask's location at cruise speed, then work
  for the subtask's duration). A driver-backed robot overrides it.
- `state()` builds the published `RobotState`; `report_observation(...)` publishes a
  perceived feature.
- `Progress` goes to the group's edge reliably (`Actor.send`); `edge_silent()` says when
  the edge has not been heard (no heartbeat for `edge_silence_s` wall seconds, or our
  outbox to it unanswered): the robot should then return to its base (a rendezvous).
"""

from __future__ import annotations

import asyncio
import math
import time

from ltlswarm.actors.base import Actor, Envelope
from ltlswarm.actors.bus import BusSample
from ltlswarm.actors.swarm_config import RobotSpec, SwarmConfig
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, DispatchCancel, Position, Progress
from ltlswarm.protocols.schema import Message
from ltlswarm.protocols.telemetry import Heartbeat, Observation, RobotMode, RobotState


class RobotActor(Actor):
    """One robot of the swarm (kinematic body by default)."""

    role = "robot"

    def __init__(self, spec: RobotSpec, *, config: SwarmConfig, clock: SimClock) -> None:
        super().__init__(spec.robot_id, keys=config.keys, clock=clock)
        self.spec = spec
        self.config = config
        self.position = Position(x=spec.position[0], y=spec.position[1], z=spec.position[2])
        self.heading = 0.0
        self.speed = 0.0
        self.mode: RobotMode = "idle"
        self.current: Dispatch | None = None
        self.completed: list[str] = []  # subtask ids finished, in order
        self._seq = 0
        self._execution: asyncio.Task[None] | None = None
        edges = [e.edge_id for e in config.edges if e.group == spec.group]
        self.edge_id = edges[0] if edges else None  # Progress goes to it reliably
        self.edge_silence_s = 3.0  # wall seconds without the edge's heartbeat: link lost
        self._edge_heard: float | None = None  # wall monotonic time of its last heartbeat

    async def on_start(self) -> None:
        self.listen(self.keys.dispatch_to(self.actor_id), Dispatch, DispatchCancel)
        if self.edge_id is not None:  # only the arrival matters: no decode, no inbox
            beats = self.keys.heartbeat("edge", self.edge_id)
            self._declared.append(self.bus.subscribe(beats, self._on_edge_beat))
        self.every(1.0 / self.config.state_hz, self.publish_state)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, Dispatch) and msg.robot_id == self.actor_id:
            self.accept(msg)
        elif isinstance(msg, DispatchCancel) and msg.robot_id == self.actor_id:
            self.take_back(msg)
        return None

    def take_back(self, cancel: DispatchCancel) -> None:
        """The edge takes an order back: stop it if it is still the current one (a later
        order has replaced it otherwise) and report it cancelled."""
        current = self.current
        if current is None or current.dispatch_id != cancel.dispatch_id:
            return
        if self._execution is not None and not self._execution.done():
            self._execution.cancel()
            self._progress(current, "cancelled", 0.0, cancel.reason or "taken back by the edge")

    def _on_edge_beat(self, sample: BusSample) -> None:
        """Our edge's heartbeat arrived (unless the link model drops it)."""
        if self.courier is None or self.courier.receive(sample, Heartbeat) is None:
            self._edge_heard = time.monotonic()

    def edge_silent(self) -> bool:
        """True when the link to our edge looks lost (see the module docstring)."""
        if self.edge_id is None:
            return False
        if self.courier is not None and self.courier.link_down(self.edge_id):
            return True
        heard = self._edge_heard
        return heard is not None and time.monotonic() - heard > self.edge_silence_s

    def accept(self, dispatch: Dispatch) -> None:
        """Take a new order; a running one is cancelled and reported as such."""
        if self._execution is not None and not self._execution.done():
            self._execution.cancel()
            if self.current is not None:
                self._progress(self.current, "cancelled", 0.0, "superseded by a new dispatch")
        self.current = dispatch
        self._execution = self.spawn(self._run_dispatch(dispatch))

    async def _run_dispatch(self, dispatch: Dispatch) -> None:
        try:
            await self.execute(dispatch)
        finally:
            if self.current is dispatch:
                self.current, self.mode, self.speed = None, "idle", 0.0

    async def execute(self, dispatch: Dispatch) -> None:
        """Perform one subtask, publishing Progress (override for real drivers)."""
        subtask = dispatch.subtask
        wait = self.clock.wall_delay(dispatch.start_at - self.now())
        self._progress(dispatch, "pending", 0.0, "")
        await asyncio.sleep(wait)
        if subtask.location is not None:
            self.mode, self.speed = "moving", self.spec.speed
            await self._travel_to(subtask.location)
        self.mode, self.speed = "working", 0.0
        started = self.now()
        while (elapsed := self.now() - started) < subtask.duration:
            self._progress(dispatch, "running", min(1.0, elapsed / subtask.duration), "")
            await asyncio.sleep(min(1.0, self.clock.wall_delay(subtask.duration - elapsed)))
        self.completed.append(subtask.subtask_id)
        self._progress(dispatch, "succeeded", 1.0, "")

    async def _travel_to(self, target: Position) -> None:
        step_wall = 1.0 / self.config.state_hz
        last = time.monotonic()
        while True:
            await asyncio.sleep(step_wall)
            now = time.monotonic()
            step = self.spec.speed * self.clock.sim_duration(now - last)
            last = now
            dx, dy, dz = (
                target.x - self.position.x,
                target.y - self.position.y,
                target.z - self.position.z,
            )
            distance = math.sqrt(dx * dx + dy * dy + dz * dz)
            if distance <= step or distance == 0.0:
                self.position = target
                return
            self.heading = math.atan2(dy, dx)
            ratio = step / distance
            self.position = Position(
                x=self.position.x + dx * ratio,
                y=self.position.y + dy * ratio,
                z=self.position.z + dz * ratio,
            )

    def state(self) -> RobotState:
        """The state sample published now."""
        return RobotState(
            robot_id=self.actor_id,
            group_id=self.spec.group,
            robot_type=self.spec.robot_type,
            position=self.position,
            time=max(0.0, self.now()),
            heading=self.heading,
            speed=self.speed,
            mode=self.mode,
            current_subtask=self.current.subtask.subtask_id if self.current else "",
            seq=self._seq,
        )

    def publish_state(self) -> None:
        """Publish one RobotState sample."""
        self._seq += 1
        self.publish(self.keys.robot_state(self.actor_id), self.state())

    def report_observation(self, observation: Observation) -> None:
        """Publish a perceived feature."""
        self.publish(self.keys.robot_observation(self.actor_id), observation)

    def status_detail(self) -> dict[str, str]:
        return {"mode": self.mode, "completed": str(len(self.completed)), "group": self.spec.group}

    def _progress(self, dispatch: Dispatch, state, fraction: float, detail: str) -> None:
        key = self.keys.robot_progress(self.actor_id)
        report = Progress(
            robot_id=self.actor_id,
            subtask_id=dispatch.subtask.subtask_id,
            task_id=dispatch.subtask.task_id,
            state=state,
            fraction=fraction,
            time=max(0.0, self.now()),
            dispatch_id=dispatch.dispatch_id,
            detail=detail,
        )
        if self.edge_id is None:
            self.publish(key, report)
        else:
            self.send(key, report, to=self.edge_id)
