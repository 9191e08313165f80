"""The `perform` actions of `MavlinkDriver`, one coroutine each.

- takeoff(altitude, arm=True): GUIDED, arm, NAV_TAKEOFF, climb (copters). With
  arm=False no mode change or arming is attempted: the vehicle judges the takeoff as is.
- land(): LAND mode, wait until disarmed on the ground (copters).
- wait(seconds): hold position for `seconds` of simulated time.
- actuate(payload, seconds, relay=0): a payload (sprayer, thrower, igniter, camera) is a
  relay as on ArduPilot: DO_SET_RELAY on, hold for `seconds`, DO_SET_RELAY off.
- route(waypoints=[Site|dict|(x, y[, z])...], accept_radius=0.5): upload the route with
  the mission protocol and fly it in AUTO (MISSION_START) until the last item is reached.
  Without a fresh global fix (local NED only) the waypoints are flown as guided gotos.
- set_speed(speed): DO_CHANGE_SPEED.
- rtl(): return to launch.

The actions see the driver through `ActionDriver` (what `MavlinkDriver` offers them), so
this module does not import the driver that runs it.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from typing import Any, Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.base import Outcome, OutcomeStatus, Site, VehicleState
from ltlswarm.drivers.geo import GeoPoint
from ltlswarm.drivers.mavlink_command import CommandRefused
from ltlswarm.drivers.mavlink_link import MavlinkLink
from ltlswarm.drivers.mavlink_mission import MissionUploadError, Waypoint, upload


class ActionDriver(Protocol):
    """The parts of `MavlinkDriver` the actions drive (see its methods for each)."""

    cruise_altitude: float
    max_speed: float
    time_scale: float
    command_timeout: float
    command_retries: int
    link: MavlinkLink
    target: tuple[int, int] | None
    reached: asyncio.Queue[int]
    _mission_inbox: asyncio.Queue[Any]

    @property
    def state(self) -> VehicleState: ...
    @property
    def rel_alt(self) -> float: ...
    @property
    def has_global_fix(self) -> bool: ...
    @property
    def home(self) -> GeoPoint | None: ...
    async def command(self, command: int, *params: float) -> None: ...
    async def set_mode(self, name: str) -> None: ...
    async def arm(self) -> None: ...
    async def takeoff(self, altitude: float) -> None: ...
    async def sim_sleep(self, sim_seconds: float) -> None: ...
    async def _until(self, condition: Callable[[], bool], sim_seconds: float) -> None: ...
    async def _hold(self) -> Outcome: ...
    async def _airborne(self, altitude: float) -> None: ...
    async def _goto(self, site: Site, speed: float | None, tolerance: float) -> Outcome: ...
    def _site_height(self, site: Site) -> float: ...
    def _site_geo(self, site: Site) -> tuple[float, float, float]: ...


def _number(args: dict[str, Any], key: str, default: float | None = None,
            low: float = 0.0, high: float = math.inf) -> float:
    value = args.get(key, default)
    if value is None:
        raise ValueError(f"missing argument {key!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{key} must be a finite number, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{key}={value} outside {low}..{high}")
    return float(value)


async def _takeoff(driver: ActionDriver, args: dict[str, Any]) -> None:
    altitude = _number(args, "altitude", driver.cruise_altitude, 0.5, 500.0)
    if driver.rel_alt >= 0.5:
        raise ValueError("already flying")
    if args.get("arm", True):
        await driver.set_mode("GUIDED")
        await driver.arm()
    await driver.takeoff(altitude)


async def _land(driver: ActionDriver, _args: dict[str, Any]) -> None:
    await driver.set_mode("LAND")
    await driver._until(lambda: driver.rel_alt < 0.2, driver.rel_alt + 5.0)


async def _wait(driver: ActionDriver, args: dict[str, Any]) -> None:
    seconds = _number(args, "seconds", 0.0)
    await driver._hold()
    await driver.sim_sleep(seconds)


async def _actuate(driver: ActionDriver, args: dict[str, Any]) -> None:
    seconds = _number(args, "seconds", 0.0)
    relay = int(_number(args, "relay", 0, 0, 15))
    await driver.command(mavlink.MAV_CMD_DO_SET_RELAY, relay, 1)
    try:
        await driver.sim_sleep(seconds)
    finally:
        await driver.command(mavlink.MAV_CMD_DO_SET_RELAY, relay, 0)


async def _route(driver: ActionDriver, args: dict[str, Any]) -> None:
    raw = args.get("waypoints")
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ValueError("route needs a non-empty list of waypoints")
    sites = [Site.from_value(value) for value in raw]
    radius = _number(args, "accept_radius", 0.5, 0.05, 100.0)
    await driver._airborne(driver._site_height(sites[0]))
    if not driver.has_global_fix:
        await _route_guided(driver, sites, radius)
        return
    await upload_route(driver, sites, radius)
    while not driver.reached.empty():  # MISSION_ITEM_REACHED from an earlier mission
        driver.reached.get_nowait()
    await driver.set_mode("AUTO")
    await driver.command(mavlink.MAV_CMD_MISSION_START, 1, 0)
    length = 0.0
    x, y = driver.state.x, driver.state.y
    for site in sites:
        length += site.horizontal_distance(x, y)
        x, y = site.x, site.y
    budget = (length / driver.max_speed + 10.0) * 3.0 / driver.time_scale + 10.0
    async with asyncio.timeout(budget):
        while await driver.reached.get() < len(sites):
            pass


async def upload_route(driver: ActionDriver, sites: list[Site], accept_radius: float) -> None:
    """Upload a route (home + one waypoint per site) with the mission protocol."""
    assert driver.target is not None and driver.home is not None
    items = [Waypoint(driver.home.lat, driver.home.lon, 0.0)]
    for site in sites:
        lat, lon, rel_alt = driver._site_geo(site)
        items.append(Waypoint(lat, lon, rel_alt, accept_radius=accept_radius))
    await upload(driver.link.send, driver._mission_inbox, driver.target, items,
                 timeout=driver.command_timeout * 1.5, retries=driver.command_retries + 2)


async def _route_guided(driver: ActionDriver, sites: list[Site], radius: float) -> None:
    """Without a global fix there is no lat/lon for mission items: goto each site in turn."""
    for number, site in enumerate(sites, 1):
        outcome = await driver._goto(site, None, radius)
        if outcome.status is OutcomeStatus.TIMEOUT:
            raise TimeoutError(f"waypoint {number}: {outcome.reason}")
        if not outcome.ok:
            raise ValueError(f"waypoint {number}: {outcome.reason}")


async def _set_speed(driver: ActionDriver, args: dict[str, Any]) -> None:
    speed = _number(args, "speed", None, 0.05, 100.0)
    await driver.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, speed, -1)


async def _rtl(driver: ActionDriver, _args: dict[str, Any]) -> None:
    await driver.set_mode("RTL")


ACTIONS = {"takeoff": _takeoff, "land": _land, "wait": _wait, "actuate": _actuate,
           "route": _route, "set_speed": _set_speed, "rtl": _rtl}


async def run_action(driver: ActionDriver, action: str, args: dict[str, Any]) -> Outcome:
    """Run one action; refusals and timeouts become outcomes with reasons."""
    try:
        await ACTIONS[action](driver, args)
    except (CommandRefused, MissionUploadError, ValueError) as exc:
        return Outcome.refused(action, str(exc))
    except TimeoutError as exc:
        return Outcome(OutcomeStatus.TIMEOUT, action, str(exc) or "timed out")
    return Outcome.success(action)
