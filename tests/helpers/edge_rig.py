"""A rig for focused edge tests (not a test module): one `EdgeActor`, a scripted cloud,
fake robots that answer dispatches by a policy, and a probe session that plays the
members' sensors. Every actor has its own session on one in-memory network
(`actors.runtime.memory`); run the tests on the lockstep loop (`virtual_time` marker), so
the robots' delays and every wait cost no wall time and the order of events does not
depend on the machine's load.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from contextlib import asynccontextmanager
from typing import Any

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.parts import edge_actor
from ltlswarm.actors.edge.actor import EdgeActor
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.memory import MemoryBus, MemoryNetwork
from ltlswarm.actors.runtime.timebase import monotonic, wall_time
from ltlswarm.planners.edge.core import EdgeCore
from ltlswarm.protocols.codec import encode
from ltlswarm.protocols.messages import Dispatch, DispatchCancel, Position, Progress
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import RobotSpec
from ltlswarm.protocols.telemetry import Observation, RobotState

from helpers.edge_driver import StandInWorld
from helpers.mission_helpers import AnsweringOperator, ScriptedCloud
from helpers.world_helpers import domain

Policy = Callable[[Dispatch], tuple[str, str]]


def succeed(dispatch: Dispatch) -> tuple[str, str]:
    """Every subtask succeeds."""
    return "succeeded", ""


class FakeRobot(Actor):
    """A member that answers each dispatch after `delay` loop seconds (or `delay(dispatch)`)
    by `policy`, reliably to its edge, and publishes its state (at its base) every 0.1 s."""

    role = "robot"

    def __init__(self, spec: RobotSpec, setup: MissionSetup, policy: Policy,
                 delay: float | Callable[[Dispatch], float]) -> None:
        super().__init__(spec.robot_id, keys=setup.roster.keys, clock=setup.clock)
        self.spec, self.policy, self.delay = spec, policy, delay
        self.edge_id = setup.roster.edge_of(spec.group) or ""
        self.dispatches: list[Dispatch] = []
        self.cancels: list[DispatchCancel] = []
        self.world_says: Callable[[Dispatch], str] = lambda dispatch: ""

    async def on_start(self) -> None:
        self.listen(self.keys.dispatch_to(self.actor_id), Dispatch, DispatchCancel)
        self.every(0.1, self._state)

    def _state(self) -> None:
        self.publish(self.keys.robot_state(self.actor_id), RobotState(
            robot_id=self.actor_id, group_id=self.spec.group, robot_type=self.spec.robot_type,
            position=Position(x=100.0, y=100.0), time=max(0.0, self.now())))

    async def on_receive(self, envelope: Envelope) -> None:
        message = envelope.message
        if isinstance(message, DispatchCancel):
            self.cancels.append(message)
            return
        self.dispatches.append(message)
        self.spawn(self._answer(message))

    async def _answer(self, dispatch: Dispatch) -> None:
        await asyncio.sleep(self.delay(dispatch) if callable(self.delay) else self.delay)
        state, detail = self.policy(dispatch)
        if state == "succeeded" and not detail:  # the policy leaves it to the world
            detail = self.world_says(dispatch)
        self.send(self.keys.robot_progress(self.actor_id), Progress(
            robot_id=self.actor_id, subtask_id=dispatch.subtask.subtask_id,
            task_id=dispatch.subtask.task_id, state=state,  # type: ignore[arg-type]
            fraction=1.0 if state == "succeeded" else 0.0, time=max(0.0, self.now()),
            dispatch_id=dispatch.dispatch_id, detail=detail), to=self.edge_id)


class Rig:
    """Handles of a running rig: the edge actor and its core, the scripted cloud, the fake
    robots, the operator (if any), and `bus`, a session of the rig's own."""

    def __init__(self, setup: MissionSetup, bus: MemoryBus, edge: EdgeActor,
                 cloud: ScriptedCloud, robots: dict[str, FakeRobot],
                 operator: AnsweringOperator | None) -> None:
        self.setup, self.bus, self.edge, self.cloud = setup, bus, edge, cloud
        self.robots, self.operator = robots, operator
        self._seq = 0

    @property
    def core(self) -> EdgeCore:
        """The edge's decision core (its tasks, dispatcher, desk, analyzer)."""
        return self.edge.core

    def see(self, robot_id: str, feature_id: str, feature_type: str, x: float, y: float,
            confidence: float = 0.95) -> None:
        """Publish an observation as if `robot_id` saw the feature."""
        self._seq += 1
        observation = Observation(
            observation_id=f"o{self._seq}", robot_id=robot_id, feature_type=feature_type,
            kind=domain().feature_types[feature_type].kind, position=Position(x=x, y=y),
            time=max(0.0, self.setup.clock.now(wall_time())), confidence=confidence,
            attributes={"feature_id": feature_id})
        self.bus.put(self.setup.roster.keys.robot_observation(robot_id), encode(observation))

    def counts(self, module: str, trigger: str | None = None) -> int:
        """Invocations of `module` (woken by `trigger`, if given) whose ModuleTiming the
        edge sent the cloud."""
        return sum(1 for t in self.cloud.timings if t.actor_id == self.edge.actor_id
                   and t.module == module and trigger in (None, t.trigger))

    def dispatched(self) -> list[Dispatch]:
        """Every dispatch the robots received, in robot order."""
        return [d for robot in self.robots.values() for d in robot.dispatches]

    async def until(self, condition: Callable[[], bool], within: float = 10.0) -> None:
        """Wait until `condition()`, at most `within` loop seconds (virtual on the lockstep
        loop: `within * speedup` simulated seconds)."""
        deadline = monotonic() + within
        while not condition():
            if monotonic() > deadline:
                raise AssertionError("condition not met in time")
            await asyncio.sleep(0.05)


@asynccontextmanager
async def edge_rig(
    scenario: Any,
    *,
    policy: Policy = succeed,
    delay: float | Callable[[Dispatch], float] = 0.1,
    robots: tuple[str, ...] | None = None,
    operator: bool = True,
    speedup: float = 20.0,
    **setup_options: Any,
):
    """Run edge g1 with fake members, a scripted cloud and (optionally) an operator;
    `setup_options` go to `MissionSetup.load` (e.g. `llm_endpoint`, `llm_model`)."""
    setup_options.setdefault("solver_seconds", 2.0)  # small solves end at the optimum
    setup = MissionSetup.load(scenario, speedup=speedup, **setup_options)
    setup.restart_clock(wall_time())
    network = MemoryNetwork()
    edge = edge_actor(setup, setup.roster.edges[0], RendezvousPlan())
    cloud = ScriptedCloud(setup, assign_to=edge.group)
    members = robots if robots is not None else edge.core.member_ids
    fakes = {r: FakeRobot(setup.roster.robot(r), setup, policy, delay) for r in members}
    world = StandInWorld(edge.core)  # a scheme's last step done completes its task
    for fake in fakes.values():
        fake.world_says = world.says
    answering = AnsweringOperator(setup) if operator else None
    actors: list[Actor] = [cloud, edge, *fakes.values()] + ([answering] if answering else [])
    sessions = [network.session() for _ in actors]
    tasks = [asyncio.ensure_future(a.run(s)) for a, s in zip(actors, sessions, strict=True)]
    rig = Rig(setup, network.session(), edge, cloud, fakes, answering)
    try:
        await rig.until(lambda: len(edge.core.dispatcher.robots) == len(members), within=5.0)
        yield rig
    finally:
        for actor in actors:
            await actor.stop()
        outcomes = await asyncio.gather(*tasks, return_exceptions=True)
        for session in [*sessions, rig.bus]:
            await session.close()
    crashed = [o for o in outcomes if isinstance(o, Exception)]
    if crashed:
        raise AssertionError(f"an actor of the rig crashed: {crashed!r}")
