"""The mission robot against the world actor: acts, explores, reports, senses."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from ltlswarm.actors.mission_robot import MissionRobot
from ltlswarm.actors.mission_runtime import shared_config
from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.actors.world.actor import WorldActor
from ltlswarm.planners.world import World, load_swarm
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.messages import Dispatch, Position, Progress, Subtask
from ltlswarm.protocols.telemetry import Observation

from helpers.mission_helpers import feature, small_scenario
from helpers.world_helpers import domain


class Listener(Actor):
    """Collects progress and observations."""

    def __init__(self, keys, clock) -> None:
        super().__init__("listener", keys=keys, clock=clock)
        self.progress: list[Progress] = []
        self.observations: list[Observation] = []

    async def on_start(self) -> None:
        self.listen(self.keys.robot_progress(), Progress)
        self.listen(self.keys.robot_observation(), Observation)

    async def on_receive(self, envelope: Envelope):
        msg = envelope.message
        (self.progress if isinstance(msg, Progress) else self.observations).append(msg)


@pytest.fixture
async def rig(tmp_path):
    features = (
        feature("f001", "alkane_gas_flame", 120, 100)
        + feature("f002", "water", 200, 100)
        + feature("f003", "trapped_person", 300, 300)
    )
    path = small_scenario(tmp_path, features)
    swarm = load_swarm(tmp_path / "swarm.toml", domain())
    world = World.from_config(path, domain(), swarm=swarm)
    config = shared_config(
        swarm, domain(), "robottest", 40.0, state_hz=10.0, speeds={"uav": 20.0, "dog": 10.0}
    )
    clock = SimClock(wall_start=time.time(), speedup=40.0)
    bus = await ZenohBus.open(loopback_peer())
    spec = next(r for r in config.robots if r.robot_id == "g1_uav1")
    robot = MissionRobot(
        spec,
        config=config,
        clock=clock,
        sense_period_s=2.0,
        accept_radius_m={"valve": 150.0},
        exploration_budget_s=200.0,
    )
    actors = [WorldActor(world, keys=config.keys, clock=clock), robot, Listener(config.keys, clock)]
    tasks = [asyncio.ensure_future(a.run(bus)) for a in actors]
    await asyncio.sleep(0.3)
    yield world, robot, actors[2], config, clock
    for actor in actors:
        await actor.stop()
    await asyncio.gather(*tasks)
    await bus.close()


def dispatch(config, clock, subtask: Subtask, dispatch_id: str) -> Dispatch:
    return Dispatch(
        dispatch_id=dispatch_id,
        robot_id="g1_uav1",
        group_id="g1",
        subtask=subtask,
        start_at=clock.now(time.time()),
        issued_at=0.0,
    )


async def wait_for(listener: Listener, dispatch_id: str, wall: float = 10.0) -> Progress:
    deadline = time.monotonic() + wall
    while time.monotonic() < deadline:
        final = [
            p
            for p in listener.progress
            if p.dispatch_id == dispatch_id and p.state in ("succeeded", "failed")
        ]
        if final:
            return final[0]
        await asyncio.sleep(0.05)
    raise AssertionError(f"no final progress for {dispatch_id}")


async def test_spray_completes_the_task_in_the_world(rig) -> None:
    """The robot flies to the flame, works, applies water: succeeded, the flame is out."""
    world, robot, listener, config, clock = rig
    subtask = Subtask(
        subtask_id="f001.s.step_2",
        task_id="f001",
        skill="liquid_spray",
        resource="water",
        duration=10.0,
        location=Position(x=120, y=100),
    )
    robot.accept(dispatch(config, clock, subtask, "d1"))
    final = await wait_for(listener, "d1")
    assert final.state == "succeeded" and final.detail == "completed"
    assert world.feature_status()["f001"].state == "completed"
    assert math.dist((robot.position.x, robot.position.y), (120, 100)) < 1.0


async def test_preparatory_skills_succeed_and_refusals_fail(rig) -> None:
    """Inspection has no effect rule but is done; a skill the robot lacks is refused."""
    _world, robot, listener, config, clock = rig
    look = Subtask(
        subtask_id="f003.s.step_1",
        task_id="f003",
        skill="inspection",
        robot_count=2,
        duration=5.0,
        location=Position(x=300, y=300),
    )
    robot.accept(dispatch(config, clock, look, "d2"))
    assert (await wait_for(listener, "d2")).state == "succeeded"
    rescue = Subtask(
        subtask_id="f003.s.step_3",
        task_id="f003",
        skill="rescue",
        duration=5.0,
        location=Position(x=300, y=300),
    )
    robot.accept(dispatch(config, clock, rescue, "d3"))
    final = await wait_for(listener, "d3")
    assert final.state == "failed" and "lacks skill rescue" in final.detail


async def test_exploration_finds_a_present_resource(rig) -> None:
    """Searching for water around the flame finds f002 and names it."""
    _world, robot, listener, config, clock = rig
    search = Subtask(
        subtask_id="f001.s.explore_water",
        task_id="f001",
        skill="local_exploration",
        resource="water",
        duration=60.0,
        location=Position(x=120, y=100),
    )
    robot.accept(dispatch(config, clock, search, "d4"))
    final = await wait_for(listener, "d4")
    assert final.state == "succeeded" and final.detail == "f002"


async def test_exploration_for_an_absent_resource_times_out(rig) -> None:
    """No valve in the plant: the search ends with exploration_timeout."""
    _world, robot, listener, config, clock = rig
    search = Subtask(
        subtask_id="f001.s.explore_valve",
        task_id="f001",
        skill="local_exploration",
        resource="valve",
        duration=60.0,
        location=Position(x=120, y=100),
    )
    robot.accept(dispatch(config, clock, search, "d5"))
    final = await wait_for(listener, "d5", wall=20.0)
    assert final.state == "failed" and final.detail.startswith("exploration_timeout")


async def test_periodic_sensing_reports_each_feature_once(rig) -> None:
    """Parked next to the flame, the robot reports the flame and the water once each."""
    _world, robot, listener, _config, _clock = rig
    robot.position = Position(x=150, y=100)
    await asyncio.sleep(0.4)
    ids = [o.attributes["feature_id"] for o in listener.observations]
    assert sorted(set(ids)) == ["f001", "f002"] and len(ids) == len(set(ids))


async def test_an_order_taken_back_stops_and_reports_cancelled(rig) -> None:
    """DispatchCancel for the current order: the robot stops it (no world action) and
    reports it cancelled with the reason; one for an order it no longer has changes
    nothing."""
    from ltlswarm.protocols.messages import DispatchCancel

    _world, robot, listener, config, clock = rig
    far = Subtask(subtask_id="f003.s.step_3", task_id="f003", skill="inspection",
                  duration=5.0, location=Position(x=300, y=300))
    robot.accept(dispatch(config, clock, far, "d7"))
    await asyncio.sleep(0.2)
    robot.take_back(DispatchCancel(dispatch_id="d6", robot_id="g1_uav1", group_id="g1"))
    assert robot.current is not None and robot.current.dispatch_id == "d7"  # not that one
    robot.take_back(DispatchCancel(dispatch_id="d7", robot_id="g1_uav1", group_id="g1",
                                   reason="recalled: f003.s.step_2 re-planned"))
    deadline = time.monotonic() + 5.0
    while robot.current is not None and time.monotonic() < deadline:
        await asyncio.sleep(0.05)
    assert robot.current is None and robot.mode == "idle"
    await asyncio.sleep(0.3)
    mine = [p for p in listener.progress if p.dispatch_id == "d7"]
    assert mine[-1].state == "cancelled" and mine[-1].detail.startswith("recalled")
    assert "f003.s.step_3" not in robot.completed
