"""`ltlswarm swarm` in one process: state streams, kills are reported, the actors do their jobs."""

from __future__ import annotations

import asyncio
import functools
import io
import time
from pathlib import Path
from typing import Any

import pytest

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.actors.swarm_config import build_actor, load_swarm_config, parse_swarm_config
from ltlswarm.protocols import (
    ActorStatus,
    Dispatch,
    Position,
    Progress,
    RobotState,
    StatusQuery,
    Subtask,
    decode,
    encode,
)
from ltlswarm.protocols.clock import SimClock
from ltlswarm.tools.swarm_cmd import Kill, main, parse_kill

from helpers.zenoh_ports import free_port

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
@pytest.mark.timeout(60)
async def test_swarm_reports_kill_and_rejoin_and_exits_zero() -> None:
    """Robots stream state to both edges; killing and restarting ugv-1 is reported; exit 0."""
    config = load_swarm_config(ROOT / "configs" / "swarm.toml")
    out = io.StringIO()
    code = await main(
        loopback_peer(listen_port=free_port()),
        config,
        7.0,
        [Kill("ugv-1", 2.5, 4.5), Kill("edge-bravo", 3.0, 5.0)],
        out,
    )
    text = out.getvalue()
    assert code == 0, text
    assert "robot_failure    ugv-1" in text and "robot_recovered  ugv-1" in text
    assert "edge_failure     edge-bravo" in text and "edge_recovered   edge-bravo" in text
    final = next(line for line in text.splitlines() if line.startswith("swarm: final"))
    assert "alpha 4/4 alive" in final and "bravo 4/4 alive" in final


def test_kill_option_parsing() -> None:
    """ID@T and ID@T:T2 parse; malformed or backwards times are refused."""
    assert parse_kill("uav-1@3") == Kill("uav-1", 3.0, None)
    assert parse_kill("uav-1@3:5.5") == Kill("uav-1", 3.0, 5.5)
    for bad in ("uav-1", "@3", "uav-1@x", "uav-1@5:3", "uav-1@-1"):
        with pytest.raises(Exception, match="--kill"):
            parse_kill(bad)


@pytest.mark.timeout(60)
async def test_edge_state_lookup_cloud_view_and_robot_execution() -> None:
    """The edge answers state look-ups, the cloud lists who is alive, a robot executes orders."""

    config = parse_swarm_config(
        {
            "deployment": "lookup",
            "state_hz": 20.0,
            "edges": [{"id": "edge-a", "group": "a"}],
            "robots": [{"id": "ugv-1", "type": "ugv", "group": "a", "speed": 20.0}],
        }
    )
    keys = config.keys
    async with await ZenohBus.open(loopback_peer(listen_port=free_port())) as bus:
        supervisor = Supervisor(bus, keys)
        clock = SimClock(wall_start=time.time())
        for actor_id in config.actor_ids:
            supervisor.start(actor_id, functools.partial(build_actor, config, actor_id, clock))
        progress: list[Progress] = []
        bus.subscribe(
            keys.robot_progress("ugv-1"), lambda s: progress.append(decode(s.payload, Progress))
        )
        await asyncio.sleep(1.0)
        replies = await bus.get(keys.robot_state_query("ugv-1"), encode(StatusQuery()))
        state = decode(replies[0].payload, RobotState)
        assert state.robot_id == "ugv-1" and state.position == Position(x=0, y=0, z=0)
        deadline = time.monotonic() + 5
        while True:  # the edge's 1 Hz status must reach the cloud once the robot has joined
            replies = await bus.get(keys.rpc("cloud"), encode(StatusQuery()))
            view = decode(replies[0].payload, ActorStatus)
            if view.detail.get("group.a") == "1/1" or time.monotonic() > deadline:
                break
            await asyncio.sleep(0.1)
        assert set(view.alive) == {"cloud", "edge-a", "ugv-1"}
        assert view.detail["group.a"] == "1/1"
        move = Subtask(
            subtask_id="st-1",
            task_id="t-1",
            skill="fetch",
            duration=0.3,
            location=Position(x=4.0, y=3.0),
        )
        bus.put(
            keys.dispatch("a", "ugv-1"),
            encode(
                Dispatch(
                    dispatch_id="d-1", robot_id="ugv-1", group_id="a", subtask=move, start_at=0.0
                )
            ),
        )
        deadline = time.monotonic() + 10
        while not any(p.state == "succeeded" for p in progress):
            assert time.monotonic() < deadline, progress
            await asyncio.sleep(0.05)
        states = [p.state for p in progress]
        assert states[0] == "pending" and "running" in states and states[-1] == "succeeded"
        robot: Any = supervisor.actors["ugv-1"]  # a RobotActor
        assert robot.position == Position(x=4.0, y=3.0) and robot.completed == ["st-1"]
        await supervisor.stop_all()
