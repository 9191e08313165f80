"""Fixtures for driver tests: in-process simulators on OS-chosen ports, free SITL instances."""

from __future__ import annotations

import logging
import random
import socket
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Iterator
from pathlib import Path

import pytest
import structlog

from drivers.quadruped.server import QuadrupedServer
from drivers.sitl.server import SitlServer, instance_port

REPO = Path(__file__).resolve().parents[2]
# Instances 3100..3899 (TCP 36760..44750) are this test area's; others use other ranges.
INSTANCE_RANGE = range(3100, 3900)

structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))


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
        [sys.executable, "-m", "tools.cli", "sitl", "--type", vehicle_type, "--instance",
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


@pytest.fixture
def sitl_processes() -> Iterator[list[subprocess.Popen]]:
    """A list the test appends SITL processes to; all are killed afterwards."""
    processes: list[subprocess.Popen] = []
    yield processes
    for process in processes:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=10)


@pytest.fixture
async def copter() -> AsyncIterator[SitlServer]:
    server = SitlServer("copter", port=0, speedup=10.0)
    await server.start()
    yield server
    await server.close()


@pytest.fixture
async def rover() -> AsyncIterator[SitlServer]:
    server = SitlServer("rover", port=0, speedup=10.0)
    await server.start()
    yield server
    await server.close()


@pytest.fixture
async def quadruped() -> AsyncIterator[QuadrupedServer]:
    server = QuadrupedServer(port=0, speedup=10.0)
    await server.start()
    yield server
    await server.close()
