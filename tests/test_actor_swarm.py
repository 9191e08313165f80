"""`ltlswarm swarm` (the first-run mission in one process): kills and rejoins reported, state
look-ups answered, the cloud's view of who is alive, a robot executing an order."""

from __future__ import annotations

import asyncio
import io
from typing import Any

import pytest

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup
from ltlswarm.actors.deploy.parts import factories
from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.actors.runtime.memory import MemoryBus
from ltlswarm.actors.runtime.supervisor import Supervisor
from ltlswarm.actors.runtime.timebase import monotonic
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
from ltlswarm.tools.swarm_cmd import Kill, main, parse_kill

from helpers.zenoh_ports import free_port

FIRST_RUN = SCENARIOS / "first_run.toml"


@pytest.mark.slow
@pytest.mark.zenoh
@pytest.mark.timeout(90)
async def test_swarm_reports_kill_and_rejoin_and_exits_zero(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Robots stream state to their edges; killing and restarting a robot and an edge is
    reported; every member is back at the end; exit 0; nothing is left in the working
    directory (the cloud's store was a temporary one)."""
    monkeypatch.chdir(tmp_path)
    setup = MissionSetup.load(FIRST_RUN)
    out = io.StringIO()
    code = await main(loopback_peer(listen_port=free_port()), setup, 9.0,
                      [Kill("alpha_ugv1", 3.0, 5.0), Kill("edge_bravo", 3.5, 5.5)], out)
    text = out.getvalue()
    assert code == 0, text
    assert "robot_failure    alpha_ugv1" in text and "robot_recovered  alpha_ugv1" in text
    assert "edge_failure     edge_bravo" in text and "edge_recovered   edge_bravo" in text
    final = next(line for line in text.splitlines() if line.startswith("swarm: final"))
    assert "alpha 4/4 alive" in final and "bravo 4/4 alive" in final
    assert list(tmp_path.iterdir()) == []


def test_kill_option_parsing() -> None:
    """ID@T and ID@T:T2 parse; malformed or backwards times are refused."""
    assert parse_kill("uav-1@3") == Kill("uav-1", 3.0, None)
    assert parse_kill("uav-1@3:5.5") == Kill("uav-1", 3.0, 5.5)
    for bad in ("uav-1", "@3", "uav-1@x", "uav-1@5:3", "uav-1@-1"):
        with pytest.raises(Exception, match="--kill"):
            parse_kill(bad)


@pytest.mark.virtual_time
@pytest.mark.timeout(60)
async def test_edge_state_lookup_cloud_view_and_robot_execution(tmp_path) -> None:
    """The edge answers state look-ups, the cloud lists who is alive, a robot executes orders
    to the world's verdict."""
    setup = MissionSetup.load(FIRST_RUN, deployment="lookup")
    keys = setup.roster.keys
    wanted = ("world", "cloud", "edge_alpha", "alpha_ugv1")
    made = factories(setup, tmp_path, setup.delivery(None))
    async with MemoryBus() as bus:
        supervisor = Supervisor(bus, keys)
        for actor_id in wanted:
            supervisor.start(actor_id, made[actor_id])
        progress: list[Progress] = []
        bus.subscribe(keys.robot_progress("alpha_ugv1"),
                      lambda s: progress.append(decode(s.payload, Progress)))
        await asyncio.sleep(1.0)
        replies = await bus.get(keys.robot_state_query("alpha_ugv1"), encode(StatusQuery()))
        state = decode(replies[0].payload, RobotState)
        start = setup.roster.robot("alpha_ugv1").position
        assert state.robot_id == "alpha_ugv1"
        assert (state.position.x, state.position.y) == (start[0], start[1])
        deadline = monotonic() + 5
        while True:  # the edge's 1 Hz status must reach the cloud once the robot has joined
            replies = await bus.get(keys.rpc("cloud"), encode(StatusQuery()))
            view = decode(replies[0].payload, ActorStatus)
            if view.detail.get("group.alpha") == "1/4" or monotonic() > deadline:
                break
            await asyncio.sleep(0.1)
        assert {"cloud", "edge_alpha", "alpha_ugv1"} <= set(view.alive)
        assert view.detail["group.alpha"] == "1/4"
        move = Subtask(subtask_id="st-1", task_id="t-1", skill="inspection", duration=0.3,
                       location=Position(x=start[0] + 40.0, y=start[1] + 30.0))
        bus.put(keys.dispatch("alpha", "alpha_ugv1"), encode(Dispatch(
            dispatch_id="d-1", robot_id="alpha_ugv1", group_id="alpha", subtask=move,
            start_at=0.0)))
        deadline = monotonic() + 60
        while not any(p.state in ("succeeded", "failed") for p in progress):
            assert monotonic() < deadline, progress
            await asyncio.sleep(0.05)
        states = [p.state for p in progress]
        assert states[:2] == ["pending", "running"]
        assert "t-1" in progress[-1].detail  # the world knows no task t-1: it says so
        robot: Any = supervisor.actors["alpha_ugv1"]
        assert abs(robot.position.x - move.location.x) < 3.0  # it drove there
        await supervisor.stop_all()
