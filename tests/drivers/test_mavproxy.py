"""A real ground station (MAVProxy from PyPI) flies `ltlswarm sitl`: guided, armed, climbing."""

from __future__ import annotations

import os
import queue
import subprocess
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from ltlswarm.drivers.sitl.server import instance_port

from helpers.sitl import free_instances, start_sitl_process

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)

MAVPROXY = Path(__file__).resolve().parents[2] / ".venv" / "bin" / "mavproxy.py"


class Console:
    """MAVProxy's stdout, line by line, with waits for expected text."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.put(line)

    def wait_for(self, text: str, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            self.seen.append(line)
            if text in line:
                return True
        return False

    def send(self, command: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(command + "\n")
        self.process.stdin.flush()


@pytest.mark.slow
@pytest.mark.skipif(not MAVPROXY.exists(), reason="MAVProxy is not installed in .venv")
def test_mavproxy_guided_arm_takeoff(sitl_processes: list, tmp_path: Path) -> None:
    """MAVProxy, fed commands on stdin, arms our copter in GUIDED and it climbs toward 10 m."""
    (instance,) = free_instances(1)
    sitl_processes.append(start_sitl_process("copter", instance, speedup=1.0))
    port = instance_port(instance)
    mavproxy = subprocess.Popen(
        [str(MAVPROXY), "--master", f"tcp:127.0.0.1:{port}", "--no-state", "--streamrate", "4"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env={**os.environ, "HOME": str(tmp_path)})
    console = Console(mavproxy)
    try:
        assert console.wait_for("online system"), "".join(console.seen)
        console.send("mode guided")
        assert console.wait_for("Mode GUIDED"), "".join(console.seen)
        console.send("arm throttle")
        assert console.wait_for("ARMED"), "".join(console.seen)
        console.send("takeoff 10")
        assert console.wait_for("NAV_TAKEOFF: ACCEPTED"), "".join(console.seen)

        watcher = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=251,
                                             retries=1)
        heartbeat = watcher.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert heartbeat.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        assert mavutil.mode_string_v10(heartbeat) == "GUIDED"
        first = watcher.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
        time.sleep(1.5)
        later = None
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            later = watcher.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1)
        watcher.close()
        assert first is not None and later is not None
        assert later.relative_alt > first.relative_alt + 1000, (first, later)
        assert later.vz < 0  # NED: climbing
        console.send("exit")
        assert mavproxy.stdin is not None
        mavproxy.stdin.close()  # the input loop ends on EOF
        mavproxy.wait(timeout=15)
    finally:
        if mavproxy.poll() is None:
            mavproxy.kill()
            mavproxy.wait(timeout=10)
