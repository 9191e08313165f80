"""`ltlswarm deploy CONFIG`: one mission as OS processes through one Zenoh router.

Starts the embedded router (unless the config says one already runs), waits until it
accepts connections, then `ltlswarm actor --deploy CONFIG --id NAME` for every process of
the mission (`actors.deploy.process`: world, cloud, operator, one edge per group, one
robots process per group, the recorder) and one simulator per simulated vehicle, all with
one `--clock-start` (simulated time 0 is `startup_s` after launch). It prints one line per
child (`deploy: started <id> pid <pid>`), reports a child that exits, and restarts nothing
by itself: bring a process back with the `ltlswarm actor` command it prints. When the
recorder has written the report into the run directory at the mission's end, deploy stops
everything and prints the summary; exit 0 when report.json was written.

All children live in one process group of their own, and each asks the kernel to send it
SIGTERM if deploy dies (PR_SET_PDEATHSIG, set by the child itself as it starts: a
`preexec_fn` in a process that has threads can deadlock the fork), so nothing is orphaned
even if deploy is killed.
On Ctrl-C or SIGTERM, deploy sends SIGTERM to the processes, then to the router, waits up
to `--grace` seconds, kills what is left, and exits.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ltlswarm.tools.arg_types import non_negative_seconds
from ltlswarm.tools.stop_signals import PARENT_PID_ENV


@dataclass
class Child:
    """One started process."""

    name: str  # actor id, or "router"
    process: subprocess.Popen[bytes]
    reported: bool = False  # its exit was already reported


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", help="deploy config (TOML), e.g. configs/deploy/plant.toml")
    parser.add_argument(
        "--duration",
        type=non_negative_seconds,
        default=0.0,
        help="seconds to run (default: until Ctrl-C)",
    )
    parser.add_argument(
        "--grace",
        type=non_negative_seconds,
        default=5.0,
        help="seconds children get to stop before they are killed",
    )
    parser.add_argument(
        "--log-dir",
        default=None,
        help="write each child's stderr to DIR/<id>.log (default: inherit)",
    )
    parser.add_argument("--log-level", default="warning", help="children's JSON log level")
    mission = parser.add_argument_group("the mission")
    mission.add_argument("--report", help="run directory for report.json (default: config's)")
    mission.add_argument("--mission-duration", type=float, help="simulated seconds of the mission")
    mission.add_argument("--speedup", type=float, help="simulated seconds per wall second")
    mission.add_argument("--seed", type=int, help="world seed (default: the scenario's)")
    mission.add_argument("--startup", type=float, help="wall seconds from launch to sim time 0")
    mission.add_argument(
        "--only",
        help="comma-separated processes to start on this machine (router, world, cloud, "
        "operator, edge_gN, robots-gN, recorder; robots-gN brings its vehicle simulators): "
        "spread one mission over machines, every machine with the same --clock-start",
    )
    mission.add_argument(
        "--clock-start",
        type=float,
        help="wall time (Unix s) of simulated time 0 (default: launch + startup); give every "
        "machine of a spread deployment the same value (clocks synchronised, e.g. NTP)",
    )


def _wait_for_port(endpoint: str, timeout: float, router: Child | None) -> bool:
    """True once a TCP endpoint like tcp/127.0.0.1:7447 accepts connections."""
    host, _, port = endpoint.split("/", 1)[1].rpartition(":")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if router is not None and router.process.poll() is not None:
            return False
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.1)
    return False


class Deployment:
    """Starts and stops the children of one deployment."""

    def __init__(self, log_dir: Path | None, log_level: str) -> None:
        self.children: list[Child] = []
        self.group: int | None = None  # process group id of the children
        self.log_dir = log_dir
        self.log_level = log_level

    def start(self, name: str, argv: list[str]) -> Child:
        """Start one child in the children's process group."""
        stderr = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            stderr = open(self.log_dir / f"{name}.log", "ab")  # noqa: SIM115 - child keeps it
        process = subprocess.Popen(
            [sys.executable, "-m", "ltlswarm.tools.cli", *argv, "--log-level", self.log_level],
            stdin=subprocess.DEVNULL,
            stderr=stderr,
            env={**os.environ, PARENT_PID_ENV: str(os.getpid())},
            process_group=0 if self.group is None else self.group,
        )
        if self.group is None:
            self.group = process.pid
        child = Child(name, process)
        self.children.append(child)
        print(f"deploy: started {name} pid {process.pid}", flush=True)
        return child

    def report_exits(self) -> None:
        """Print a line for each child that exited since the last call."""
        for child in self.children:
            code = child.process.poll()
            if code is not None and not child.reported:
                child.reported = True
                print(
                    f"deploy: {child.name} (pid {child.process.pid}) exited with {code}; "
                    "not restarted",
                    flush=True,
                )

    def stop(self, grace: float) -> None:
        """SIGTERM actors, then the router; SIGKILL whatever outlives `grace`."""
        actors = [c for c in self.children if c.name != "router"]
        routers = [c for c in self.children if c.name == "router"]
        for batch in (actors, routers):
            for child in batch:
                if child.process.poll() is None:
                    child.process.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + grace
            for child in batch:
                try:
                    child.process.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    child.process.kill()
                    child.process.wait()
        if self.group is not None:
            with contextlib.suppress(ProcessLookupError):  # whatever a child started goes too
                os.killpg(self.group, signal.SIGKILL)


def run(args: argparse.Namespace) -> int:
    from ltlswarm.tools.deploy_mission import run_mission

    return run_mission(args, Deployment, _wait_for_port)
