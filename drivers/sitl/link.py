"""One ground-station connection to the simulated vehicle: parsing, dispatch, telemetry.

`GcsLink` serves one connection (TCP from `SitlServer`, or UDP from `udp`) with its own
telemetry rates and mission-protocol state; commands from any link act on the one
simulated vehicle of the server that owns it (`VehicleHost`). Hostile input is expected:
bytes that are not MAVLink are skipped by the parser, a message that makes a handler fail
is logged and dropped, and a reader that stops reading is disconnected when its backlog
passes `MAX_BACKLOG_BYTES`.
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any, Protocol

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.sitl import commands, telemetry
from ltlswarm.drivers.sitl.mission import MissionEndpoint
from ltlswarm.drivers.sitl.params import Param, handle_param_message
from ltlswarm.drivers.sitl.vehicle import Refusal, SimVehicle

log = structlog.get_logger(__name__)

MAX_BACKLOG_BYTES = 1 << 20
POSITION_IGNORED = 0b111
ALT_IGNORED = 0b100


class VehicleHost(Protocol):
    """What a link needs from the simulator that owns it (`SitlServer`)."""

    vehicle: SimVehicle
    sysid: int
    port: int
    params: dict[str, Param]
    speedup: float


class _Sink:
    """File-like adaptor: pymavlink writes packed messages into a transport."""

    def __init__(self, writer: asyncio.StreamWriter) -> None:
        self.writer = writer

    def write(self, data: bytes) -> None:
        if not self.writer.is_closing():
            self.writer.write(data)


class GcsLink:
    """One ground-station connection."""

    def __init__(self, server: VehicleHost, reader: asyncio.StreamReader | None,
                 writer: asyncio.StreamWriter) -> None:
        self.server = server
        self.vehicle = server.vehicle
        self.reader, self.writer = reader, writer
        self.mav = mavlink.MAVLink(_Sink(writer), srcSystem=server.sysid, srcComponent=1)
        self.mav.robust_parsing = True
        self.intervals: dict[str, float | None] = dict(telemetry.DEFAULT_INTERVALS)
        self.next_due: dict[str, float] = {}
        self.mission = MissionEndpoint(self.mav, self.vehicle)
        self.peer = writer.get_extra_info("peername")
        self.bad_packets = 0
        self._deferred: list[str] | None = None

    # -- CommandContext ------------------------------------------------------------
    def available(self, name: str) -> bool:
        """False for messages this vehicle cannot produce (global ones without GPS)."""
        return self.vehicle.has_gps or name not in telemetry.GLOBAL_ONLY

    def send_message_now(self, name: str) -> None:
        if not self.available(name):
            return
        if self._deferred is not None:  # inside a command: the COMMAND_ACK goes first
            self._deferred.append(name)
            return
        if name == "AUTOPILOT_VERSION":
            telemetry.send_autopilot_version(self.mav, self.vehicle, self.server.sysid)
        else:
            telemetry.SENDERS[name](self.mav, self.vehicle)

    def send_message_id(self, message_id: int) -> bool:
        name = telemetry.MESSAGE_IDS.get(message_id)
        if name is None or not self.available(name):
            return False
        self.send_message_now(name)
        return True

    def set_interval(self, message_id: int, interval_us: float) -> bool:
        name = telemetry.MESSAGE_IDS.get(message_id)
        if (name not in telemetry.DEFAULT_INTERVALS or not math.isfinite(interval_us)
                or not self.available(name)):
            return False
        if interval_us < 0:
            self.intervals[name] = None
        elif interval_us == 0:
            self.intervals[name] = telemetry.DEFAULT_INTERVALS[name]
        else:
            self.intervals[name] = max(0.01, interval_us / 1e6)
        self.next_due.pop(name, None)
        return True

    # -- I/O ----------------------------------------------------------------------
    async def run(self) -> None:
        assert self.reader is not None
        log.info("gcs_connected", peer=self.peer, port=self.server.port)
        try:
            while True:
                data = await self.reader.read(4096)
                if not data:
                    break
                self.feed(data)
        except (ConnectionError, OSError) as exc:
            log.info("gcs_link_error", peer=self.peer, error=str(exc))
        finally:
            self.writer.close()
            log.info("gcs_disconnected", peer=self.peer, bad_packets=self.bad_packets)

    def feed(self, data: bytes) -> None:
        try:
            messages = self.mav.parse_buffer(data) or []
        except Exception as exc:  # pymavlink raises on some corrupt frames
            self.bad_packets += 1
            log.debug("mavlink_parse_error", error=str(exc))
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                self.bad_packets += 1
                continue
            try:
                self.handle(msg)
            except Exception as exc:  # one bad message must not take the vehicle down
                log.warning("mavlink_handler_error", type=msg.get_type(), error=repr(exc))

    def tick(self, now: float) -> None:
        if self.writer.transport.get_write_buffer_size() > MAX_BACKLOG_BYTES:
            log.warning("gcs_backlog_exceeded", peer=self.peer)
            self.writer.close()
            return
        for name, interval in self.intervals.items():
            if interval is None or not self.available(name):
                continue
            if now >= self.next_due.get(name, 0.0):
                telemetry.SENDERS[name](self.mav, self.vehicle)
                self.next_due[name] = now + interval
        self.mission.tick(now)

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        self.mav.statustext_send(severity, text.encode()[:50])

    # -- dispatch -----------------------------------------------------------------
    def _for_us(self, msg: Any) -> bool:
        return getattr(msg, "target_system", 0) in (0, self.server.sysid)

    def handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_us(msg):
                self._command(msg)
        elif kind == "SET_MODE":
            if self._for_us(msg):
                self._set_mode(msg)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_us(msg):
                self._target_local(msg)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._for_us(msg):
                self._target_global(msg)
        elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if self._for_us(msg):
                handle_param_message(self.server, self, msg)
        elif kind == "REQUEST_DATA_STREAM":
            if self._for_us(msg):
                self._data_stream(msg)
        elif kind.startswith("MISSION_") and self._for_us(msg):
            self.mission.handle(msg, time.monotonic())

    def _command(self, msg: Any) -> None:
        self._deferred = []
        try:
            result, reason = commands.execute(self, msg.command, commands.params_of(msg))
        finally:
            deferred, self._deferred = self._deferred, None
        log.info("command", command=msg.command, result=result.name, reason=reason)
        self.mav.command_ack_send(msg.command, int(result), 0, 0, msg.get_srcSystem(),
                                  msg.get_srcComponent())
        for name in deferred:
            self.send_message_now(name)
        if result != commands.Result.ACCEPTED:
            self.statustext(reason, mavlink.MAV_SEVERITY_WARNING)

    def _set_mode(self, msg: Any) -> None:
        params = commands.Params(float(msg.base_mode), float(msg.custom_mode), 0, 0, 0, 0, 0)
        result, reason = commands.execute(self, mavlink.MAV_CMD_DO_SET_MODE, params)
        self.mav.command_ack_send(mavlink.MAVLINK_MSG_ID_SET_MODE, int(result), 0, 0,
                                  msg.get_srcSystem(), msg.get_srcComponent())
        if result != commands.Result.ACCEPTED:
            self.statustext(reason, mavlink.MAV_SEVERITY_WARNING)

    def _target_local(self, msg: Any) -> None:
        if msg.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            log.info("target_ignored", reason="only position targets are supported")
            return
        north, east, down = float(msg.x), float(msg.y), float(msg.z)
        if msg.coordinate_frame in (mavlink.MAV_FRAME_LOCAL_OFFSET_NED,
                                    mavlink.MAV_FRAME_BODY_OFFSET_NED):
            north, east, down = (self.vehicle.north + north, self.vehicle.east + east,
                                 self.vehicle.down + down)
        elif msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
            log.info("target_ignored", reason=f"frame {msg.coordinate_frame} unsupported")
            return
        keep_alt = msg.type_mask & ALT_IGNORED
        self._apply(lambda: self.vehicle.set_position_target(
            north, east, None if keep_alt else down))

    def _target_global(self, msg: Any) -> None:
        if msg.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            log.info("target_ignored", reason="only position targets are supported")
            return
        lat, lon, alt = msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt)
        if msg.coordinate_frame in (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL):
            alt -= self.vehicle.home.alt
        elif msg.coordinate_frame not in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                          mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                          mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
            log.info("target_ignored", reason=f"frame {msg.coordinate_frame} unsupported")
            return
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            log.info("target_ignored", reason="latitude/longitude out of range")
            return
        keep_alt = msg.type_mask & ALT_IGNORED
        self._apply(lambda: self.vehicle.set_global_target(lat, lon, None if keep_alt else alt))

    def _apply(self, action: Any) -> None:
        try:
            action()
        except Refusal as exc:
            log.info("target_ignored", reason=str(exc))
            self.statustext(str(exc), mavlink.MAV_SEVERITY_WARNING)

    def _data_stream(self, msg: Any) -> None:
        names = telemetry.STREAMS.get(msg.req_stream_id, ())
        for name in names:
            enabled = msg.start_stop and msg.req_message_rate > 0
            self.intervals[name] = 1.0 / msg.req_message_rate if enabled else None
            self.next_due.pop(name, None)
