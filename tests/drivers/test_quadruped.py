"""Quadruped bridge: codec, robot model, simulated server and driver."""

from __future__ import annotations

import asyncio
import math
import random
import struct
import time

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.drivers.base import OutcomeStatus, Site
from ltlswarm.drivers.quadruped.codec import (
    MAX_FRAME,
    FrameDecoder,
    FrameTooLarge,
    Limits,
    ProtocolError,
    decode_body,
    encode_frame,
    parse_request,
)
from ltlswarm.drivers.quadruped.driver import QuadrupedDriver
from ltlswarm.drivers.quadruped.robot import QuadrupedRobot, Refused
from ltlswarm.drivers.quadruped.server import QuadrupedServer

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)


class BridgeClient:
    """A raw bridge client: send maps or bytes, read replies."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer = reader, writer
        self.decoder = FrameDecoder()
        self.pending: list[dict] = []

    @classmethod
    async def open(cls, port: int) -> BridgeClient:
        return cls(*await asyncio.open_connection("127.0.0.1", port))

    async def reply(self, timeout: float = 2.0) -> dict:
        while not self.pending:
            data = await asyncio.wait_for(self.reader.read(65536), timeout)
            if not data:
                raise ConnectionError("closed")
            self.pending += [decode_body(body) for body in self.decoder.feed(data)]
        return self.pending.pop(0)

    async def call(self, cmd: str, request_id: int = 1, **args) -> dict:
        self.writer.write(encode_frame({"id": request_id, "cmd": cmd, "args": args}))
        return await self.reply()

    def close(self) -> None:
        self.writer.close()


# -- codec ---------------------------------------------------------------------------------
def test_frames_roundtrip_in_any_chunking() -> None:
    """Frames split at every byte boundary decode to the same objects in order."""
    objects = [{"id": i, "cmd": "move", "args": {"vx": i / 10}} for i in range(5)]
    stream = b"".join(encode_frame(obj) for obj in objects)
    for cut in range(1, len(stream)):
        decoder = FrameDecoder()
        bodies = decoder.feed(stream[:cut]) + decoder.feed(stream[cut:])
        assert [decode_body(b) for b in bodies] == objects


def test_oversized_frame_length_is_fatal() -> None:
    """A length prefix above MAX_FRAME raises FrameTooLarge (stream cannot resync)."""
    with pytest.raises(FrameTooLarge):
        FrameDecoder().feed(struct.pack(">I", MAX_FRAME + 1))


@pytest.mark.parametrize(("request_obj", "message"), [
    ([1, 2], "must be a map"),
    ({"id": 1}, "'cmd'"),
    ({"id": "x", "cmd": "stop"}, "id must be an integer"),
    ({"id": 1, "cmd": "jump"}, "unknown command 'jump'"),
    ({"id": 1, "cmd": "move", "args": {"vx": 2.5}}, "out of range"),
    ({"id": 1, "cmd": "move", "args": {"vx": float("nan")}}, "finite"),
    ({"id": 1, "cmd": "move", "args": {"vx": "fast"}}, "must be a number"),
    ({"id": 1, "cmd": "move", "args": {"vx": True}}, "must be a number"),
    ({"id": 1, "cmd": "move", "args": {"speed": 1}}, "unknown arguments"),
    ({"id": 1, "cmd": "move", "args": [1]}, "'args' must be a map"),
    ({"id": 1, "cmd": "stop", "args": {"vx": 1}}, "unknown arguments"),
    ({"id": 1, "cmd": "operate", "args": {"seconds": 1}}, "'target' needs a name"),
    ({"id": 1, "cmd": "operate", "args": {"target": ""}}, "'target' needs a name"),
    ({"id": 1, "cmd": "operate", "args": {"target": "g" * 65}}, "'target' needs a name"),
    ({"id": 1, "cmd": "tool", "args": {"name": "pump", "seconds": -1}}, "out of range"),
    ({"id": 1, "cmd": "tool", "args": {"seconds": 1}}, "'name' needs a name"),
    ({"id": 1, "cmd": "rescue", "args": {"seconds": 1}}, "unknown command 'rescue'"),
    ({"id": 1, "cmd": "fix", "args": {"seconds": 1}}, "unknown command 'fix'"),
])
def test_malformed_requests_refused_with_reason(request_obj: object, message: str) -> None:
    """Each malformed or out-of-range request names its problem."""
    with pytest.raises(ProtocolError, match=message):
        parse_request(request_obj)


@given(st.binary(max_size=300))
@settings(max_examples=200, deadline=None)
def test_decoder_never_raises_anything_but_protocol_errors(data: bytes) -> None:
    """Arbitrary bytes: the decoder and parser either succeed or raise ProtocolError."""
    decoder = FrameDecoder()
    try:
        for body in decoder.feed(data):
            parse_request(decode_body(body))
    except ProtocolError:
        pass


# -- robot model -----------------------------------------------------------------------------
def test_watchdog_stops_half_a_second_after_last_move() -> None:
    """A move is honoured for 0.5 s (wall clock) and then the command is zeroed."""
    robot = QuadrupedRobot()
    robot.stand_up()
    robot.step(1.5, 0.0)
    robot.command_move(1.0, 0.0, 0.0, now=10.0)
    robot.step(0.1, 10.4)
    assert robot.command == (1.0, 0.0, 0.0)
    robot.step(0.1, 10.51)
    assert robot.command == (0.0, 0.0, 0.0) and robot.watchdog_stops == 1


def test_robot_refuses_moves_lying_down_and_skills_while_moving() -> None:
    """Moves need standing; skills need standing still."""
    robot = QuadrupedRobot()
    with pytest.raises(Refused, match="lying"):
        robot.command_move(0.5, 0, 0, now=0.0)
    robot.balance_stand()
    robot.step(1.5, 0.0)
    robot.command_move(0.5, 0, 0, now=0.0)
    with pytest.raises(Refused, match="moving"):
        robot.start_skill("tool:pump", 5)
    with pytest.raises(Refused, match="moving"):
        robot.stand_down()


def test_kinematics_follow_body_velocity_with_acceleration_limit() -> None:
    """Facing north, vx drives north; speed ramps at the acceleration limit."""
    robot = QuadrupedRobot(yaw=math.pi / 2)
    robot.stand_up()
    robot.step(1.5, 0.0)
    robot.command_move(2.0, 0.0, 0.0, now=0.0)
    robot.step(0.25, 0.0)
    assert math.isclose(robot.velocity[0], 1.0)  # 4 m/s² × 0.25 s
    for _ in range(20):
        robot.step(0.1, 0.0)
    assert robot.velocity[0] == 2.0
    assert abs(robot.x) < 1e-9 and robot.y > 4.0


# -- server + driver ----------------------------------------------------------------------
async def test_server_refuses_bad_requests_and_stays_up(quadruped: QuadrupedServer) -> None:
    """Malformed/out-of-range requests get ok=false + reason; the same connection still works."""
    client = await BridgeClient.open(quadruped.port)
    reply = await client.call("move", vx=9.0)
    assert reply["ok"] is False and "out of range" in reply["reason"]
    client.writer.write(struct.pack(">I", 3) + b"\xc1\xc1\xc1")  # not msgpack
    reply = await client.reply()
    assert reply["ok"] is False and "msgpack" in reply["reason"]
    client.writer.write(encode_frame("just a string"))
    assert (await client.reply())["ok"] is False
    reply = await client.call("move", request_id=5, vx=1.0)
    assert reply["ok"] is False and "lying" in reply["reason"] and reply["id"] == 5
    assert (await client.call("stand_up", request_id=6))["ok"] is True
    state = (await client.call("get_state", request_id=7))["state"]
    assert state["posture"] == "standing"
    client.close()


async def test_bridge_refuses_removed_commands_and_runs_tool(quadruped: QuadrupedServer) -> None:
    """The bridge has no rescue or fix command any more: unknown; tool(name) runs instead."""
    client = await BridgeClient.open(quadruped.port)
    reply = await client.call("rescue", seconds=1)
    assert reply["ok"] is False and reply["reason"] == (
        "unknown command 'rescue'; known: balance_stand, get_state, move, operate, "
        "stand_down, stand_up, stop, tool")
    assert (await client.call("balance_stand", request_id=2))["ok"] is True
    while not (await client.call("get_state", request_id=3))["state"]["ready"]:
        await asyncio.sleep(0.01)
    reply = await client.call("tool", request_id=4, name="pump", seconds=0.5)
    assert reply["ok"] is True and reply["state"]["activity"] == {
        "name": "tool:pump", "remaining": 0.5, "target": ""}
    while (await client.call("get_state", request_id=5))["state"]["completed"] < 1:
        await asyncio.sleep(0.01)
    assert quadruped.robot.completed == ["tool:pump"]
    client.close()


async def test_oversized_frame_closes_only_that_connection(quadruped: QuadrupedServer) -> None:
    """An impossible length prefix: error reply, that connection closed, server still serving."""
    bad = await BridgeClient.open(quadruped.port)
    bad.writer.write(struct.pack(">I", 10 * MAX_FRAME))
    reply = await bad.reply()
    assert reply["ok"] is False and "exceeds" in reply["reason"]
    with pytest.raises(ConnectionError):
        await bad.reply()
    good = await BridgeClient.open(quadruped.port)
    assert (await good.call("get_state"))["ok"] is True
    good.close()


async def test_random_bytes_do_not_crash_the_bridge(quadruped: QuadrupedServer) -> None:
    """Connections spraying random bytes and random msgpack leave the bridge up."""
    rng = random.Random(5)
    for _ in range(15):
        _, writer = await asyncio.open_connection("127.0.0.1", quadruped.port)
        writer.write(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 3000))))
        junk = msgpack.packb({"id": rng.random(), "cmd": [1], "args": {"vx": {}}})
        writer.write(struct.pack(">I", len(junk)) + junk)
        await writer.drain()
        writer.close()
    driver = QuadrupedDriver("dog", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    await driver.close()


async def test_stop_half_a_second_after_last_move(quadruped: QuadrupedServer) -> None:
    """One move command, then silence: the robot is commanded to zero 0.5 s later and halts."""
    quadruped.speedup = 1.0
    client = await BridgeClient.open(quadruped.port)
    await client.call("stand_up")
    await asyncio.sleep(1.2)  # stand-up transition (1 s)
    assert (await client.call("move", vx=1.0))["ok"] is True
    sent = time.monotonic()
    await asyncio.sleep(0.3)
    moving = (await client.call("get_state"))["state"]
    assert moving["vx"] > 0.5
    while quadruped.robot.command != (0.0, 0.0, 0.0):
        await asyncio.sleep(0.005)
    stopped_after = time.monotonic() - sent
    assert 0.4 <= stopped_after <= 1.0  # 0.5 s after the move was taken, give or take a reply
    await asyncio.sleep(0.6)
    still = (await client.call("get_state"))["state"]
    assert still["vx"] == 0.0 and still["watchdog_stops"] == 1
    client.close()


async def test_driver_goto_over_the_bridge(quadruped: QuadrupedServer) -> None:
    """The driver closes the loop with repeated moves and arrives within 1 m, then halts."""
    driver = QuadrupedDriver("dog", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    for site in (Site(12.0, -8.0), Site(-6.0, 4.0)):
        outcome = await driver.goto(site)
        assert outcome.ok, outcome
        robot = quadruped.robot
        assert math.hypot(robot.x - site.x, robot.y - site.y) <= 1.0
        assert robot.velocity == (0.0, 0.0, 0.0)
    assert quadruped.robot.watchdog_stops == 0  # the loop never let the watchdog fire
    await driver.close()


async def test_configured_speed_limit_is_used_by_robot_and_driver() -> None:
    """A faster robot (--max-speed 4.5, driver max_speed 4.5) walks a straight leg at about
    4.5 m/s of simulated time; the table S2 default caps it at 2 m/s."""
    from ltlswarm.drivers.config import make_driver

    times = {}
    for top in (2.0, 4.5):
        server = QuadrupedServer(port=0, speedup=10.0, limits=Limits(vx=top))
        await server.start()
        driver = make_driver({"id": "dog", "driver": "quadruped", "port": server.port,
                              "time_scale": 10.0, "max_speed": top})
        assert (await driver.connect()).ok
        start = server.robot.time_s
        assert (await driver.goto(Site(120.0, 0.0), tolerance=2.0)).ok
        times[top] = server.robot.time_s - start
        await driver.close()
        await server.close()
    assert 120.0 / 2.0 <= times[2.0] <= 120.0 / 2.0 + 15.0
    assert 120.0 / 4.5 <= times[4.5] <= 120.0 / 4.5 + 15.0


def test_driver_config_refuses_a_bad_speed_limit() -> None:
    """make_driver names a non-positive quadruped max_speed."""
    from ltlswarm.drivers.config import make_driver

    with pytest.raises(ValueError, match="max_speed must be positive"):
        make_driver({"id": "dog", "driver": "quadruped", "max_speed": -1})


async def test_driver_skills_and_refusals(quadruped: QuadrupedServer) -> None:
    """operate(any target) and actuate (the bridge's tool) run to completion; an empty target
    or an action the driver lacks is refused."""
    driver = QuadrupedDriver("legged", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    assert (await driver.perform("operate", target="gate", seconds=3)).ok
    assert (await driver.perform("actuate", payload="pump", seconds=1)).ok
    assert quadruped.robot.completed == ["operate", "tool:pump"]
    refused = await driver.perform("operate", target="")
    assert refused.status is OutcomeStatus.REFUSED and "'target' needs a name" in refused.reason
    for action in ("rescue", "fix", "spray"):
        refused = await driver.perform(action, seconds=1)
        assert refused.status is OutcomeStatus.REFUSED and "cannot perform" in refused.reason
    assert (await driver.perform("route", waypoints=[(4, 0), (4, 4)])).ok
    assert math.hypot(quadruped.robot.x - 4, quadruped.robot.y - 4) <= 1.0
    refused = await driver.perform("route", waypoints=[])
    assert refused.status is OutcomeStatus.REFUSED and "waypoints" in refused.reason
    await driver.close()


async def test_bridge_going_away_is_link_lost(quadruped: QuadrupedServer) -> None:
    """Closing the server: the driver raises link-lost and later commands say so."""
    driver = QuadrupedDriver("dog", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    await quadruped.close()
    await asyncio.wait_for(driver.failed.wait(), 3.0)
    outcome = await driver.goto(Site(1, 1))
    assert outcome.status is OutcomeStatus.LINK_LOST
    await driver.close()


@pytest.mark.parametrize("garbage", ["random", "huge_length", "bad_msgpack"])
async def test_driver_survives_a_bridge_that_sends_garbage(garbage: str) -> None:
    """A 'bridge' answering junk: connect FAILED with a reason, nothing raises."""
    rng = random.Random(4)

    async def junk_bridge(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        await reader.read(100)
        if garbage == "random":
            writer.write(bytes(rng.getrandbits(8) for _ in range(5000)))
        elif garbage == "huge_length":
            writer.write(struct.pack(">I", 1 << 30))
        else:
            writer.write(struct.pack(">I", 4) + b"\xc1\xc1\xc1\xc1")
        await writer.drain()
        await asyncio.sleep(5)
        writer.close()

    server = await asyncio.start_server(junk_bridge, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    driver = QuadrupedDriver("dog", port=port, reply_timeout=0.3, retries=1)
    outcome = await driver.connect()
    assert outcome.status is OutcomeStatus.FAILED and outcome.reason
    await driver.close()
    server.close()
    await server.wait_closed()
