"""One mission spread over "machines": two `ltlswarm deploy --only ...` runs sharing a router
and a `--clock-start` (here both on loopback) run it to its report, as one deploy would."""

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
SCENARIO = ROOT / "configs" / "scenarios" / "plant_hard.toml"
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
    """Machine A: router, world, cloud, operator, recorder; machine B: the 5 edges and the 5
    robots processes. A writes the report (tasks found, no violation); B stops on its own
    after the mission's end."""
    port = free_port()
    config = tmp_path / "deploy.toml"
    config.write_text(
        f'router = "tcp/127.0.0.1:{port}"\n[mission]\nscenario = "{SCENARIO}"\n'
        'speedup = 20.0\nduration_s = 120.0\nvehicles = "kinematic"\n'
    )
    start = time.time() + 20.0
    edges = ",".join([f"edge_g{k}" for k in range(1, 6)] + [f"robots-g{k}" for k in range(1, 6)])
    a = _deploy(config, tmp_path / "a", "router,world,cloud,operator,recorder", start)
    b = _deploy(config, tmp_path / "b", edges, start)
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
    assert out_a.count("deploy: started") == 5 and out_b.count("deploy: started") == 10
    summary = json.loads((tmp_path / "a" / "run_summary.json").read_text())
    assert summary["found"] > 0 and summary["violations"] == 0, summary
    assert not (tmp_path / "b" / "report.json").exists()
