"""The mission across processes: config checks, process split, and the deployment end to end
(same metrics as the single-process demo, zenoh-cli sees the traffic, nothing left after
SIGINT)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from ltlswarm.actors.deploy.config import ConfigError, load_deploy
from ltlswarm.actors.deploy.process import (
    hosted_actors,
    load_setup,
    process_names,
    simulated_vehicles,
)
from ltlswarm.actors.deploy.spread_faults import ProcessRun

from helpers.s1_check import reported_s1_violations, s1_violations
from helpers.zenoh_ports import free_port

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "configs" / "scenarios" / "plant_hard.toml"
ZENOH_CLI = Path(sys.executable).parent / "zenoh"
SPEEDUP, DURATION = 20.0, 240.0  # a shortened mission: 12 s of wall time


def _deploy_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "deploy.toml"
    path.write_text(body)
    return path


@pytest.fixture(scope="module")
def setup():  # type: ignore[no-untyped-def]
    """The hard scenario's MissionSetup, as every process builds it."""
    deploy = load_deploy(ROOT / "configs" / "deploy" / "plant.toml")
    return load_setup(deploy, time.time())


def test_shipped_configs_load() -> None:
    """plant.toml and its easy/medium variants load, name existing scenarios and fly and
    walk simulated vehicles."""
    for name in ("plant", "plant_easy", "plant_medium"):
        path = ROOT / "configs" / "deploy" / f"{name}.toml"
        deploy = load_deploy(path)
        assert deploy.scenario.is_file() and deploy.speedup > 0
        assert deploy.vehicles == "simulated"
    assert load_deploy(ROOT / "configs" / "deploy" / "local.toml").vehicles == "kinematic"


def test_simulated_vehicles_get_a_longer_startup_by_default(tmp_path: Path) -> None:
    """Without startup_s, simulated vehicles get 30 s before time 0 (kinematic 20 s); an
    explicit value wins."""
    head = f'[mission]\nscenario = "{SCENARIO}"\n'
    assert load_deploy(_deploy_file(tmp_path, head)).startup_s == 20.0
    simulated = head + 'vehicles = "simulated"\n'
    assert load_deploy(_deploy_file(tmp_path, simulated)).startup_s == 30.0
    explicit = simulated + "startup_s = 45.0\n"
    assert load_deploy(_deploy_file(tmp_path, explicit)).startup_s == 45.0


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ('[mission]\nscenario = "{s}"\nspedup = 3\n', "mission.spedup"),
        ('[mission]\nscenario = "{s}"\nspeedup = -1\n', "mission.speedup"),
        ('[mission]\nscenario = "{s}"\nspeedup = true\n', "mission.speedup"),
        ('[mission]\nscenario = "nowhere.toml"\n', "mission.scenario"),
        ('[mission]\nscenario = "{s}"\nvehicles = "flying"\n', "mission.vehicles"),
        ('[mission]\nscenario = "{s}"\nseed = "x"\n', "mission.seed"),
        ('[mission]\nscenario = "{s}"\nfaults = 1\n', "mission.faults"),
        ('[mission]\nscenario = "{s}"\nsim_base_port = 80\n', "mission.sim_base_port"),
        ('router = "nowhere"\n[mission]\nscenario = "{s}"\n', "router"),
        ('extra = 1\n[mission]\nscenario = "{s}"\n', "extra"),
        ("mission = 3\n", "mission"),
        ("[mission\n", "not valid TOML"),
    ],
)
def test_bad_configs_name_the_field(tmp_path: Path, body: str, field: str) -> None:
    """Each malformed mission deploy config is refused with the field named."""
    path = _deploy_file(tmp_path, body.replace("{s}", str(SCENARIO)))
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_deploy(path)


def test_every_actor_is_hosted_by_exactly_one_process(setup) -> None:  # type: ignore[no-untyped-def]
    """The processes partition the demo's actors (world, cloud, edges, robots, operator,
    recorder): nothing missing, nothing twice."""
    hosted = [a for name in process_names(setup) for a in hosted_actors(setup, name)]
    expected = ["world", "cloud", "operator", "recorder"]
    expected += [e.edge_id for e in setup.roster.edges]
    expected += [r.robot_id for r in setup.roster.robots]
    assert sorted(hosted) == sorted(expected)
    assert len(process_names(setup)) == 4 + 2 * len(setup.roster.edges)
    with pytest.raises(ConfigError, match="robots-nope"):
        hosted_actors(setup, "robots-nope")


def test_faults_are_applied_by_exactly_one_process(setup, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Each kill_robot entry lands in the process hosting its robot, the malformed payloads
    in the first robot's process, and the busy-robot kill in every robots process (each
    decides from the traffic whether the first busy robot is its own)."""
    first, other = setup.roster.robots[0].robot_id, setup.roster.robots[-1].robot_id
    table = {
        "kill_busy_robot_at_s": 10.0,
        "kill_busy_robot_types": ["uav"],
        "malformed_observation_at_s": 5.0,
        "kill_robot": [{"id": other, "at_s": 20.0}, {"id": first, "at_s": 30.0}],
    }
    monkeypatch.setitem(setup.scenario.extra, "faults", table)
    names = [n for n in process_names(setup) if n.startswith("robots-")]
    runs = ProcessRun.__new__(ProcessRun)
    runs.setup = setup
    parts = {n: runs.faults_of(hosted_actors(setup, n)) for n in names}
    seen_kills = [k["id"] for part in parts.values() for k in part.get("kill_robot", [])]
    assert sorted(seen_kills) == sorted([first, other])
    assert [n for n, part in parts.items() if "malformed_observation_at_s" in part] == [
        f"robots-{first[:2]}"]
    for part in parts.values():  # every process looks for the busy robot among all robots
        assert part["kill_busy_robot_at_s"] == 10.0 and part["kill_busy_robot_types"] == ["uav"]
    for name, part in parts.items():
        for kill in part.get("kill_robot", []):
            assert kill["id"] in hosted_actors(setup, name)


def test_bad_faults_table_stops_deploy_before_launch(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A scenario whose [faults] table has an unknown field is refused by deploy (exit 2,
    the field named) before any process starts."""
    import argparse

    from ltlswarm.tools import deploy_cmd

    text = SCENARIO.read_text().replace("[faults]", "[faults]\nexplode_at_s = 3.0", 1)
    for name in ("swarm_paper.toml", "effects_plant.toml"):  # paths relative to the scenario
        text = text.replace(f'"{name}"', f'"{SCENARIO.parent / name}"')
    assert "explode_at_s" in text
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(text)
    config = _deploy_file(tmp_path, f'[mission]\nscenario = "{scenario}"\n')
    parser = argparse.ArgumentParser()
    deploy_cmd.add_arguments(parser)
    assert deploy_cmd.run(parser.parse_args([str(config)])) == 2
    assert "explode_at_s" in capsys.readouterr().err


def test_bad_mission_config_or_process_name_exits_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """deploy refuses a bad [mission] table and actor an unknown process name, exit 2 with
    the reason, before starting anything."""
    import argparse

    from ltlswarm.tools import actor_cmd, deploy_cmd

    bad = _deploy_file(tmp_path, f'[mission]\nscenario = "{SCENARIO}"\nspeedup = 0\n')
    parser = argparse.ArgumentParser()
    deploy_cmd.add_arguments(parser)
    assert deploy_cmd.run(parser.parse_args([str(bad)])) == 2
    assert "mission.speedup" in capsys.readouterr().err
    good = ROOT / "configs" / "deploy" / "plant.toml"
    parser = argparse.ArgumentParser()
    actor_cmd.add_arguments(parser)
    args = parser.parse_args(["--deploy", str(good), "--id", "robots-g9", "--report",
                              str(tmp_path / "run"), "--connect", "tcp/127.0.0.1:1"])
    assert actor_cmd.run(args) == 2
    assert "robots-g9" in capsys.readouterr().err


class _Robot:
    def __init__(self, mode: str, busy: bool) -> None:
        self.mode = mode
        self.current = type("D", (), {"subtask": type("S", (), {"subtask_id": "t.s1"})})() \
            if busy else None


class _Supervisor:
    def __init__(self, actors: dict[str, _Robot]) -> None:
        self.actors, self.stopped = actors, []

    async def stop(self, actor_id: str) -> None:
        self.stopped.append(actor_id)
        self.actors.pop(actor_id)


async def test_busy_robot_is_killed_by_its_host_only(setup) -> None:  # type: ignore[no-untyped-def]
    """Across processes, only the host of the first busy robot (swarm order, type filter)
    stops it; a process whose own robots are idle defers to the remote busy robot's host;
    the first robot's process says so when no robot is busy."""
    robots = setup.roster.robots
    uavs = [r.robot_id for r in robots if r.robot_type == "uav"]
    first_group = robots[0].group
    g1 = [r.robot_id for r in robots if r.group == first_group]
    remote_uav = next(u for u in uavs if u not in g1)

    def process(own: dict[str, _Robot], remote: dict[str, tuple[str, str]]) -> ProcessRun:
        run = ProcessRun.__new__(ProcessRun)
        run.setup, run.supervisor, run.remote_states = setup, _Supervisor(own), remote
        return run

    idle_g1 = {r: _Robot("idle", False) for r in g1}
    host = process({remote_uav: _Robot("working", True)}, {})
    watcher = process(dict(idle_g1), {remote_uav: ("working", "t.s1")})
    assert await watcher.kill_busy_robot(("uav",)) == ""
    assert watcher.supervisor.stopped == []
    assert await host.kill_busy_robot(("uav",)) == f"stopped {remote_uav} during t.s1"
    nobody = process(dict(idle_g1), {remote_uav: ("idle", "")})
    assert await nobody.kill_busy_robot(("uav",)) == "no robot was busy"
    ground = next(r.robot_id for r in robots if r.group == first_group and r.robot_type == "ugv")
    busy_ground = process({**idle_g1, ground: _Robot("moving", True)}, {})
    assert await busy_ground.kill_busy_robot(("uav",)) == "no robot was busy"  # type filter
    assert await busy_ground.kill_busy_robot(()) == f"stopped {ground} during t.s1"


# ---------------------------------------------------------------------------- end to end
def _pid_alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def _group_members(pgid: int) -> list[int]:
    """Live processes whose process group is `pgid` (read from /proc)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(entry.name))
    return members


def _start(
    tmp_path: Path, port: int, run_dir: Path, duration: float, extra: str = "",
    startup: float = 15.0,
) -> subprocess.Popen[str]:
    config = _deploy_file(
        tmp_path,
        f'router = "tcp/127.0.0.1:{port}"\n[mission]\nscenario = "{SCENARIO}"\n'
        f"speedup = {SPEEDUP}\nstartup_s = {startup}\nduration_s = {duration}\n{extra}",
    )
    command = [sys.executable, "-m", "ltlswarm.tools.cli", "deploy", str(config), "--report",
               str(run_dir), "--log-dir", str(run_dir / "logs")]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, text=True,
                            start_new_session=True)


def _read_pids(deploy: subprocess.Popen[str], count: int) -> dict[str, int]:
    pids: dict[str, int] = {}
    while len(pids) < count:
        line = deploy.stdout.readline()  # type: ignore[union-attr]
        assert line, "deploy ended early"
        if line.startswith("deploy: started"):
            _, _, name, _, pid = line.split()
            pids[name] = int(pid)
    return pids


def _assert_nothing_left(pids: dict[str, int]) -> None:
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(_pid_alive(p) for p in pids.values()):
        time.sleep(0.1)
    assert [n for n, p in pids.items() if _pid_alive(p)] == []
    group = pids["router"]  # the first child leads the children's process group
    assert _group_members(group) == []


def _simulated(setup) -> tuple[list[Any], str]:  # type: ignore[no-untyped-def]
    """The vehicle plan on free ports, and the config lines that select it."""
    from dataclasses import replace

    deploy = load_deploy(ROOT / "configs" / "deploy" / "plant.toml")
    plan = simulated_vehicles(setup, replace(deploy, sim_base_port=free_port() // 2 + 20000))
    return plan, f'vehicles = "simulated"\nsim_base_port = {plan[0].port}\n'


@pytest.mark.slow
@pytest.mark.zenoh
@pytest.mark.timeout(330)
def test_deployment_with_simulated_vehicles_matches_the_demo(tmp_path: Path, setup) -> None:  # type: ignore[no-untyped-def]
    """A shortened hard mission deployed as the shipped plant.toml runs it: 14 mission
    processes plus one MAVLink copter sim per aircraft and one quadruped sim per legged
    robot. Every driven robot connects, the report has the tasks found, completed share
    and violations of the demo in lockstep (the load-independent reference) within noise,
    and every process (simulators too) is gone."""
    plan, extra = _simulated(setup)
    types = {r.robot_id: r.robot_type for r in setup.roster.robots}
    assert {types[v.robot_id] for v in plan} == {"uheli", "uav", "dog"}
    assert len(plan) == sum(t in ("uheli", "uav", "dog") for t in types.values())
    run_dir = tmp_path / "deploy"
    # a long start lead: 14 mission processes and 19 simulators start on 2 shared cores
    deploy = _start(tmp_path, free_port(), run_dir, DURATION, extra, startup=60.0)
    pids = _read_pids(deploy, 1 + len(plan) + len(process_names(setup)))
    assert sorted(n for n in pids if n.startswith("sim-")) == sorted(
        f"sim-{v.robot_id}" for v in plan)
    out, _ = deploy.communicate(timeout=200)
    assert deploy.returncode == 0, out
    _assert_nothing_left(pids)
    robot_logs = "".join(p.read_text() for p in (run_dir / "logs").glob("robots-*.log"))
    assert "no vehicle" not in robot_logs
    demo_dir = tmp_path / "demo"
    demo = subprocess.run(
        [sys.executable, "-m", "ltlswarm.tools.cli", "demo", "--scenario", str(SCENARIO),
         "--speedup", str(SPEEDUP), "--duration", str(DURATION), "--report", str(demo_dir),
         "--quiet", "--lockstep"],  # the reference: the same mission whatever the load
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert demo.returncode == 0, demo.stderr
    ours = json.loads((run_dir / "run_summary.json").read_text())
    theirs = json.loads((demo_dir / "run_summary.json").read_text())
    report = json.loads((run_dir / "report.json").read_text())
    assert report["meta"]["scenario"] == "plant_hard"
    assert report["world"], "the world's ground truth reached the report"
    driven = {v.robot_id for v in plan}
    done_by = {x["robot_id"] for x in report["subtasks"]["list"] if x["ok"]}
    assert {types[r] for r in done_by & driven} >= {"uav", "dog"}, "driven bodies worked"
    assert (ours["found"], ours["completed"]) == (
        report["tasks"]["found"], report["tasks"]["completed"])  # counted at the end
    assert ours["found"] > 0 and theirs["found"] > 0
    assert abs(ours["found"] - theirs["found"]) <= max(3, 0.25 * theirs["found"])
    assert abs(ours["success_rate"] - theirs["success_rate"]) <= 0.3
    # a start an edge made before it heard of a new rescue (the wall clock, 35 processes)
    # is a violation: whatever happened, the report shows every one S1 finds on the trace
    assert reported_s1_violations(report["ltl"]) == s1_violations(report["ltl"]["trace"])
    assert ours["violations"] == report["ltl"]["violations"] and theirs["violations"] == 0
    assert set(ours["events"]) >= {"new_task_type", "new_task_instance"}


@pytest.mark.slow
def _missions_over_the_router(port: int) -> None:
    """`ltlswarm mission` against the deployment's router, as an operator would: a new
    rule accepted, a formula that does not parse refused with its column, both listed."""
    def mission(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "ltlswarm.tools.cli", "mission", *args, "--deployment",
             "plant", "--connect", f"tcp/127.0.0.1:{port}", "--timeout", "20"],
            cwd=ROOT, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)

    accepted = mission("submit", "G(found_hvf -> (!start_tank W (start_hvf | ended_hvf)))",
                       "--name", "hvf_first")
    assert accepted.returncode == 0, accepted.stdout + accepted.stderr
    assert accepted.stdout.startswith("hvf_first: accepted"), accepted.stdout
    broken = mission("submit", "G(found_hvf -> (!start_tank W", "--name", "broken")
    assert broken.returncode != 0 and "column" in broken.stdout + broken.stderr, broken
    listed = mission("list")
    assert listed.returncode == 0, listed.stdout + listed.stderr
    names = {line.split(":")[0] for line in listed.stdout.splitlines()}
    assert {"hvf_first", "s1_rescue_first"} <= names, listed.stdout


@pytest.mark.slow  # a whole deployment: one at a time with the other end-to-end runs
@pytest.mark.zenoh
@pytest.mark.timeout(240)
def test_sigint_leaves_no_process_and_zenoh_cli_sees_traffic(tmp_path: Path, setup) -> None:  # type: ignore[no-untyped-def]
    """zenoh-cli decodes the deployment's traffic, `ltlswarm mission` talks to its cloud;
    SIGINT to deploy stops all 35 processes
    (router and vehicle simulators included) and empties their process group."""
    port = free_port()
    plan, extra = _simulated(setup)
    deploy = _start(tmp_path, port, tmp_path / "run", 3600.0, extra)
    try:
        pids = _read_pids(deploy, 1 + len(plan) + len(process_names(setup)))
        watcher = subprocess.Popen(
            [str(ZENOH_CLI), "--connect", f"tcp/127.0.0.1:{port}", "--cfg",
             "scouting/multicast/enabled:false", "subscribe", "-k", "ltlswarm/**",
             "--decoder", "msgpack"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        )
        try:
            seen: set[str] = set()
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline and ("robot_state" not in seen or len(seen) < 3):
                line = watcher.stdout.readline()  # type: ignore[union-attr]
                if not line:
                    break
                try:
                    seen.add(str(json.loads(line).get("type")))
                except (json.JSONDecodeError, AttributeError):
                    continue
        finally:
            watcher.terminate()
            watcher.wait(10)
        assert "robot_state" in seen, seen
        _missions_over_the_router(port)
        os.kill(deploy.pid, signal.SIGINT)
        out, _ = deploy.communicate(timeout=60)
        assert "stopped before the mission's end; no report written" in out
        assert "deploy: stopped" in out and deploy.returncode == 1
        _assert_nothing_left(pids)
    finally:
        if deploy.poll() is None:
            deploy.kill()
            deploy.wait()
