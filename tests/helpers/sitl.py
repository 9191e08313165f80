"""SITL helpers for driver tests: free instance numbers, simulator processes."""

from __future__ import annotations

import random
import socket
import subprocess
import sys
import time
from pathlib import Path

from ltlswarm.drivers.mavlink_driver import MavlinkDriver
from ltlswarm.drivers.sitl.server import SitlServer, instance_port

REPO = Path(__file__).resolve().parents[2]
# Instances 3100..3899 (TCP 36760..44750) are this test area's; others use other ranges.
INSTANCE_RANGE = range(3100, 3900)


def port_is_free(port: int) -> bool:
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instances(count: int) -> list[int]:
    """`count` SITL instance numbers whose ports are free now, with distinct default
    system ids (`instance % 255 + 1`: two random picks of the range collided about once in
    ten runs of eight, and two vehicles then shared a sysid)."""
    found: list[int] = []
    candidates = list(INSTANCE_RANGE)
    random.shuffle(candidates)
    for instance in candidates:
        if instance % 255 in {f % 255 for f in found}:
            continue
        if port_is_free(instance_port(instance)):
            found.append(instance)
            if len(found) == count:
                return found
    raise RuntimeError("no free SITL instances in the test range")


def wait_for_port(port: int, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise TimeoutError(f"nothing listening on {port} after {timeout} s")


def start_sitl_process(vehicle_type: str, instance: int, speedup: float = 1.0,
                       ) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, "-m", "ltlswarm.tools.cli", "sitl", "--type", vehicle_type, "--instance",
         str(instance), "--speedup", str(speedup)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_port(instance_port(instance))
        time.sleep(0.2)
        if process.poll() is not None:  # it could not bind: someone else took the port
            raise RuntimeError(f"sitl instance {instance} exited with {process.returncode}")
    except (TimeoutError, RuntimeError):
        process.kill()
        raise
    return process


async def connected(server: SitlServer, vehicle_type: str = "copter", **options) -> MavlinkDriver:
    """A MAVLink driver connected to `server` (asserts the connection worked)."""
    driver = MavlinkDriver(f"{vehicle_type}-{server.port}", f"tcp:127.0.0.1:{server.port}",
                           vehicle_type=vehicle_type, time_scale=server.speedup, **options)
    outcome = await driver.connect()
    assert outcome.ok, outcome
    return driver
