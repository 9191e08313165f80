"""MavlinkDriver with local position: no-GPS vehicles, both sources together, bad telemetry."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import AsyncIterator

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from structlog.testing import capture_logs

from ltlswarm.drivers.base import OutcomeStatus, Site
from ltlswarm.drivers.geo import displacement, offset
from ltlswarm.drivers.mavlink_driver import MavlinkDriver
from ltlswarm.drivers.sitl.server import DEFAULT_HOME, SitlServer

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)

SPEEDUP = 10.0


@pytest.fixture
async def no_gps_copter() -> AsyncIterator[SitlServer]:
    server = SitlServer("copter", port=0, speedup=SPEEDUP, gps=False)
    await server.start()
    yield server
    await server.close()


@pytest.fixture
async def no_gps_rover() -> AsyncIterator[SitlServer]:
    server = SitlServer("rover", port=0, speedup=SPEEDUP, gps=False)
    await server.start()
    yield server
    await server.close()


async def connected(server: SitlServer, vehicle_type: str = "copter", **options) -> MavlinkDriver:
    driver = MavlinkDriver(f"{vehicle_type}-{server.port}", f"tcp:127.0.0.1:{server.port}",
                           vehicle_type=vehicle_type, time_scale=server.speedup, **options)
    outcome = await driver.connect()
    assert outcome.ok, outcome
    return driver


def true_ground_distance(server: SitlServer, site: Site) -> float:
    """Distance from the simulated vehicle's true position (home frame) to a site."""
    return math.hypot(server.vehicle.east - site.x, server.vehicle.north - site.y)


async def test_copter_without_gps_connects_and_goes_within_one_metre(
        no_gps_copter: SitlServer) -> None:
    """Only LOCAL_POSITION_NED (global targets refused by the vehicle): connect succeeds and
    goto reaches the site within 1 m using local NED targets."""
    driver = await connected(no_gps_copter)
    assert driver.home is None and not driver.has_global_fix
    assert driver.positions.global_fix is None and driver.positions.local_fix is not None
    site = Site(20.0, -15.0, 8.0)
    outcome = await driver.goto(site)
    assert outcome.ok, outcome
    assert true_ground_distance(no_gps_copter, site) <= 1.0
    assert abs(no_gps_copter.vehicle.altitude - 8.0) <= 1.0
    assert driver.state.distance_to(site) <= 1.0 and abs(driver.state.z - 8.0) <= 1.0
    assert driver.home is None  # not one GLOBAL_POSITION_INT arrived
    assert (await driver.hold()).ok
    await driver.close()


async def test_rover_without_gps_goto_and_route(no_gps_rover: SitlServer) -> None:
    """A no-GPS rover drives to a site, then flies a 3-waypoint route as guided gotos (the
    vehicle's mission stays untouched: mission items need lat/lon)."""
    driver = await connected(no_gps_rover, "rover")
    site = Site(-12.0, 9.0)
    assert (await driver.goto(site)).ok
    assert true_ground_distance(no_gps_rover, site) <= 1.0
    waypoints = [Site(0, 10), Site(8, 10), Site(8, 0)]
    outcome = await driver.perform("route", waypoints=waypoints)
    assert outcome.ok, outcome
    assert true_ground_distance(no_gps_rover, waypoints[-1]) <= 1.0
    assert len(no_gps_rover.vehicle.mission) == 1  # home only: nothing was uploaded
    await driver.close()


async def test_no_gps_rover_with_a_configured_local_origin(no_gps_rover: SitlServer) -> None:
    """World origin 10 m north, 5 m east of the EKF origin (given as local_origin): the
    driver reports and targets world coordinates; the vehicle's true position matches."""
    home = no_gps_rover.vehicle.home
    driver = await connected(no_gps_rover, "rover", origin=offset(home, 10.0, 5.0),
                             local_origin=home)
    assert abs(driver.state.x + 5.0) < 0.05 and abs(driver.state.y + 10.0) < 0.05
    site = Site(4.0, -3.0)
    assert (await driver.goto(site)).ok
    vehicle = no_gps_rover.vehicle
    assert math.hypot(vehicle.east - (site.x + 5.0), vehicle.north - (site.y + 10.0)) <= 1.0
    assert driver.state.distance_to(site) <= 1.0
    await driver.close()


async def test_global_and_local_agree_when_both_are_streamed(copter: SitlServer) -> None:
    """With both messages and an origin away from home, the two fixes agree within 5 cm in
    flight and hovering, and match the true position; a wrongly configured EKF origin
    shows up as a disagreement."""
    origin = offset(DEFAULT_HOME, 12.0, -7.0, 2.0)
    driver = await connected(copter, origin=origin)
    site = Site(10.0, 25.0, 9.0)
    gaps: list[float] = []  # in flight: global vs local for messages sent in the same tick

    async def compare_in_flight() -> None:
        async for _state in driver.states():
            g, loc = driver.positions.global_fix, driver.positions.local_fix
            if g is not None and loc is not None and abs(g.stamp - loc.stamp) < 0.02:
                gaps.append(math.dist((g.x, g.y, g.z), (loc.x, loc.y, loc.z)))

    watcher = asyncio.create_task(compare_in_flight())
    assert (await driver.goto(site)).ok
    watcher.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await watcher
    assert len(gaps) >= 10 and max(gaps) < 0.05, (len(gaps), max(gaps, default=None))
    await asyncio.sleep(1.0)  # hover: both messages describe the same still point
    truth_n, truth_e, truth_u = displacement(origin, copter.vehicle.position)
    fixes = driver.positions.global_fix, driver.positions.local_fix
    for fix in fixes:
        assert fix is not None
        assert math.dist((fix.x, fix.y, fix.z), (truth_e, truth_n, truth_u)) < 0.05
    published = fixes[0]  # the fresh global fix is the one in the state
    assert published is not None and driver.state.x == published.x
    await driver.close()

    skewed = await connected(copter, origin=origin, local_origin=offset(DEFAULT_HOME, 5.0, 0.0))
    await asyncio.sleep(0.6)
    global_fix, local_fix = skewed.positions.global_fix, skewed.positions.local_fix
    assert global_fix is not None and local_fix is not None
    assert local_fix.y - global_fix.y == pytest.approx(5.0, abs=0.05)
    await skewed.close()


async def test_falls_back_to_local_position_when_the_global_fix_stops(copter: SitlServer) -> None:
    """GPS lost mid-mission: after position_timeout the local fix takes over and goto still
    reaches the site within 1 m (with LOCAL_NED targets: the vehicle refuses global ones)."""
    driver = await connected(copter, position_timeout=1.0)
    assert driver.has_global_fix
    copter.vehicle.has_gps = False
    await asyncio.sleep(1.5)
    assert not driver.has_global_fix
    site = Site(-10.0, 8.0, 6.0)
    outcome = await driver.goto(site)
    assert outcome.ok, outcome
    assert true_ground_distance(copter, site) <= 1.0
    assert driver.state.distance_to(site) <= 1.0
    await driver.close()


async def test_garbage_position_values_are_ignored_and_logged(no_gps_copter: SitlServer) -> None:
    """NaN/inf LOCAL_POSITION_NED fields, impossible GLOBAL_POSITION_INT values, a NaN yaw and
    a 120 % battery are dropped with a logged reason; the state stays finite and true."""
    driver = await connected(no_gps_copter)
    nan, inf = float("nan"), float("inf")
    with capture_logs() as logs:
        for _ in range(3):
            for link in list(no_gps_copter.links):
                link.mav.local_position_ned_send(0, nan, 1.0, -2.0, nan, 0.0, 0.0)
                link.mav.local_position_ned_send(0, 1.0, inf, -2.0, 0.0, 0.0, 0.0)
                link.mav.global_position_int_send(0, 950_000_000, 10, 0, 0, 0, 0, 0, 0)
                link.mav.global_position_int_send(0, 0, 0, 584_000, 0, 0, 0, 0, 0)
                link.mav.attitude_send(0, 0.0, 0.0, nan, 0.0, 0.0, 0.0)
                link.mav.sys_status_send(0, 0, 0, 0, 12_000, 0, 120, 0, 0, 0, 0, 0, 0)
            await asyncio.sleep(0.2)
    reasons = [entry["reason"] for entry in logs if entry["event"] == "telemetry_ignored"]
    joined = " | ".join(reasons)
    for expected in ("LOCAL_POSITION_NED: non-finite x, vx", "LOCAL_POSITION_NED: non-finite y",
                     "GLOBAL_POSITION_INT: latitude/longitude out of range",
                     "GLOBAL_POSITION_INT: no position", "ATTITUDE: non-finite yaw",
                     "SYS_STATUS: battery_remaining above 100 % (120)"):
        assert expected in joined, joined
    assert len(reasons) == 6  # each reason logged once as a warning, repeats only counted
    assert driver.positions.ignored["LOCAL_POSITION_NED"] == 6
    assert driver.positions.ignored["GLOBAL_POSITION_INT"] == 6
    state = driver.state
    assert all(math.isfinite(v) for v in (state.x, state.y, state.z, state.heading_deg))
    assert math.hypot(state.x, state.y) < 0.1 and driver.home is None
    assert state.battery is not None and state.battery <= 1.0
    assert (await driver.goto(Site(3.0, 3.0, 3.0))).ok
    await driver.close()


async def test_connect_fails_without_any_position_message() -> None:
    """A vehicle that sends HEARTBEATs but no position message: connect FAILED naming both."""
    writers: list[asyncio.StreamWriter] = []

    async def heartbeats_only(_reader: asyncio.StreamReader,
                              writer: asyncio.StreamWriter) -> None:
        writers.append(writer)
        mav = mavlink.MAVLink(writer, srcSystem=1, srcComponent=1)
        with contextlib.suppress(ConnectionError):
            while not writer.is_closing():
                mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                   mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0,
                                   mavlink.MAV_STATE_STANDBY)
                await writer.drain()
                await asyncio.sleep(0.2)

    server = await asyncio.start_server(heartbeats_only, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    driver = MavlinkDriver("blind", f"tcp:127.0.0.1:{port}", connect_timeout=3.0)
    outcome = await driver.connect()
    assert outcome.status is OutcomeStatus.FAILED
    assert "GLOBAL_POSITION_INT" in outcome.reason and "LOCAL_POSITION_NED" in outcome.reason
    for writer in writers:
        writer.close()
    server.close()
    await server.wait_closed()
