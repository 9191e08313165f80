"""Multi-process deployment: router + one process per actor; kill one, see it gone and back."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, BusSample, client_of
from ltlswarm.actors.swarm_config import ConfigError, load_deploy_config, parse_swarm_config
from ltlswarm.protocols import ActorStatus, AdaptationEvent, KeySpace, StatusQuery, decode, encode

from helpers.zenoh_ports import free_port

ROOT = Path(__file__).resolve().parent.parent
SWARM = """
deployment = "deploytest"
state_hz = 10.0
status_hz = 2.0
[cloud]
id = "cloud"
[[edges]]
id = "edge-a"
group = "a"
[[edges]]
id = "edge-b"
group = "b"
[[robots]]
id = "uav-1"
type = "uav"
group = "a"
[[robots]]
id = "ugv-1"
type = "ugv"
group = "a"
[[robots]]
id = "dog-1"
type = "dog"
group = "b"
"""
KEYS = KeySpace("deploytest")


def _pid_alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _actor_process(swarm: Path, actor_id: str, endpoint: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ltlswarm.tools.cli",
            "actor",
            "--swarm",
            str(swarm),
            "--id",
            actor_id,
            "--connect",
            endpoint,
        ],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
    )


def _start_deploy(tmp_path: Path, endpoint: str) -> tuple[Path, subprocess.Popen[str]]:
    """Write the test swarm and a deployment on `endpoint`; start `ltlswarm deploy` on it."""
    swarm = tmp_path / "swarm.toml"
    swarm.write_text(SWARM)
    deploy_file = tmp_path / "deploy.toml"
    deploy_file.write_text(f'swarm = "swarm.toml"\nrouter = "{endpoint}"\n')
    command = [sys.executable, "-m", "ltlswarm.tools.cli", "deploy", str(deploy_file),
               "--log-dir", str(tmp_path / "logs")]
    return swarm, subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, text=True)


async def _cloud_view(bus: Bus, actor: str = "cloud") -> tuple[str, ...]:
    """The ids `actor` (default the cloud) currently believes alive."""
    replies = await bus.get(KEYS.rpc(actor), encode(StatusQuery(asker="test")), timeout=1.0)
    for reply in replies:
        status = decode(reply.payload)
        if isinstance(status, ActorStatus):
            return status.alive
    return ()


def _view_has(bus: Bus, actor: str, member: str):
    """A predicate for _until: `actor` reports `member` alive."""

    async def check() -> bool:
        return member in await _cloud_view(bus, actor)

    return check


async def _until(predicate, timeout: float) -> float:
    """Wait until predicate() is true; return how long it took."""
    start = time.monotonic()
    while True:
        result = predicate()
        if asyncio.iscoroutine(result):
            result = await result
        if result:
            return time.monotonic() - start
        assert time.monotonic() - start < timeout, "condition not met in time"
        await asyncio.sleep(0.05)


@pytest.mark.slow
@pytest.mark.timeout(120)
async def test_kill_and_restart_processes_are_reported(tmp_path: Path) -> None:
    """Killed robot/edge processes are reported within 2 s, hung ones too; all rejoin."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    swarm, deploy = _start_deploy(tmp_path, endpoint)
    pids: dict[str, int] = {}
    restarted: list[subprocess.Popen[bytes]] = []
    bus = None
    try:
        while len(pids) < 6:  # router + cloud + 2 edges + 3 robots
            line = deploy.stdout.readline()  # type: ignore[union-attr]
            assert line, "deploy ended early"
            if line.startswith("deploy: started"):
                _, _, name, _, pid = line.split()
                pids[name] = int(pid)
        bus = await ZenohBus.open(client_of(endpoint))
        events: list[AdaptationEvent] = []

        def on_event(sample: BusSample) -> None:
            msg = decode(sample.payload)
            if isinstance(msg, AdaptationEvent):
                events.append(msg)

        bus.subscribe(KEYS.event(), on_event)
        everyone = ("cloud", "dog-1", "edge-a", "edge-b", "ugv-1", "uav-1")
        await _until(lambda: _has_all(bus, everyone), 60)

        def reported(kind: str, subject: str, source: str) -> bool:
            return any(
                e.kind == kind and e.subject == subject and e.source == source for e in events
            )

        # the tokens being visible here does not mean the edge has seen ugv-1's first state yet;
        # a member it never saw alive cannot be reported lost, so wait for its own view
        await _until(_view_has(bus, "edge-a", "ugv-1"), 30)
        await _until(_view_has(bus, "cloud", "edge-b"), 30)
        os.kill(pids["ugv-1"], signal.SIGKILL)
        took = await _until(lambda: reported("robot_failure", "ugv-1", "edge-a"), 5)
        assert took < 2.0
        assert "ugv-1" not in await _cloud_view(bus)
        os.kill(pids["edge-b"], signal.SIGKILL)
        took = await _until(lambda: reported("edge_failure", "edge-b", "cloud"), 5)
        assert took < 2.0

        # a hung robot (stopped, socket still open) is reported from its silence
        os.kill(pids["uav-1"], signal.SIGSTOP)
        await _until(lambda: reported("robot_failure", "uav-1", "edge-a"), 10)
        os.kill(pids["uav-1"], signal.SIGCONT)
        await _until(lambda: reported("robot_recovered", "uav-1", "edge-a"), 10)

        # a hung edge: the cloud notices its heartbeat stopped
        os.kill(pids["edge-a"], signal.SIGSTOP)
        await _until(lambda: reported("edge_failure", "edge-a", "cloud"), 10)
        os.kill(pids["edge-a"], signal.SIGCONT)
        await _until(lambda: reported("edge_recovered", "edge-a", "cloud"), 10)

        restarted.append(_actor_process(swarm, "ugv-1", endpoint))
        restarted.append(_actor_process(swarm, "edge-b", endpoint))
        await _until(lambda: reported("robot_recovered", "ugv-1", "edge-a"), 30)
        await _until(lambda: reported("edge_recovered", "edge-b", "cloud"), 30)
        await _until(lambda: _has_all(bus, everyone), 10)
    finally:
        if bus is not None:
            await bus.close()
        for process in restarted:
            process.terminate()
        deploy.send_signal(signal.SIGTERM)
        rest, _ = deploy.communicate(timeout=30)
        for process in restarted:
            process.wait(10)
    assert deploy.returncode == 0
    assert "ugv-1 (pid" in rest and "not restarted" in rest  # deploy restarts nothing itself
    assert rest.rstrip().endswith("deploy: stopped")
    assert not [name for name, pid in pids.items() if _pid_alive(pid)], "orphaned children"


@pytest.mark.slow
@pytest.mark.timeout(60)
def test_ctrl_c_stops_every_child(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) to deploy stops the router and all actor processes, leaving none."""
    _, deploy = _start_deploy(tmp_path, f"tcp/127.0.0.1:{free_port()}")
    pids = []
    for line in deploy.stdout:  # type: ignore[union-attr]
        if line.startswith("deploy: started"):
            pids.append(int(line.split()[-1]))
        if line.startswith("deploy: 6 actors"):
            break
    time.sleep(1.0)
    deploy.send_signal(signal.SIGINT)
    deploy.communicate(timeout=30)
    assert deploy.returncode == 0
    assert len(pids) == 7 and not [pid for pid in pids if _pid_alive(pid)]


async def _has_all(bus: Bus, everyone: tuple[str, ...]) -> bool:
    return set(everyone) <= set(await _cloud_view(bus))


def test_deploy_config_errors_name_the_field(tmp_path: Path) -> None:
    """Bad deployment and swarm configs raise ConfigError naming the field."""
    bad = tmp_path / "bad.toml"
    bad.write_text('swarm = "nope.toml"\n')
    with pytest.raises(ConfigError, match=r"nope\.toml"):
        load_deploy_config(bad)
    bad.write_text('swarm = "x.toml"\nrouter = 5\n')
    with pytest.raises(ConfigError, match="router"):
        load_deploy_config(bad)
    cases: dict[str, dict[str, Any]] = {
        "robots[0].group": {
            "edges": [{"id": "e", "group": "g"}],
            "robots": [{"id": "r", "type": "uav", "group": "h"}],
        },
        "robots[0].type": {
            "edges": [{"id": "e", "group": "g"}],
            "robots": [{"id": "r", "type": "boat", "group": "g"}],
        },
        "unique": {
            "edges": [{"id": "r", "group": "g"}],
            "robots": [{"id": "r", "type": "uav", "group": "g"}],
        },
        "edges": {"robots": [{"id": "r", "type": "uav", "group": "g"}]},
        "state_hz": {
            "state_hz": 0,
            "edges": [{"id": "e", "group": "g"}],
            "robots": [{"id": "r", "type": "uav", "group": "g"}],
        },
        "robots[0].id": {
            "edges": [{"id": "e", "group": "g"}],
            "robots": [{"id": "r/1", "type": "uav", "group": "g"}],
        },
    }
    for field, data in cases.items():
        with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
            parse_swarm_config(data)


def test_shipped_configs_load() -> None:
    """configs/swarm.toml has a cloud, 2 edges, 8 robots; the local deployment points at it."""
    deploy = load_deploy_config(ROOT / "configs" / "deploy" / "local.toml")
    from ltlswarm.actors.swarm_config import load_swarm_config

    swarm = load_swarm_config(deploy.swarm_path)
    assert len(swarm.edges) == 2 and len(swarm.robots) == 8
    assert deploy.router == "tcp/127.0.0.1:7447"


def test_build_actor_takes_replacement_classes() -> None:
    """A later capability plugs its own actor classes into build_actor by role."""
    import time

    from ltlswarm.actors.robot import RobotActor
    from ltlswarm.actors.swarm_config import build_actor, load_swarm_config
    from ltlswarm.protocols.clock import SimClock

    class FancyRobot(RobotActor):
        pass

    swarm = load_swarm_config(ROOT / "configs" / "swarm.toml")
    clock = SimClock(wall_start=time.time())
    robot = build_actor(swarm, "uav-1", clock, classes={"robot": FancyRobot})
    assert type(robot) is FancyRobot and robot.spec.group == "alpha"
    assert type(build_actor(swarm, "ugv-1", clock)) is RobotActor
    with pytest.raises(ConfigError, match="nobody"):
        build_actor(swarm, "nobody", clock)
