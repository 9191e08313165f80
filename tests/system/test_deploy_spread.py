"""One mission spread over "machines": two `ltlswarm deploy --only ...` runs sharing a router
and a `--clock-start` (here both on loopback) run it to its report, as one deploy would.
(The plant missions' single deploy runs in tests/system/test_deploy_mission.py.)"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ltlswarm.tools.deploy_mission import selected

from helpers.zenoh_ports import free_port

pytestmark = pytest.mark.zenoh  # real sessions, routers or processes

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "configs" / "scenarios" / "first_run.toml"
NAMES = ["world", "cloud", "operator", "edge_g1", "robots-g1", "recorder"]


def test_only_selects_named_processes_in_start_order() -> None:
    """--only keeps the start order; None means everything with the router; unknown names
    are refused with the list of known ones."""
    assert selected(NAMES, None) == ["router", *NAMES]
    assert selected(NAMES, "recorder, router,world") == ["router", "world", "recorder"]
    with pytest.raises(ValueError, match=r"unknown process.*edge_g9.*known: router, world"):
        selected(NAMES, "edge_g9,world")
    with pytest.raises(ValueError, match="none given"):
        selected(NAMES, " , ")


def _deploy(config: Path, run_dir: Path, only: str, clock_start: float) -> subprocess.Popen[str]:
    command = [sys.executable, "-m", "ltlswarm.tools.cli", "deploy", str(config),
               "--report", str(run_dir),
               "--log-dir", str(run_dir / "logs"), "--only", only,
               "--clock-start", repr(clock_start)]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, text=True,
                            start_new_session=True)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_two_machines_run_one_mission(tmp_path: Path) -> None:
    """The first-run mission on kinematic bodies, spread: machine A runs router, world,
    cloud, operator and recorder; machine B the two edges and the two robots processes (no
    vehicle simulator). A writes the report (tasks found, no violation); B stops on its own
    after the mission's end; no child of either is left."""
    port = free_port()
    config = tmp_path / "deploy.toml"
    config.write_text(
        f'router = "tcp/127.0.0.1:{port}"\n[mission]\nscenario = "{SCENARIO}"\n'
        'speedup = 20.0\nduration_s = 160.0\nvehicles = "kinematic"\n'
    )
    start = time.time() + 15.0
    remote = "edge_alpha,edge_bravo,robots-alpha,robots-bravo"
    a = _deploy(config, tmp_path / "a", "router,world,cloud,operator,recorder", start)
    b = _deploy(config, tmp_path / "b", remote, start)
    try:
        out_a, _ = a.communicate(timeout=150)
        out_b, _ = b.communicate(timeout=60)
    finally:
        for proc in (a, b):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert a.returncode == 0, out_a
    assert b.returncode == 0 and "the mission has ended (its recorder runs elsewhere)" in out_b
    started = {out: _started(out) for out in (out_a, out_b)}
    assert sorted(started[out_a]) == ["cloud", "operator", "recorder", "router", "world"]
    assert sorted(started[out_b]) == sorted(remote.split(","))
    summary = json.loads((tmp_path / "a" / "run_summary.json").read_text())
    assert summary["found"] > 0 and summary["violations"] == 0, summary
    assert not (tmp_path / "b" / "report.json").exists()
    children = [pid for pids in started.values() for pid in pids.values()]
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(_alive(pid) for pid in children):
        time.sleep(0.1)
    assert not [pid for pid in children if _alive(pid)], "a child outlived its deploy"


def _started(out: str) -> dict[str, int]:
    """name -> pid of each `deploy: started NAME pid N` line."""
    names: dict[str, int] = {}
    for line in out.splitlines():
        if line.startswith("deploy: started"):
            _, _, name, _, pid = line.split()
            names[name] = int(pid)
    return names


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"
