"""Multi-process deployment of the first-run mission: a router and one process per part;
kill or hang a process, see its actors reported gone, bring it back, see them rejoin."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ltlswarm.actors.deploy.config import ConfigError, load_deploy
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import Bus, BusSample, client_of
from ltlswarm.protocols import ActorStatus, AdaptationEvent, KeySpace, StatusQuery, decode, encode

from helpers.zenoh_ports import free_port

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "configs" / "scenarios" / "first_run.toml"
KEYS = KeySpace("plant")
ALPHA = ("alpha_uav1", "alpha_ugv1", "alpha_dog1", "alpha_tugv1")
BRAVO = ("bravo_uheli1", "bravo_uav1", "bravo_ugv1", "bravo_tugv1")


def _pid_alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _deploy_file(tmp_path: Path, endpoint: str) -> Path:
    deploy_file = tmp_path / "deploy.toml"
    deploy_file.write_text(f'router = "{endpoint}"\n[mission]\nscenario = "{SCENARIO}"\n'
                           f'report = "{tmp_path / "run"}"\nfaults = false\n')
    return deploy_file


def _start_deploy(tmp_path: Path, endpoint: str) -> subprocess.Popen[str]:
    """`ltlswarm deploy` of the first-run mission on `endpoint`, long enough for the test."""
    command = [sys.executable, "-m", "ltlswarm.tools.cli", "deploy",
               str(_deploy_file(tmp_path, endpoint)), "--log-dir", str(tmp_path / "logs"),
               "--startup", "3", "--mission-duration", "4000"]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, text=True)


def _restart(line: str, name: str) -> subprocess.Popen[bytes]:
    """Start process `name` again with the command deploy printed."""
    argv = line.split("with: ltlswarm ", 1)[1].split()
    argv = [a if a != "NAME" else name for a in argv]
    return subprocess.Popen([sys.executable, "-m", "ltlswarm.tools.cli", *argv], cwd=ROOT,
                            stdin=subprocess.DEVNULL)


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
@pytest.mark.zenoh
@pytest.mark.timeout(150)
async def test_kill_and_restart_processes_are_reported(tmp_path: Path) -> None:
    """A killed robots or edge process is reported within 2 s, a hung one from its silence;
    started again with the command deploy printed, all rejoin."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    deploy = _start_deploy(tmp_path, endpoint)
    pids: dict[str, int] = {}
    restarted: list[subprocess.Popen[bytes]] = []
    bus = None
    again = ""
    try:
        while not again:
            line = deploy.stdout.readline()  # type: ignore[union-attr]
            assert line, "deploy ended early"
            if line.startswith("deploy: started"):
                _, _, name, _, pid = line.split()
                pids[name] = int(pid)
            elif line.startswith("deploy: bring a process back"):
                again = line.strip()
        bus = await ZenohBus.open(client_of(endpoint))
        events: list[AdaptationEvent] = []

        def on_event(sample: BusSample) -> None:
            msg = decode(sample.payload)
            if isinstance(msg, AdaptationEvent):
                events.append(msg)

        bus.subscribe(KEYS.event(), on_event)
        everyone = ("cloud", "edge_alpha", "edge_bravo", *ALPHA, *BRAVO)
        await _until(lambda: _has_all(bus, everyone), 60)

        def reported(kind: str, subject: str, source: str) -> bool:
            return any(e.kind == kind and e.subject == subject and e.source == source
                       for e in events)

        # the tokens being visible here does not mean the edge has seen the robots' first
        # states yet; a member it never saw alive cannot be reported lost: wait for its view
        await _until(_view_has(bus, "edge_alpha", "alpha_ugv1"), 30)
        await _until(_view_has(bus, "cloud", "edge_bravo"), 30)
        os.kill(pids["robots-alpha"], signal.SIGKILL)
        took = await _until(lambda: reported("robot_failure", "alpha_ugv1", "edge_alpha"), 5)
        assert took < 2.0
        assert "alpha_ugv1" not in await _cloud_view(bus)
        os.kill(pids["edge_bravo"], signal.SIGKILL)
        took = await _until(lambda: reported("edge_failure", "edge_bravo", "cloud"), 5)
        assert took < 2.0

        # a hung edge: the cloud notices its heartbeat stopped, then that it is back
        os.kill(pids["edge_alpha"], signal.SIGSTOP)
        await _until(lambda: reported("edge_failure", "edge_alpha", "cloud"), 15)
        os.kill(pids["edge_alpha"], signal.SIGCONT)
        await _until(lambda: reported("edge_recovered", "edge_alpha", "cloud"), 15)

        restarted.append(_restart(again, "robots-alpha"))
        restarted.append(_restart(again, "edge_bravo"))
        await _until(lambda: reported("robot_recovered", "alpha_ugv1", "edge_alpha"), 40)
        await _until(lambda: reported("edge_recovered", "edge_bravo", "cloud"), 40)
        await _until(lambda: _has_all(bus, everyone), 20)
    finally:
        if bus is not None:
            await bus.close()
        for process in restarted:
            process.terminate()
        deploy.send_signal(signal.SIGTERM)
        rest, _ = deploy.communicate(timeout=30)
        for process in restarted:
            process.wait(10)
    assert deploy.returncode in (0, 1)  # stopped before the mission's end: no report
    assert "robots-alpha (pid" in rest and "not restarted" in rest  # deploy restarts nothing
    assert rest.rstrip().endswith("deploy: stopped")
    assert not [name for name, pid in pids.items() if _pid_alive(pid)], "orphaned children"


@pytest.mark.slow
@pytest.mark.zenoh
@pytest.mark.timeout(60)
def test_ctrl_c_stops_every_child(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) to deploy stops the router and all processes, leaving none."""
    deploy = _start_deploy(tmp_path, f"tcp/127.0.0.1:{free_port()}")
    pids = []
    for line in deploy.stdout:  # type: ignore[union-attr]
        if line.startswith("deploy: started"):
            pids.append(int(line.split()[-1]))
        if line.startswith("deploy: 8 mission processes"):
            break
    time.sleep(1.0)
    deploy.send_signal(signal.SIGINT)
    deploy.communicate(timeout=30)
    assert len(pids) == 9 and not [pid for pid in pids if _pid_alive(pid)]


async def _has_all(bus: Bus, everyone: tuple[str, ...]) -> bool:
    return set(everyone) <= set(await _cloud_view(bus))


def test_deploy_config_errors_name_the_field(tmp_path: Path) -> None:
    """Bad deploy configs raise ConfigError naming the field."""
    bad = tmp_path / "bad.toml"
    cases = {
        "mission": 'router = "tcp/127.0.0.1:7447"\n',
        "router": 'router = 5\n[mission]\nscenario = "x.toml"\n',
        "mission.scenario": '[mission]\nscenario = "nope.toml"\n',
        "mission.speedup": f'[mission]\nscenario = "{SCENARIO}"\nspeedup = 0\n',
        "mission.operator": f'[mission]\nscenario = "{SCENARIO}"\noperator = "ghost"\n',
        "mission.vehicles": f'[mission]\nscenario = "{SCENARIO}"\nvehicles = "boats"\n',
        "mission.swarm_file": f'[mission]\nscenario = "{SCENARIO}"\nswarm_file = "x"\n',
        "start_router": f'start_router = "yes"\n[mission]\nscenario = "{SCENARIO}"\n',
    }
    for field, text in cases.items():
        bad.write_text(text)
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            load_deploy(bad)


def test_shipped_deploy_configs_load() -> None:
    """Every shipped deploy config loads; the local one runs the first-run mission."""
    for path in sorted((ROOT / "configs" / "deploy").glob("*.toml")):
        deploy = load_deploy(path)
        assert deploy.scenario.is_file() and deploy.router.startswith("tcp/")
    local = load_deploy(ROOT / "configs" / "deploy" / "local.toml")
    assert local.scenario.name == "first_run.toml" and local.vehicles == "kinematic"
