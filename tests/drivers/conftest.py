"""Fixtures for driver tests: in-process simulators on OS-chosen ports, free SITL instances."""

from __future__ import annotations

import logging
import subprocess
from collections.abc import AsyncIterator, Iterator

import pytest
import structlog

from ltlswarm.drivers.quadruped.server import QuadrupedServer
from ltlswarm.drivers.sitl.server import SitlServer

structlog.configure(wrapper_class=structlog.make_filtering_bound_logger(logging.WARNING))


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
