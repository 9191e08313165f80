"""Driver for MAVLink vehicles (ArduPilot copter and rover; our `ltlswarm sitl` too).

Link: `MavlinkLink` (pymavlink on a thread). Liveness: the vehicle's HEARTBEAT is
watched; `missed_heartbeats` (5) periods without one, or a closed TCP stream, raise
the link-lost signal. Commands: COMMAND_LONG with COMMAND_ACK handling — each is sent up
to `command_retries` times with an incremented confirmation field until acknowledged;
DENIED/FAILED/UNSUPPORTED come back as REFUSED outcomes carrying the vehicle's
STATUSTEXT reason. Motion: GUIDED mode and SET_POSITION_TARGET_GLOBAL_INT while the
vehicle has a fresh global fix, SET_POSITION_TARGET_LOCAL_NED otherwise, re-sent each
second until within tolerance; routes: see `ltlswarm.drivers.mavlink_actions`.

Telemetry (`ltlswarm.drivers.mavlink_telemetry`, the base class): the driver requests only the
streams it reads (`STREAM_RATES_HZ`: positions 4 Hz, status and attitude 1 Hz, VFR_HUD
off). GLOBAL_POSITION_INT and LOCAL_POSITION_NED are combined by
`ltlswarm.drivers.mavlink_position.PositionTracker` (global while fresh, else local NED; invalid
values are ignored and logged with the reason).
Either message is enough to connect.

Coordinates: sites are world ENU metres around `origin` (a GeoPoint; default the
vehicle's home). `local_origin`: geodetic position of the vehicle's local NED origin
(default GPS_GLOBAL_ORIGIN if sent, else home).
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.base import Health, Outcome, OutcomeStatus, Site, wait_for
from ltlswarm.drivers.geo import GeoPoint
from ltlswarm.drivers.mavlink_actions import run_action
from ltlswarm.drivers.mavlink_command import CommandRefused, command_name, refusal_reason
from ltlswarm.drivers.mavlink_link import MavlinkLink
from ltlswarm.drivers.mavlink_mission import MissionUploadError
from ltlswarm.drivers.mavlink_position import PositionTracker
from ltlswarm.drivers.mavlink_telemetry import MavlinkTelemetry
from ltlswarm.drivers.sitl.modes import MODES

log = structlog.get_logger(__name__)

TARGET_MASK_POSITION = 0b0000_1111_1111_1000  # use x/y/z only
# Position at 4 Hz (GLOBAL_POSITION_INT, LOCAL_POSITION_NED), battery and attitude at 1 Hz,
# no VFR_HUD (EXTRA2: nothing we read). 0 stops a stream.
STREAM_RATES_HZ = {
    mavlink.MAV_DATA_STREAM_POSITION: 4,
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: 1,
    mavlink.MAV_DATA_STREAM_EXTRA1: 1,
    mavlink.MAV_DATA_STREAM_EXTRA2: 0,
}


class MavlinkDriver(MavlinkTelemetry):
    """One MAVLink vehicle. See the module docstring."""

    def __init__(self, robot_id: str, connection: str, *, vehicle_type: str = "copter",
                 origin: GeoPoint | None = None, time_scale: float = 1.0,
                 cruise_altitude: float = 10.0, max_speed: float = 2.0,
                 heartbeat_period: float = 1.0, missed_heartbeats: int = 5,
                 command_timeout: float = 1.0, command_retries: int = 3,
                 connect_timeout: float = 10.0, source_system: int = 255,
                 local_origin: GeoPoint | None = None, position_timeout: float = 2.0) -> None:
        super().__init__(robot_id, time_scale)
        if vehicle_type not in MODES:
            raise ValueError(f"vehicle_type must be copter or rover, got {vehicle_type!r}")
        if not position_timeout > 0:
            raise ValueError(f"position_timeout must be positive seconds, got {position_timeout!r}")
        self.platform = vehicle_type
        self.positions = PositionTracker(origin, local_origin, position_timeout)
        self.cruise_altitude = cruise_altitude
        self.max_speed = max_speed
        self.link_timeout = heartbeat_period * missed_heartbeats
        self.command_timeout = command_timeout
        self.command_retries = command_retries
        self.connect_timeout = connect_timeout
        self.link = MavlinkLink(connection, self._on_message, self._on_closed,
                                source_system=source_system)
        self.target: tuple[int, int] | None = None
        self._ignored_reasons: set[str] = set()
        self.last_heartbeat = 0.0
        self.armed = False
        self.mode = ""
        self.status_texts: list[str] = []
        self.text_count = 0
        self.reached: asyncio.Queue[int] = asyncio.Queue()
        self._acks: dict[int, asyncio.Future[int]] = {}
        self._mission_inbox: asyncio.Queue[Any] = asyncio.Queue()
        self._heartbeat_seen = asyncio.Event()
        self._tasks: list[asyncio.Task[None]] = []
        self._closing = False

    @property
    def actions(self) -> frozenset[str]:
        base = {"wait", "actuate", "route", "set_speed", "rtl"}
        return frozenset(base | ({"takeoff", "land"} if self.platform == "copter" else set()))

    # -- connection --------------------------------------------------------------------
    async def connect(self) -> Outcome:
        started = time.monotonic()
        try:
            await asyncio.wait_for(self.link.open(), self.connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            return Outcome(OutcomeStatus.FAILED, "connect", f"cannot open {self.link.connection}: "
                           f"{exc or type(exc).__name__}")
        # Our GCS heartbeat goes out first: over udpout the vehicle learns our address from it.
        self._start(self._send_heartbeats())
        try:
            await asyncio.wait_for(self._heartbeat_seen.wait(), self.connect_timeout)
        except TimeoutError:
            await self.close()
            return Outcome(OutcomeStatus.TIMEOUT, "connect",
                           f"no HEARTBEAT within {self.connect_timeout} s")
        self._start(self._watch_heartbeat())
        self._request_streams()
        await self.wait_for_state(lambda _s: self._positioned(), 5.0)
        if not self._positioned():
            await self.close()
            return Outcome(OutcomeStatus.FAILED, "connect",
                           "no valid GLOBAL_POSITION_INT or LOCAL_POSITION_NED received")
        log.info("mavlink_connected", robot=self.robot_id, target=self.target, mode=self.mode,
                 global_fix=self.has_global_fix)
        return Outcome.success("connect", time.monotonic() - started)

    async def close(self) -> None:
        self._closing = True
        self._cancel_active()
        for task in self._tasks:
            task.cancel()
        await self.link.close()

    def _positioned(self) -> bool:
        return self.positions.current(time.monotonic()) is not None

    def _start(self, coro: Any) -> None:
        self._tasks.append(asyncio.get_running_loop().create_task(coro))

    def _request_streams(self) -> None:
        """Ask for the telemetry we use, at the rates we need (per link, as ArduPilot's SRn
        parameters): every stream we do not read costs decoding time on a loaded host."""
        assert self.target is not None
        for stream, rate in STREAM_RATES_HZ.items():
            self.link.send("request_data_stream", *self.target, stream, rate, 1 if rate else 0)

    async def _watch_heartbeat(self) -> None:
        loop = asyncio.get_running_loop()
        while not self.failed.is_set():
            await asyncio.sleep(0.1)
            silence = loop.time() - self.last_heartbeat
            if silence > self.link_timeout:
                self._signal_failure(Health.LINK_LOST, f"no HEARTBEAT for {silence:.1f} s")

    async def _send_heartbeats(self) -> None:
        while not self.failed.is_set():
            self.link.send("heartbeat", mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                           mavlink.MAV_STATE_ACTIVE)
            await asyncio.sleep(1.0 if self._heartbeat_seen.is_set() else 0.25)

    def _on_closed(self, reason: str) -> None:
        if not self._closing:
            self._signal_failure(Health.LINK_LOST, reason)

    # -- commands ----------------------------------------------------------------------
    async def command(self, command: int, *params: float) -> None:
        """Send COMMAND_LONG until acknowledged; raise CommandRefused with the reason."""
        assert self.target is not None
        values = [*params, *([0.0] * (7 - len(params)))]
        name = command_name(command)
        texts_before = self.text_count
        for confirmation in range(self.command_retries):
            future: asyncio.Future[int] = asyncio.get_running_loop().create_future()
            self._acks[command] = future
            self.link.send("command_long", *self.target, command, confirmation, *values)
            try:
                result = await wait_for(future, self.command_timeout)
            except TimeoutError:
                log.info("command_ack_timeout", robot=self.robot_id, command=name,
                         attempt=confirmation + 1)
                continue
            finally:
                self._acks.pop(command, None)
            if result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS):
                return
            if result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED:
                await asyncio.sleep(self.command_timeout / 2)
                continue
            await asyncio.sleep(0.05)  # the STATUSTEXT with the reason follows the ack
            text = self.status_texts[-1] if self.text_count > texts_before else None
            raise CommandRefused(refusal_reason(name, result, text))
        raise CommandRefused(f"{name}: no COMMAND_ACK after {self.command_retries} attempts")

    async def set_mode(self, name: str) -> None:
        if self.mode == name:
            return
        number = MODES[self.platform][name]
        await self.command(mavlink.MAV_CMD_DO_SET_MODE,
                           mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        # ArduPilot acknowledges ACCEPTED only once the mode has changed; the next
        # HEARTBEAT will agree (and correct us if anything else changed it).
        self.mode = name
        self._update(mode=name)

    async def arm(self) -> None:
        if self.armed:
            return
        await self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self.armed = True  # ACCEPTED means armed on ArduPilot; HEARTBEAT confirms later
        self._update(armed=True)

    async def takeoff(self, altitude: float) -> None:
        """NAV_TAKEOFF (needs GUIDED and armed, as on ArduPilot) and climb to `altitude`."""
        await self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude)
        await self._until(lambda: self.rel_alt >= altitude - 0.5, altitude / 1.0)

    async def _until(self, condition: Any, sim_seconds: float) -> None:
        """Wait for `condition()` (checked each state) for a bounded time."""
        budget = sim_seconds * 3.0 / self.time_scale + 5.0
        if await self.wait_for_state(lambda _s: condition(), budget) is None:
            raise TimeoutError(f"condition not met within {budget:.1f} s")

    async def _airborne(self, altitude: float) -> None:
        await self.set_mode("GUIDED")
        await self.arm()
        if self.platform == "copter" and self.rel_alt < 0.5:
            await self.takeoff(altitude)

    def _site_geo(self, site: Site) -> tuple[float, float, float]:
        """(lat, lon, altitude above home) of a world-frame site."""
        return self.positions.site_geo(site, self.cruise_altitude)

    def _site_height(self, site: Site) -> float:
        """Target height of a site in the frame `rel_alt` is measured in."""
        return self.positions.site_height(site, self.cruise_altitude, time.monotonic())

    def _send_site_target(self, site: Site, height: float) -> None:
        """Guided position target: GLOBAL_INT with a fresh global fix, else LOCAL_NED."""
        assert self.target is not None
        if self.has_global_fix:
            lat, lon, _ = self._site_geo(site)
            self.link.send("set_position_target_global_int", 0, *self.target,
                           mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, TARGET_MASK_POSITION,
                           round(lat * 1e7), round(lon * 1e7), height, 0, 0, 0, 0, 0, 0, 0, 0)
            return
        north, east, _ = self.positions.world_to_local(site)
        self.link.send("set_position_target_local_ned", 0, *self.target,
                       mavlink.MAV_FRAME_LOCAL_NED, TARGET_MASK_POSITION,
                       north, east, -height, 0, 0, 0, 0, 0, 0, 0, 0)

    # -- Driver interface --------------------------------------------------------------
    async def goto(self, site: Site, *, speed: float | None = None, tolerance: float = 1.0,
                   timeout: float | None = None) -> Outcome:
        distance = self.state.distance_to(site)
        if timeout is None:
            timeout = (distance + 30.0) / min(speed or self.max_speed, self.max_speed) \
                * 3.0 / self.time_scale + 10.0
        return await self._supervised("goto", self._goto(site, speed, tolerance), timeout)

    async def _goto(self, site: Site, speed: float | None, tolerance: float) -> Outcome:
        try:
            await self._airborne(self._site_height(site))
            if speed is not None:
                await self.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, speed, -1)
            # Always command the site, even when we seem to be there already: the target
            # of a superseded goto stays in force on the vehicle, and our position may be a
            # telemetry period old.
            if self._superseded():
                return Outcome(OutcomeStatus.CANCELLED, "goto", "superseded")
            self._send_site_target(site, self._site_height(site))
            while not self._arrived(site, self._site_height(site), tolerance):
                height = self._site_height(site)  # the frame may change (global fix lost)
                if not self.armed or self.mode != "GUIDED":  # e.g. auto-disarmed, pilot took over
                    await self._airborne(height)
                if self._superseded():  # only the active command steers the vehicle
                    return Outcome(OutcomeStatus.CANCELLED, "goto", "superseded")
                self._send_site_target(site, height)
                await self.wait_for_state(
                    lambda _s: self._arrived(site, self._site_height(site), tolerance), 1.0)
        except (CommandRefused, TimeoutError) as exc:
            return Outcome.refused("goto", str(exc)) if isinstance(exc, CommandRefused) \
                else Outcome(OutcomeStatus.TIMEOUT, "goto", str(exc))
        return Outcome.success("goto")

    def _arrived(self, site: Site, rel_alt: float, tolerance: float) -> bool:
        if self.state.distance_to(site) > tolerance:
            return False
        return self.platform != "copter" or abs(self.rel_alt - rel_alt) <= tolerance

    async def hold(self) -> Outcome:
        return await self._supervised("hold", self._hold(), 10.0)

    async def _hold(self) -> Outcome:
        try:
            if self.platform == "rover":
                await self.set_mode("HOLD")
            elif not self.armed or self.rel_alt < 0.5:
                pass  # a copter on the ground holds by itself
            else:
                await self.set_mode("GUIDED")
                here = Site(self.state.x, self.state.y, self.state.z)
                self._send_site_target(here, self.rel_alt)
        except CommandRefused as exc:
            return Outcome.refused("hold", str(exc))
        return Outcome.success("hold")

    async def stop(self) -> Outcome:
        self._cancel_active()
        early = self._failure_outcome("stop")
        if early is not None:
            return early
        return await self.hold()

    async def perform(self, action: str, **args: Any) -> Outcome:
        if action not in self.actions:
            return Outcome.refused(action, f"{self.platform} cannot perform {action!r}; "
                                   f"it can: {', '.join(sorted(self.actions))}")
        return await self._supervised(action, run_action(self, action, args),
                                      args.get("timeout"))


__all__ = ["CommandRefused", "MavlinkDriver", "MissionUploadError"]
