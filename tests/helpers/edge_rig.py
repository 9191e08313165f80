"""A rig for focused edge tests (not a test module): one MissionEdge, a scripted cloud,
fake robots that answer dispatches by a policy, and a probe that plays the members'
sensors. Everything on one loopback peer session."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from contextlib import asynccontextmanager
from typing import Any

from ltlswarm.actors.mission_runtime import MissionSetup
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, loopback_peer
from ltlswarm.protocols.messages import Dispatch, DispatchCancel, Position, Progress
from ltlswarm.protocols.telemetry import Observation

from helpers.mission_helpers import AnsweringOperator, ScriptedCloud
from helpers.world_helpers import domain

Policy = Callable[[Dispatch], tuple[str, str]]


def succeed(dispatch: Dispatch) -> tuple[str, str]:
    """Every subtask succeeds."""
    return "succeeded", ""


class FakeRobot(Actor):
    """A member that answers each dispatch after `delay` wall seconds (or `delay(dispatch)`)
    by `policy`."""

    role = "robot"

    def __init__(self, robot_id: str, setup: MissionSetup, policy: Policy,
                 delay: float | Callable[[Dispatch], float]) -> None:
        super().__init__(robot_id, keys=setup.config.keys, clock=setup.clock)
        self.policy, self.delay = policy, delay
        self.dispatches: list[Dispatch] = []
        self.cancels: list[DispatchCancel] = []

    async def on_start(self) -> None:
        self.listen(self.keys.dispatch_to(self.actor_id), Dispatch, DispatchCancel)
        self.every(0.1, self._state)

    def _state(self) -> None:
        from ltlswarm.protocols.telemetry import RobotState

        robot_type = self.actor_id.split("_")[1].rstrip("0123456789")
        self.publish(
            self.keys.robot_state(self.actor_id),
            RobotState(
                robot_id=self.actor_id,
                group_id=self.actor_id.split("_")[0],
                robot_type=robot_type,
                position=Position(x=100.0, y=100.0),
                time=max(0.0, self.now()),
            ),
        )

    async def on_receive(self, envelope: Envelope) -> None:
        dispatch = envelope.message
        if isinstance(dispatch, DispatchCancel):
            self.cancels.append(dispatch)
            return
        self.dispatches.append(dispatch)
        self.spawn(self._answer(dispatch))

    async def _answer(self, dispatch: Dispatch) -> None:
        await asyncio.sleep(self.delay(dispatch) if callable(self.delay) else self.delay)
        state, detail = self.policy(dispatch)
        self.publish(
            self.keys.robot_progress(self.actor_id),
            Progress(
                robot_id=self.actor_id,
                subtask_id=dispatch.subtask.subtask_id,
                task_id=dispatch.subtask.task_id,
                state=state,  # type: ignore[arg-type]
                fraction=1.0 if state == "succeeded" else 0.0,
                time=max(0.0, self.now()),
                dispatch_id=dispatch.dispatch_id,
                detail=detail,
            ),
        )


class Rig:
    """Handles of a running rig."""

    def __init__(
        self,
        setup: MissionSetup,
        bus: Bus,
        edge: Any,
        cloud: ScriptedCloud,
        robots: dict[str, FakeRobot],
        operator: AnsweringOperator | None,
    ) -> None:
        self.setup, self.bus, self.edge, self.cloud = setup, bus, edge, cloud
        self.robots, self.operator = robots, operator
        self._seq = 0

    def see(
        self,
        robot_id: str,
        feature_id: str,
        feature_type: str,
        x: float,
        y: float,
        confidence: float = 0.95,
    ) -> None:
        """Publish an observation as if `robot_id` saw the feature."""
        from ltlswarm.protocols.codec import encode

        self._seq += 1
        kind = domain().feature_types[feature_type].kind
        obs = Observation(
            observation_id=f"o{self._seq}",
            robot_id=robot_id,
            feature_type=feature_type,
            kind=kind,
            position=Position(x=x, y=y),
            time=max(0.0, self.setup.clock.now(time.time())),
            confidence=confidence,
            attributes={"feature_id": feature_id},
        )
        self.bus.put(self.setup.config.keys.robot_observation(robot_id), encode(obs))

    def counts(self, module: str, trigger: str | None = None) -> int:
        """Invocations of `module` (by `trigger`, if given) the edge counted."""
        if trigger is None:
            return self.edge.modules.counts[module]
        return self.edge.modules.by_trigger[(module, trigger)]

    def triggers(self) -> dict[tuple[str, str], int]:
        return dict(self.edge.modules.by_trigger)

    async def until(self, condition: Callable[[], bool], wall: float = 10.0) -> None:
        deadline = time.monotonic() + wall
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError("condition not met in time")
            await asyncio.sleep(0.05)


@asynccontextmanager
async def edge_rig(
    scenario,
    *,
    policy: Policy = succeed,
    delay: float | Callable[[Dispatch], float] = 0.1,
    robots: tuple[str, ...] | None = None,
    operator: bool = True,
    speedup: float = 20.0,
):
    """Run edge g1 with fake members, a scripted cloud and (optionally) an operator."""
    setup = MissionSetup.load(scenario, speedup=speedup)
    setup.restart_clock(time.time())
    bus = await ZenohBus.open(loopback_peer())
    edge = setup.edge(setup.config.edges[0])
    cloud = ScriptedCloud(setup, assign_to="g1")
    members = robots if robots is not None else edge.member_ids
    fakes = {r: FakeRobot(r, setup, policy, delay) for r in members}
    answering = AnsweringOperator(setup) if operator else None
    actors: list[Actor] = [cloud, edge, *fakes.values()] + ([answering] if answering else [])
    tasks = [asyncio.ensure_future(a.run(bus)) for a in actors]
    rig = Rig(setup, bus, edge, cloud, fakes, answering)
    try:
        await rig.until(lambda: len(edge.dispatcher.robots) == len(members), wall=5.0)
        yield rig
    finally:
        for actor in actors:
            await actor.stop()
        await asyncio.gather(*tasks, return_exceptions=True)
        await bus.close()
