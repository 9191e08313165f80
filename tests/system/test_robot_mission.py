"""The robot actor against the world actor: moves through its driver, acts, explores,
reports, senses. On the in-memory bus and the lockstep loop: a flight costs no wall time."""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from dataclasses import dataclass

import pytest

from ltlswarm.actors.deploy.builder import roster_of
from ltlswarm.actors.deploy.vehicles import kinematic_body
from ltlswarm.actors.robot.actor import RobotActor
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.memory import MemoryNetwork
from ltlswarm.actors.runtime.timebase import monotonic, wall_time
from ltlswarm.actors.world.actor import WorldActor
from ltlswarm.planners.world import World, load_swarm
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, DispatchCancel, Position, Progress, Subtask
from ltlswarm.protocols.roster import Roster
from ltlswarm.protocols.telemetry import Observation

from helpers.mission_helpers import feature, small_scenario
from helpers.world_helpers import domain

pytestmark = pytest.mark.virtual_time
SPEEDUP = 40.0


class Listener(Actor):
    """Plays the robot's edge: takes its (reliable) progress and its observations."""

    role = "edge"

    def __init__(self, edge_id: str, keys, clock) -> None:  # type: ignore[no-untyped-def]
        super().__init__(edge_id, keys=keys, clock=clock)
        self.progress: list[Progress] = []
        self.observations: list[Observation] = []

    async def on_start(self) -> None:
        self.listen(self.keys.robot_progress(), Progress)
        self.listen(self.keys.robot_observation(), Observation)

    async def on_receive(self, envelope: Envelope) -> None:
        msg = envelope.message
        (self.progress if isinstance(msg, Progress) else self.observations).append(msg)


@dataclass
class Rig:
    world: World
    robot: RobotActor
    listener: Listener
    roster: Roster
    clock: SimClock

    def dispatch(self, subtask: Subtask, dispatch_id: str) -> Dispatch:
        """An order for the robot, to start now."""
        return Dispatch(dispatch_id=dispatch_id, robot_id=self.robot.actor_id, group_id="g1",
                        subtask=subtask, start_at=self.clock.now(wall_time()), issued_at=0.0)

    async def final(self, dispatch_id: str, within: float = 10.0) -> Progress:
        """The robot's final report on a dispatch (within `within` loop seconds)."""
        def finals() -> list[Progress]:
            return [p for p in self.listener.progress if p.dispatch_id == dispatch_id
                    and p.state in ("succeeded", "failed")]

        await until(lambda: bool(finals()), within, f"no final progress for {dispatch_id}")
        return finals()[0]


async def until(condition: Callable[[], bool], within: float, what: str) -> None:
    deadline = monotonic() + within
    while not condition():
        if monotonic() > deadline:
            raise AssertionError(what)
        await asyncio.sleep(0.05)


@asynccontextmanager
async def robot_rig(tmp_path) -> AsyncIterator[Rig]:  # type: ignore[no-untyped-def]
    """Robot g1_uav1 (a kinematic multirotor, 20 m/s) with the world and its edge's ear."""
    features = (
        feature("f001", "alkane_gas_flame", 120, 100)
        + feature("f002", "water", 200, 100)
        + feature("f003", "trapped_person", 300, 300)
    )
    path = small_scenario(tmp_path, features)
    swarm = load_swarm(tmp_path / "swarm.toml", domain())
    world = World.from_config(path, domain(), swarm=swarm)
    roster = roster_of(swarm, domain(), "robottest", SPEEDUP, state_hz=10.0,
                       speeds={"uav": 20.0, "dog": 10.0})
    clock = SimClock(wall_start=wall_time(), speedup=SPEEDUP)
    spec = roster.robot("g1_uav1")
    robot = RobotActor(
        spec, roster=roster, clock=clock,
        driver_config=kinematic_body(spec, SPEEDUP, roster.state_hz, aerial=True, legged=False),
        sense_period_s=2.0, accept_radius_m={"valve": 150.0}, exploration_budget_s=200.0)
    listener = Listener(roster.edge_of("g1") or "", roster.keys, clock)
    actors = [WorldActor(world, keys=roster.keys, clock=clock), robot, listener]
    network = MemoryNetwork()
    sessions = [network.session() for _ in actors]
    tasks = [asyncio.ensure_future(a.run(s)) for a, s in zip(actors, sessions, strict=True)]
    await until(lambda: bool(robot.subscribed and listener.subscribed), 2.0, "not started")
    try:
        yield Rig(world, robot, listener, roster, clock)
    finally:
        for actor in actors:
            await actor.stop()
        await asyncio.gather(*tasks)
        for session in sessions:
            await session.close()


async def test_spray_completes_the_task_in_the_world(tmp_path) -> None:
    """The robot flies to the flame, works, applies water: succeeded, the flame is out."""
    async with robot_rig(tmp_path) as rig:
        subtask = Subtask(subtask_id="f001.s.step_2", task_id="f001", skill="liquid_spray",
                          resource="water", duration=10.0, location=Position(x=120, y=100))
        rig.robot.accept(rig.dispatch(subtask, "d1"))
        final = await rig.final("d1")
        assert final.state == "succeeded" and final.detail == "completed"
        assert rig.world.feature_status()["f001"].state == "completed"
        position = rig.robot.position
        assert math.dist((position.x, position.y), (120, 100)) < 1.0
        assert "f001.s.step_2" in rig.robot.completed


async def test_a_lone_robot_on_a_joint_step_fails_and_refusals_fail(tmp_path) -> None:
    """The domain asks two inspectors: alone, the robot waits for a partner through the
    world's join window, then fails (never `succeeded`); a skill it lacks is refused."""
    async with robot_rig(tmp_path) as rig:
        look = Subtask(subtask_id="f003.s.step_1", task_id="f003", skill="inspection",
                       robot_count=2, duration=5.0, location=Position(x=300, y=300))
        rig.robot.accept(rig.dispatch(look, "d2"))
        final = await rig.final("d2", within=30.0)
        assert final.state == "failed" and "no partner joined g1_uav1 within 60 s" in final.detail
        waiting = [p for p in rig.listener.progress if p.dispatch_id == "d2"
                   and p.detail.startswith("waiting for partners")]
        assert waiting and waiting[0].state == "running"
        rescue = Subtask(subtask_id="f003.s.step_3", task_id="f003", skill="rescue",
                         duration=5.0, location=Position(x=300, y=300))
        rig.robot.accept(rig.dispatch(rescue, "d3"))
        final = await rig.final("d3")
        assert final.state == "failed" and "lacks skill rescue" in final.detail


async def test_a_robot_taken_off_a_joint_step_tells_the_world_it_left(tmp_path) -> None:
    """Waiting for its partner, the robot gets a new dispatch: the old one is cancelled and
    the world's join record no longer holds it (a partner arriving now would be alone)."""
    async with robot_rig(tmp_path) as rig:
        look = Subtask(subtask_id="f003.s.step_1", task_id="f003", skill="inspection",
                       robot_count=2, duration=5.0, location=Position(x=300, y=300))
        rig.robot.accept(rig.dispatch(look, "d6"))
        await until(lambda: any(p.dispatch_id == "d6" and p.detail.startswith("waiting for")
                                for p in rig.listener.progress), 20.0, "never waited")
        assert any(robots for robots in rig.world._joint.values())
        other = Subtask(subtask_id="f001.s.step_1", task_id="f001", skill="inspection",
                        robot_count=2, duration=5.0, location=Position(x=120, y=100))
        rig.robot.accept(rig.dispatch(other, "d7"))
        await until(lambda: "g1_uav1" not in rig.world._joint.get(
            ("f003", "inspection", ""), {}), 10.0, "still in the join record")
        cancelled = [p for p in rig.listener.progress if p.dispatch_id == "d6"]
        assert cancelled[-1].state == "cancelled"


async def test_exploration_finds_a_present_resource(tmp_path) -> None:
    """Searching for water around the flame finds f002 and names it."""
    async with robot_rig(tmp_path) as rig:
        search = Subtask(subtask_id="f001.s.explore_water", task_id="f001",
                         skill="local_exploration", kind="exploration", resource="water",
                         duration=60.0, location=Position(x=120, y=100))
        rig.robot.accept(rig.dispatch(search, "d4"))
        final = await rig.final("d4")
        assert final.state == "succeeded" and final.detail == "f002"


async def test_exploration_for_an_absent_resource_times_out(tmp_path) -> None:
    """No valve in the plant: the search ends with exploration_timeout."""
    async with robot_rig(tmp_path) as rig:
        search = Subtask(subtask_id="f001.s.explore_valve", task_id="f001",
                         skill="local_exploration", kind="exploration", resource="valve",
                         duration=60.0, location=Position(x=120, y=100))
        rig.robot.accept(rig.dispatch(search, "d5"))
        final = await rig.final("d5", within=20.0)
        assert final.state == "failed" and final.detail.startswith("exploration_timeout")


async def test_periodic_sensing_reports_each_feature_once(tmp_path) -> None:
    """Parked next to the flame, the robot reports the flame and the water once each."""
    async with robot_rig(tmp_path) as rig:
        await rig.robot.travel_to(Position(x=150, y=100))
        await asyncio.sleep(0.4)  # 16 simulated seconds parked: 8 sensing periods
        ids = [o.attributes["feature_id"] for o in rig.listener.observations]
        assert sorted(set(ids)) == ["f001", "f002"] and len(ids) == len(set(ids))


async def test_an_order_taken_back_stops_and_reports_cancelled(tmp_path) -> None:
    """DispatchCancel for the current order: the robot stops it (no world action) and
    reports it cancelled with the reason; one for an order it no longer has changes
    nothing."""
    async with robot_rig(tmp_path) as rig:
        robot = rig.robot
        far = Subtask(subtask_id="f003.s.step_3", task_id="f003", skill="inspection",
                      duration=5.0, location=Position(x=300, y=300))
        robot.accept(rig.dispatch(far, "d7"))
        await asyncio.sleep(0.2)
        robot.take_back(DispatchCancel(dispatch_id="d6", robot_id="g1_uav1", group_id="g1"))
        assert robot.current is not None and robot.current.dispatch_id == "d7"  # not that one
        robot.take_back(DispatchCancel(dispatch_id="d7", robot_id="g1_uav1", group_id="g1",
                                       reason="recalled: f003.s.step_2 re-planned"))
        await until(lambda: robot.current is None, 5.0, "the order was not stopped")
        assert robot.mode == "idle"
        await asyncio.sleep(0.3)
        mine = [p for p in rig.listener.progress if p.dispatch_id == "d7"]
        assert mine[-1].state == "cancelled" and mine[-1].detail.startswith("recalled")
        assert "f003.s.step_3" not in robot.completed
        assert not [a for a in rig.world.applications() if a.feature_id == "f003"]
