"""Telemetry side of `MavlinkDriver`: every message from the vehicle becomes state.

`MavlinkTelemetry` is the base class `MavlinkDriver` builds on. It decodes HEARTBEAT
(target system, armed, mode, system status → failure signal), the position messages
(GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE, GPS_GLOBAL_ORIGIN, combined by
`ltlswarm.drivers.mavlink_position.PositionTracker`), SYS_STATUS (battery; DEGRADED below 10 %),
COMMAND_ACK (resolves the pending command's future), the mission-protocol replies,
MISSION_ITEM_REACHED and STATUSTEXT. Messages from other systems are ignored, and so is
any value that fails validation: the reason is logged (a warning the first time, debug
after that) and counted in `positions.ignored`.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import replace
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.base import Driver, Health
from ltlswarm.drivers.geo import GeoPoint
from ltlswarm.drivers.mavlink_link import MavlinkLink
from ltlswarm.drivers.mavlink_position import MESSAGES as POSITION_MESSAGES
from ltlswarm.drivers.mavlink_position import PositionTracker
from ltlswarm.drivers.sitl.modes import mode_name

log = structlog.get_logger(__name__)

GCS_TYPES = (mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER)
MISSION_MESSAGES = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
ROVER_TYPES = (mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_TYPE_SURFACE_BOAT)


class MavlinkTelemetry(Driver):
    """Message handlers and derived state; the attributes are set by `MavlinkDriver`."""

    positions: PositionTracker
    link: MavlinkLink
    target: tuple[int, int] | None
    last_heartbeat: float
    armed: bool
    mode: str
    status_texts: list[str]
    text_count: int
    reached: asyncio.Queue[int]
    _acks: dict[int, asyncio.Future[int]]
    _mission_inbox: asyncio.Queue[Any]
    _heartbeat_seen: asyncio.Event
    _ignored_reasons: set[str]

    @property
    def origin(self) -> GeoPoint | None:
        """The world frame's geodetic origin (configured, or the vehicle's home)."""
        return self.positions.origin

    @property
    def home(self) -> GeoPoint | None:
        """The vehicle's home, from its first valid GLOBAL_POSITION_INT (None without one)."""
        return self.positions.home

    @property
    def rel_alt(self) -> float:
        """Height above home (global fix) or above the EKF origin (local fix), metres."""
        fix = self.positions.current(time.monotonic())
        return fix.height if fix is not None else 0.0

    @property
    def has_global_fix(self) -> bool:
        """True while GLOBAL_POSITION_INT is fresh: targets and missions use lat/lon."""
        return self.positions.has_global(time.monotonic())

    # -- telemetry ---------------------------------------------------------------------
    def _on_message(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._on_heartbeat(msg)
            return
        if self.target is None or msg.get_srcSystem() != self.target[0]:
            return
        if kind in POSITION_MESSAGES:
            self._on_position(msg)
        elif kind == "SYS_STATUS":
            if msg.battery_remaining > 100:
                self._ignored("SYS_STATUS: battery_remaining above 100 % "
                              f"({msg.battery_remaining})")
                return
            battery = None if msg.battery_remaining < 0 else msg.battery_remaining / 100.0
            degraded = battery is not None and battery < 0.1
            self._update(battery=battery, health=Health.DEGRADED if degraded else Health.OK)
        elif kind == "COMMAND_ACK":
            if getattr(msg, "target_system", 0) not in (0, self.link.source_system):
                return  # an answer to another ground station
            future = self._acks.get(msg.command)
            if future is not None and not future.done():
                future.set_result(msg.result)
        elif kind in MISSION_MESSAGES:
            self._mission_inbox.put_nowait(msg)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.put_nowait(msg.seq)
        elif kind == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            self.status_texts = [*self.status_texts[-9:], text.rstrip("\0")]
            self.text_count += 1
            log.info("vehicle_text", robot=self.robot_id, text=self.status_texts[-1])

    def _on_heartbeat(self, msg: Any) -> None:
        if msg.type in GCS_TYPES or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.target is None:
            self.target = source
            if msg.type in ROVER_TYPES and self.platform != "rover":
                log.warning("vehicle_type_mismatch", robot=self.robot_id, configured=self.platform)
        elif source[0] != self.target[0]:
            return
        self.last_heartbeat = asyncio.get_running_loop().time()
        self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.mode = mode_name(self.platform, msg.custom_mode) or str(msg.custom_mode)
        failed = msg.system_status in (mavlink.MAV_STATE_EMERGENCY,
                                       mavlink.MAV_STATE_FLIGHT_TERMINATION)
        self._heartbeat_seen.set()
        self._update(armed=self.armed, mode=self.mode)
        if failed:
            self._signal_failure(Health.FAILED,
                                 f"vehicle reports system status {msg.system_status}")

    def _on_position(self, msg: Any) -> None:
        now = time.monotonic()
        tracker = self.positions
        reason = tracker.take(msg, now)
        if reason is not None:
            self._ignored(reason)
            return
        fix = tracker.current(now)
        if fix is None:
            return
        heading = tracker.heading(now)
        self._update(x=fix.x, y=fix.y, z=fix.z, speed=tracker.speed,
                     heading_deg=self.state.heading_deg if heading is None else heading)

    def _ignored(self, reason: str) -> None:
        """Log a telemetry value we refuse to use: a warning the first time, then debug."""
        key = reason.split(" (")[0]  # without the values
        first = key not in self._ignored_reasons
        self._ignored_reasons.add(key)
        (log.warning if first else log.debug)("telemetry_ignored", robot=self.robot_id,
                                              reason=reason)

    def _update(self, **fields: Any) -> None:
        if self.failed.is_set():
            fields.pop("health", None)
        self._publish(replace(self.state, stamp=time.monotonic(), **fields))

