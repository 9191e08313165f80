"""The world actor: sensing and effects over rpc/world, bad requests answered, not crashing."""

from __future__ import annotations

import asyncio

import pytest

from ltlswarm.actors.runtime.actor import Actor, RequestError
from ltlswarm.actors.runtime.memory import MemoryBus
from ltlswarm.actors.runtime.timebase import wall_time
from ltlswarm.actors.world.actor import WorldActor
from ltlswarm.planners.world import World
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import Position
from ltlswarm.protocols.mission import ApplyReply, ApplyRequest, SenseReply, SenseRequest

from helpers.mission_helpers import feature, small_scenario
from helpers.world_helpers import domain

KEYS = KeySpace("worldtest")
pytestmark = pytest.mark.virtual_time


class Asker(Actor):
    """A bare actor that sends requests."""


@pytest.fixture
async def running(tmp_path):
    features = feature("f001", "alkane_gas_flame", 100, 100) + feature("f002", "water", 110, 100)
    world = World.from_config(small_scenario(tmp_path, features), domain())
    clock = SimClock(wall_start=wall_time(), speedup=20.0)
    bus = MemoryBus()
    actor = WorldActor(world, keys=KEYS, clock=clock)
    asker = Asker("asker", keys=KEYS, clock=clock)
    tasks = [asyncio.ensure_future(actor.run(bus)), asyncio.ensure_future(asker.run(bus))]
    await asyncio.sleep(0.3)
    yield actor, asker, clock
    await actor.stop()
    await asker.stop()
    await asyncio.gather(*tasks)
    await bus.close()


async def test_sense_returns_what_is_in_range(running) -> None:
    """A multirotor next to the flame sees the flame and the water; far away nothing."""
    _actor, asker, _clock = running
    near = SenseRequest(
        robot_id="g1_uav1", robot_type="uav", position=Position(x=95, y=100), time=1.0
    )
    reply = await asker.request(KEYS.rpc("world"), near, expect=SenseReply)
    seen = {o.attributes["feature_id"] for o in reply.observations}
    assert seen == {"f001", "f002"}
    far = SenseRequest(
        robot_id="g1_uav1", robot_type="uav", position=Position(x=390, y=390), time=1.0
    )
    assert (await asker.request(KEYS.rpc("world"), far, expect=SenseReply)).observations == ()


async def test_apply_completes_the_flame_with_water(running) -> None:
    """Spraying water on the gas flame from close by completes it; from far away it fails."""
    actor, asker, _clock = running
    far = ApplyRequest(
        request_id="a1",
        robot_id="g1_uav1",
        skill="liquid_spray",
        feature_id="f001",
        position=Position(x=300, y=300),
        time=1.0,
        resource="water",
    )
    reply = await asker.request(KEYS.rpc("world"), far, expect=ApplyReply)
    assert not reply.ok and "action range" in reply.cause
    close = ApplyRequest(
        request_id="a2",
        robot_id="g1_uav1",
        skill="liquid_spray",
        feature_id="f001",
        position=Position(x=100, y=105),
        time=1.0,
        resource="water",
    )
    reply = await asker.request(KEYS.rpc("world"), close, expect=ApplyReply)
    assert reply.ok and reply.completed
    assert actor.world.feature_status()["f001"].state == "completed"


async def test_bad_requests_get_an_error_and_the_world_carries_on(running) -> None:
    """An unknown platform is refused with a reason; the next request is served."""
    actor, asker, _clock = running
    bad = SenseRequest(robot_id="x", robot_type="submarine", position=Position(x=0, y=0), time=1.0)
    with pytest.raises(RequestError) as error:
        await asker.request(KEYS.rpc("world"), bad, expect=SenseReply)
    assert "submarine" in str(error.value)
    unknown = ApplyRequest(
        request_id="a3",
        robot_id="g1_uav1",
        skill="liquid_spray",
        feature_id="nope",
        position=Position(x=0, y=0),
        time=1.0,
    )
    reply = await asker.request(KEYS.rpc("world"), unknown, expect=ApplyReply)
    assert not reply.ok and "unknown feature" in reply.cause
    assert actor.senses == 1 and actor.applies == 1


async def test_the_world_steps_its_discovery_schedule(running) -> None:
    """Appearances are recorded as mission time passes."""
    actor, _asker, _clock = running
    assert {a.feature_id for a in actor.appearances} == {"f001", "f002"}
