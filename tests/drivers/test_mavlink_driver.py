"""MavlinkDriver against the simulated vehicles: goto, missions, refusals, link loss, scale."""

from __future__ import annotations

import asyncio
import contextlib
import random
import time

import pytest

from ltlswarm.drivers.base import Health, OutcomeStatus, Site
from ltlswarm.drivers.mavlink_driver import MavlinkDriver
from ltlswarm.drivers.sitl.server import SitlServer, instance_port

from helpers.sitl import connected, free_instances, start_sitl_process

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)

SPEEDUP = 10.0


def true_distance(server: SitlServer, driver: MavlinkDriver, site: Site) -> float:
    """Distance from the vehicle's true simulated position to the site (not telemetry)."""
    vehicle = server.vehicle
    return ((vehicle.east - site.x) ** 2 + (vehicle.north - site.y) ** 2) ** 0.5


async def test_copter_goto_reaches_within_one_metre(copter: SitlServer) -> None:
    """goto arms, takes off and flies to the site; the vehicle ends within 1 m of it."""
    driver = await connected(copter)
    site = Site(30.0, -20.0, 12.0)
    outcome = await driver.goto(site)
    assert outcome.ok, outcome
    assert true_distance(copter, driver, site) <= 1.0
    assert abs(copter.vehicle.altitude - 12.0) <= 1.0
    assert driver.state.armed and driver.state.mode == "GUIDED"
    assert driver.state.distance_to(site) <= 1.0
    await driver.close()


async def test_rover_goto_reaches_within_one_metre(rover: SitlServer) -> None:
    """A rover drives (no takeoff) to the site within 1 m."""
    driver = await connected(rover, "rover")
    site = Site(-25.0, 15.0)
    outcome = await driver.goto(site)
    assert outcome.ok, outcome
    assert true_distance(rover, driver, site) <= 1.0
    assert rover.vehicle.altitude == 0.0
    assert (await driver.hold()).ok and rover.vehicle.mode == "HOLD"
    await driver.close()


async def test_three_waypoint_mission_uploads_and_flies(copter: SitlServer) -> None:
    """route uploads home + 3 waypoints with the mission protocol and flies them in AUTO."""
    driver = await connected(copter)
    waypoints = [Site(15, 0, 10), Site(15, 15, 10), Site(0, 15, 8)]
    outcome = await driver.perform("route", waypoints=waypoints)
    assert outcome.ok, outcome
    mission = copter.vehicle.mission
    assert len(mission) == 4
    assert [round(item.alt, 3) for item in mission[1:]] == [10.0, 10.0, 8.0]
    assert copter.vehicle.mode == "AUTO"
    assert true_distance(copter, driver, waypoints[-1]) <= 1.0
    await driver.close()


async def test_rover_mission(rover: SitlServer) -> None:
    """A rover flies (drives) a 3-waypoint route too."""
    driver = await connected(rover, "rover")
    waypoints = [Site(10, 0), Site(10, 10), Site(0, 10)]
    outcome = await driver.perform("route", waypoints=waypoints)
    assert outcome.ok, outcome
    assert true_distance(rover, driver, waypoints[-1]) <= 1.0
    await driver.close()


async def test_takeoff_before_arming_is_refused_and_reported(copter: SitlServer) -> None:
    """NAV_TAKEOFF while disarmed in GUIDED: REFUSED with the vehicle's reason; nothing flies."""
    driver = await connected(copter)
    await driver.set_mode("GUIDED")
    outcome = await driver.perform("takeoff", altitude=10, arm=False)
    assert outcome.status is OutcomeStatus.REFUSED
    assert "DENIED" in outcome.reason and "not armed" in outcome.reason
    await asyncio.sleep(0.5)
    assert copter.vehicle.altitude == 0.0 and not copter.vehicle.armed
    await driver.close()


async def test_unknown_action_and_bad_arguments_refused(rover: SitlServer) -> None:
    """Rovers refuse takeoff; bad route arguments are refused with a reason."""
    driver = await connected(rover, "rover")
    outcome = await driver.perform("takeoff")
    assert outcome.status is OutcomeStatus.REFUSED and "rover" in outcome.reason
    outcome = await driver.perform("route", waypoints=[])
    assert outcome.status is OutcomeStatus.REFUSED and "waypoints" in outcome.reason
    outcome = await driver.perform("set_speed", speed=float("nan"))
    assert outcome.status is OutcomeStatus.REFUSED
    await driver.close()


async def test_actuate_switches_a_relay(copter: SitlServer) -> None:
    """actuate turns relay N on for the duration, then off (DO_SET_RELAY with acks)."""
    driver = await connected(copter)
    task = asyncio.create_task(driver.perform("actuate", payload="sprayer", seconds=5, relay=2))
    await asyncio.sleep(0.2)
    assert copter.vehicle.relays.get(2) == 1
    outcome = await task
    assert outcome.ok and copter.vehicle.relays[2] == 0
    await driver.close()


async def test_stop_cancels_goto_and_holds(copter: SitlServer) -> None:
    """stop() during goto: the goto returns CANCELLED and the copter holds where it is."""
    driver = await connected(copter)
    far = Site(400.0, 0.0, 10.0)
    task = asyncio.create_task(driver.goto(far))
    await driver.wait_for_state(lambda s: s.x > 10, 20.0)
    stopped = await driver.stop()
    result = await task
    assert stopped.ok and result.status is OutcomeStatus.CANCELLED
    await asyncio.sleep(0.5)
    here = copter.vehicle.east
    await asyncio.sleep(0.5)
    assert abs(copter.vehicle.east - here) < 0.05
    await driver.close()


async def test_goto_where_we_seem_to_be_overrides_a_superseded_target(copter: SitlServer) -> None:
    """A goto to the reported position, superseding a goto far away, stops the vehicle there
    (the old target must not stay in force because the site looked reached)."""
    driver = await connected(copter)
    assert (await driver.goto(Site(0.0, 0.0, 10.0))).ok  # airborne first
    far = Site(400.0, 0.0, 10.0)
    task = asyncio.create_task(driver.goto(far))
    await driver.wait_for_state(lambda s: s.x > 5, 20.0)
    here = Site(driver.state.x, driver.state.y)
    result = await driver.goto(here, tolerance=50.0)  # "arrived" at once by telemetry
    assert result.ok, result
    assert (await task).status is OutcomeStatus.CANCELLED
    await asyncio.sleep(3.0)  # 30 simulated seconds: the old target is 400 m away
    assert true_distance(copter, driver, here) <= 10.0
    await driver.close()


async def test_silent_vehicle_is_link_lost_after_five_heartbeats(copter: SitlServer) -> None:
    """When HEARTBEATs stop (link up, telemetry flowing), link-lost fires after 5 periods."""
    driver = await connected(copter)
    signals: list[tuple[Health, str]] = []
    driver.on_failure(lambda health, reason: signals.append((health, reason)))
    for link in copter.links:
        link.intervals["HEARTBEAT"] = None
    started = time.monotonic()
    await asyncio.wait_for(driver.failed.wait(), 10.0)
    waited = time.monotonic() - started
    assert 4.0 <= waited <= 6.5
    assert signals and signals[0][0] is Health.LINK_LOST and "HEARTBEAT" in signals[0][1]
    outcome = await driver.goto(Site(1, 1))
    assert outcome.status is OutcomeStatus.LINK_LOST
    await driver.close()


@pytest.mark.slow
async def test_killed_vehicle_process_reported_link_lost_within_5s(sitl_processes: list) -> None:
    """SIGKILL the `ltlswarm sitl` process mid-goto: LINK_LOST signal and outcome within 5 s."""
    (instance,) = free_instances(1)
    process = start_sitl_process("copter", instance, speedup=SPEEDUP)
    sitl_processes.append(process)
    driver = MavlinkDriver("victim", f"tcp:127.0.0.1:{instance_port(instance)}",
                           time_scale=SPEEDUP)
    assert (await driver.connect()).ok
    goto = asyncio.create_task(driver.goto(Site(500, 0, 10)))
    await driver.wait_for_state(lambda s: s.z > 2, 20.0)
    process.kill()
    killed = time.monotonic()
    await asyncio.wait_for(driver.failed.wait(), 5.0)
    outcome = await asyncio.wait_for(goto, 5.0)
    assert time.monotonic() - killed < 5.0
    assert outcome.status is OutcomeStatus.LINK_LOST
    assert driver.state.health is Health.LINK_LOST
    await driver.close()


@pytest.mark.slow
async def test_eight_vehicles_at_once(sitl_processes: list) -> None:
    """Eight `ltlswarm sitl` processes (5 copters, 3 rovers), eight drivers, all goto at once."""
    instances = free_instances(8)
    kinds = ["copter"] * 5 + ["rover"] * 3
    for kind, instance in zip(kinds, instances, strict=True):
        sitl_processes.append(start_sitl_process(kind, instance, speedup=SPEEDUP))
    drivers = [MavlinkDriver(f"r{i}", f"tcp:127.0.0.1:{instance_port(n)}", vehicle_type=kind,
                             time_scale=SPEEDUP)
               for i, (kind, n) in enumerate(zip(kinds, instances, strict=True))]
    connects = await asyncio.gather(*(d.connect() for d in drivers))
    assert all(o.ok for o in connects), connects
    assert len({d.target for d in drivers}) == 8  # eight distinct system ids
    rng = random.Random(3)
    sites = [Site(rng.uniform(-30, 30), rng.uniform(-30, 30), 10.0) for _ in drivers]
    outcomes = await asyncio.gather(*(d.goto(s) for d, s in zip(drivers, sites, strict=True)))
    assert all(o.ok for o in outcomes), outcomes
    for driver, site in zip(drivers, sites, strict=True):
        assert driver.state.distance_to(site) <= 1.0
    for driver in drivers:
        await driver.close()


async def test_driver_survives_garbage_from_the_vehicle_port() -> None:
    """A 'vehicle' that interleaves random bytes with real MAVLink still connects and is tracked."""
    server = SitlServer("copter", port=0, speedup=SPEEDUP)
    await server.start()
    rng = random.Random(11)

    async def spray_garbage() -> None:
        while True:
            for link in list(server.links):
                link.writer.write(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 200))))
                if rng.random() < 0.2:  # fake frame starts with wild lengths
                    link.writer.write(bytes([rng.choice((0xFD, 0xFE)), rng.getrandbits(8)]))
            await asyncio.sleep(0.05)

    noise = asyncio.create_task(spray_garbage())
    try:
        driver = await connected(server)
        await asyncio.sleep(3.0)  # telemetry under noise for three seconds
        assert driver.link._thread is not None and driver.link._thread.is_alive()
        assert not driver.failed.is_set()
        noise.cancel()
        outcome = await driver.goto(Site(10, 5, 6))
        assert outcome.ok, outcome
        await driver.close()
    finally:
        noise.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await noise
        await server.close()


async def test_connect_failures_are_outcomes() -> None:
    """No listener: connect FAILED with a reason; a bad connection string is a ValueError."""
    (instance,) = free_instances(1)
    driver = MavlinkDriver("nobody", f"tcp:127.0.0.1:{instance_port(instance)}",
                           connect_timeout=3.0)
    outcome = await driver.connect()
    assert outcome.status is OutcomeStatus.FAILED and "cannot open" in outcome.reason
    with pytest.raises(ValueError, match="connection string"):
        MavlinkDriver("bad", "http://127.0.0.1:5760")


def free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


async def test_udpin_connection_string(copter: SitlServer) -> None:
    """The vehicle sends to our UDP port (udpclient); the driver listens with udpin: and flies."""
    port = free_udp_port()
    driver = MavlinkDriver("udp-in", f"udpin:127.0.0.1:{port}", time_scale=copter.speedup)
    connecting = asyncio.create_task(driver.connect())
    await asyncio.sleep(0.3)
    await copter.add_udp(f"127.0.0.1:{port}", listen=False)
    outcome = await connecting
    assert outcome.ok, outcome
    assert (await driver.goto(Site(5, 5, 5))).ok
    await driver.close()


async def test_udpout_connection_string(rover: SitlServer) -> None:
    """The vehicle listens on UDP; the driver reaches it with udpout: (its heartbeat goes first)."""
    port = await rover.add_udp("127.0.0.1:0", listen=True)
    driver = MavlinkDriver("udp-out", f"udpout:127.0.0.1:{port}", vehicle_type="rover",
                           time_scale=rover.speedup)
    outcome = await driver.connect()
    assert outcome.ok, outcome
    assert (await driver.goto(Site(-5, 5))).ok
    await driver.close()


async def test_connect_to_something_that_is_not_a_vehicle() -> None:
    """A TCP peer that only sends junk: connect times out with a reason, nothing raises."""
    rng = random.Random(2)

    async def junk_peer(_reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        with contextlib.suppress(ConnectionError):
            for _ in range(40):
                writer.write(bytes(rng.getrandbits(8) for _ in range(256)))
                await writer.drain()
                await asyncio.sleep(0.05)
        writer.close()

    server = await asyncio.start_server(junk_peer, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    driver = MavlinkDriver("confused", f"tcp:127.0.0.1:{port}", connect_timeout=1.5)
    outcome = await driver.connect()
    assert outcome.status is OutcomeStatus.TIMEOUT and "HEARTBEAT" in outcome.reason
    server.close()
    await server.wait_closed()
