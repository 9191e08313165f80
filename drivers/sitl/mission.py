"""The vehicle side of the MAVLink mission protocol, for one connection.

Upload: MISSION_COUNT → we send MISSION_REQUEST_INT for each seq (re-requesting after
a timeout, bounded), the ground station answers MISSION_ITEM_INT (or legacy
MISSION_ITEM), and the last item gets MISSION_ACK. Download: MISSION_REQUEST_LIST →
MISSION_COUNT, then one item per MISSION_REQUEST_INT / MISSION_REQUEST. Item 0 is home,
as in ArduPilot. Only the plain mission type is stored; fence and rally lists are
reported empty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.sitl.vehicle import MissionItem, Refusal, SimVehicle

log = structlog.get_logger(__name__)

MAX_ITEMS = 700
REQUEST_TIMEOUT_S = 1.0
MAX_REQUEST_RETRIES = 5
GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
ABSOLUTE_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})


@dataclass
class _Upload:
    count: int
    items: list[MissionItem] = field(default_factory=list)
    requested_at: float = 0.0
    retries: int = 0


def item_from_message(msg: Any, home_alt: float) -> MissionItem:
    """A MissionItem from MISSION_ITEM_INT or MISSION_ITEM; ValueError if unusable."""
    is_int = msg.get_type() == "MISSION_ITEM_INT"
    lat = msg.x / 1e7 if is_int else float(msg.x)
    lon = msg.y / 1e7 if is_int else float(msg.y)
    alt = float(msg.z)
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise ValueError("non-finite coordinate")
    # NaN parameters mean "unchanged / default" in MAVLink (e.g. yaw); store them as 0.
    p1, p2, p3, p4 = (v if math.isfinite(v) else 0.0
                      for v in (msg.param1, msg.param2, msg.param3, msg.param4))
    navigates = msg.command in (16, 19, 21, 22) and not (msg.command in (21, 22) and lat == 0)
    if navigates:
        if msg.frame not in GLOBAL_FRAMES:
            raise ValueError(f"frame {msg.frame} not supported")
        if not (-90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
            raise ValueError(f"coordinates {lat},{lon} invalid")
    if msg.frame in ABSOLUTE_FRAMES:
        alt -= home_alt
    return MissionItem(msg.command, lat, lon, alt, p1, p2, p3, p4, msg.frame, msg.autocontinue)


class MissionEndpoint:
    """Mission protocol state for one ground-station connection."""

    def __init__(self, mav: Any, vehicle: SimVehicle) -> None:
        self.mav = mav
        self.vehicle = vehicle
        self.upload: _Upload | None = None
        self.peer: tuple[int, int] = (255, 0)

    def handle(self, msg: Any, now: float) -> bool:
        """Handle a mission message; False when `msg` is not one."""
        kind = msg.get_type()
        self.peer = (msg.get_srcSystem(), msg.get_srcComponent())
        handler = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_ACK": lambda _m, _n: None,
        }.get(kind)
        if handler is None:
            return False
        handler(msg, now)
        return True

    def tick(self, now: float) -> None:
        """Re-request a missing item, or give the upload up after bounded retries."""
        upload = self.upload
        if upload is None or now - upload.requested_at < REQUEST_TIMEOUT_S:
            return
        if upload.retries >= MAX_REQUEST_RETRIES:
            log.warning("mission_upload_abandoned", received=len(upload.items), count=upload.count)
            self._ack(mavlink.MAV_MISSION_OPERATION_CANCELLED)
            self.upload = None
            return
        upload.retries += 1
        self._request(len(upload.items), now)

    # -- upload ------------------------------------------------------------------
    def _on_count(self, msg: Any, now: float) -> None:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != mavlink.MAV_MISSION_TYPE_MISSION:
            accepted = msg.count == 0
            self._ack(mavlink.MAV_MISSION_ACCEPTED if accepted else mavlink.MAV_MISSION_UNSUPPORTED,
                      mission_type)
            return
        if msg.count > MAX_ITEMS:
            self._ack(mavlink.MAV_MISSION_NO_SPACE)
            return
        if msg.count == 0:
            self.vehicle.set_mission([])
            self.upload = None
            self._ack(mavlink.MAV_MISSION_ACCEPTED)
            return
        self.upload = _Upload(msg.count)
        self._request(0, now)

    def _on_item(self, msg: Any, now: float) -> None:
        upload = self.upload
        if upload is None:
            if msg.current == 2:  # ArduPilot's guided "fly to" item
                self._guided_item(msg)
            return
        if getattr(msg, "mission_type", 0) != mavlink.MAV_MISSION_TYPE_MISSION:
            return
        if msg.seq != len(upload.items):
            self._request(len(upload.items), now)
            return
        try:
            upload.items.append(item_from_message(msg, self.vehicle.home.alt))
        except ValueError as exc:
            log.info("mission_item_rejected", seq=msg.seq, reason=str(exc))
            self._ack(mavlink.MAV_MISSION_INVALID)
            self.upload = None
            return
        if len(upload.items) < upload.count:
            self._request(len(upload.items), now)
            return
        self.vehicle.set_mission(upload.items)
        self.upload = None
        self._ack(mavlink.MAV_MISSION_ACCEPTED)

    def _guided_item(self, msg: Any) -> None:
        try:
            item = item_from_message(msg, self.vehicle.home.alt)
            self.vehicle.set_global_target(item.lat, item.lon, item.alt)
            result = mavlink.MAV_MISSION_ACCEPTED
        except (ValueError, Refusal) as exc:
            log.info("guided_item_rejected", reason=str(exc))
            result = mavlink.MAV_MISSION_ERROR
        self._ack(result)

    def _request(self, seq: int, now: float) -> None:
        assert self.upload is not None
        self.upload.requested_at = now
        self.mav.mission_request_int_send(self.peer[0], self.peer[1], seq,
                                          mavlink.MAV_MISSION_TYPE_MISSION)

    def _ack(self, result: int, mission_type: int = 0) -> None:
        self.mav.mission_ack_send(self.peer[0], self.peer[1], result, mission_type)

    # -- download ----------------------------------------------------------------
    def _on_request_list(self, msg: Any, _now: float) -> None:
        mission_type = getattr(msg, "mission_type", 0)
        count = len(self.vehicle.mission) if mission_type == 0 else 0
        self.mav.mission_count_send(self.peer[0], self.peer[1], count, mission_type)

    def _on_request(self, msg: Any, _now: float) -> None:
        mission_type = getattr(msg, "mission_type", 0)
        mission = self.vehicle.mission
        if mission_type != 0 or not 0 <= msg.seq < len(mission):
            self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        item = mission[msg.seq]
        current = 1 if msg.seq == self.vehicle.mission_current else 0
        frame = item.frame if msg.seq else mavlink.MAV_FRAME_GLOBAL
        alt = item.alt + (self.vehicle.home.alt if msg.seq == 0 else 0.0)
        if msg.get_type() == "MISSION_REQUEST_INT":
            self.mav.mission_item_int_send(
                self.peer[0], self.peer[1], msg.seq, frame, item.command, current,
                item.autocontinue, item.param1, item.param2, item.param3, item.param4,
                round(item.lat * 1e7), round(item.lon * 1e7), alt, 0)
        else:
            self.mav.mission_item_send(
                self.peer[0], self.peer[1], msg.seq, frame, item.command, current,
                item.autocontinue, item.param1, item.param2, item.param3, item.param4,
                item.lat, item.lon, alt, 0)

    def _on_clear(self, msg: Any, _now: float) -> None:
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type == 0:
            self.vehicle.set_mission([])
        self._ack(mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _on_set_current(self, msg: Any, _now: float) -> None:
        if 0 < msg.seq < len(self.vehicle.mission):
            self.vehicle.mission_current = msg.seq
        self.mav.mission_current_send(self.vehicle.mission_current)
