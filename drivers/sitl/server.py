"""The simulated MAVLink vehicle: an asyncio TCP server that behaves like ArduPilot SITL.

`SitlServer` listens on 127.0.0.1:(5760 + 10·instance), as ArduPilot's SITL does, and
accepts any number of ground-station connections at once (MAVProxy, QGroundControl,
our `MavlinkDriver`). Each connection gets its own telemetry rates and mission-protocol
state; commands from any of them act on the one simulated vehicle.

Time scale: `speedup` simulated seconds pass per wall second (ArduPilot's
`--speedup`); the vehicle moves `speedup` times faster in wall time, its battery drains
as fast, and `time_boot_ms` counts simulated time. Telemetry rates and the 1 Hz
HEARTBEAT stay in wall time, so link-loss detection is unaffected.

`gps=False` simulates a vehicle without GPS (indoor, some PX4 setups): it streams
LOCAL_POSITION_NED but never GLOBAL_POSITION_INT/HOME_POSITION, and refuses global
position targets, so a ground station has to work in the local NED frame.

Hostile input is expected: bytes that are not MAVLink are skipped by the parser, a
message that makes a handler fail is logged and dropped, and a reader that stops
reading is disconnected when its backlog passes a bound.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from typing import Any

import structlog
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ltlswarm.drivers.geo import GeoPoint
from ltlswarm.drivers.sitl import commands, telemetry, udp
from ltlswarm.drivers.sitl.mission import MissionEndpoint
from ltlswarm.drivers.sitl.params import Param, default_params, handle_param_message
from ltlswarm.drivers.sitl.vehicle import Battery, Refusal, SimVehicle

log = structlog.get_logger(__name__)

BASE_PORT = 5760
PHYSICS_PERIOD_S = 0.05
MAX_SUBSTEP_S = 0.25
MAX_BACKLOG_BYTES = 1 << 20
# ArduPilot's default SITL home (Canberra model flying club); override with `home`.
DEFAULT_HOME = GeoPoint(-35.363261, 149.165230, 584.0)
POSITION_IGNORED = 0b111
ALT_IGNORED = 0b100


def instance_port(instance: int) -> int:
    """The TCP port ArduPilot SITL instance N listens on."""
    if not 0 <= instance <= 5000:
        raise ValueError(f"instance must be in 0..5000, got {instance}")
    return BASE_PORT + 10 * instance


class _Sink:
    """File-like adaptor: pymavlink writes packed messages into a transport."""

    def __init__(self, writer: asyncio.StreamWriter) -> None:
        self.writer = writer

    def write(self, data: bytes) -> None:
        if not self.writer.is_closing():
            self.writer.write(data)


class GcsLink:
    """One ground-station connection."""

    def __init__(self, server: SitlServer, reader: asyncio.StreamReader | None,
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


class SitlServer:
    """A simulated ArduPilot copter or rover on a TCP port (see module docstring)."""

    def __init__(self, vehicle_type: str = "copter", instance: int = 0, *,
                 home: GeoPoint = DEFAULT_HOME, speed: float = 2.0, speedup: float = 1.0,
                 host: str = "127.0.0.1", port: int | None = None, sysid: int | None = None,
                 battery_mah: float = 10_000.0, home_offset: tuple[float, float] = (0.0, 0.0),
                 gps: bool = True) -> None:
        if not speedup > 0 or not math.isfinite(speedup):
            raise ValueError(f"speedup must be positive, got {speedup!r}")
        self.instance = instance
        self.host = host
        self.port = instance_port(instance) if port is None else port
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be in 0..65535, got {self.port}")
        self.sysid = instance % 255 + 1 if sysid is None else sysid
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"sysid must be in 1..255, got {self.sysid}")
        self.speedup = float(speedup)
        self.vehicle = SimVehicle(vehicle_type, home, max_speed=speed,
                                  battery=Battery(capacity_mah=battery_mah), has_gps=gps)
        self.vehicle.north, self.vehicle.east = home_offset
        self.params: dict[str, Param] = default_params(vehicle_type, self.sysid, speed, battery_mah)
        self.params["SIM_SPEEDUP"].value = self.speedup
        self.links: set[GcsLink] = set()
        self._server: asyncio.AbstractServer | None = None
        self._tasks: set[asyncio.Task[None]] = set()

    async def start(self) -> None:
        """Bind the port and start simulating."""
        self._server = await asyncio.start_server(self._accept, self.host, self.port,
                                                  reuse_address=True)
        self.port = self._server.sockets[0].getsockname()[1]
        self._spawn(self._physics())
        log.info("sitl_started", type=self.vehicle.vehicle_type, port=self.port,
                 sysid=self.sysid, speedup=self.speedup)

    async def add_udp(self, endpoint: str, *, listen: bool) -> int:
        """Serve one more ground station over UDP at "HOST:PORT": send to it (listen=False;
        the GCS uses udpin:) or listen there (listen=True; the GCS uses udpout:)."""
        host, _, port_text = endpoint.rpartition(":")
        if not host or not port_text.isdigit():
            raise ValueError(f"UDP endpoint must be HOST:PORT, got {endpoint!r}")
        if listen:
            return await udp.udp_server(self, host, int(port_text))
        await udp.udp_client(self, host, int(port_text))
        return int(port_text)

    async def serve_forever(self) -> None:
        if self._server is None:
            await self.start()
        assert self._server is not None
        await self._server.serve_forever()

    async def close(self) -> None:
        """Stop listening, drop every connection, stop the physics."""
        if self._server is not None:
            self._server.close()
        for link in list(self.links):
            link.writer.close()
        for task in list(self._tasks):
            task.cancel()
        for task in list(self._tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if self._server is not None:
            with contextlib.suppress(Exception):
                await self._server.wait_closed()

    def _spawn(self, coro: Any) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        link = GcsLink(self, reader, writer)
        self.links.add(link)
        try:
            await link.run()
        finally:
            self.links.discard(link)

    async def _physics(self) -> None:
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            await asyncio.sleep(PHYSICS_PERIOD_S)
            now = loop.time()
            sim_dt = (now - last) * self.speedup
            last = now
            while sim_dt > 1e-9:
                step = min(sim_dt, MAX_SUBSTEP_S)
                self.vehicle.step(step)
                sim_dt -= step
            self._broadcast_events()
            wall = time.monotonic()
            for link in list(self.links):
                try:
                    link.tick(wall)
                except Exception as exc:
                    log.warning("telemetry_error", error=repr(exc))

    def _broadcast_events(self) -> None:
        texts, self.vehicle.statustext = self.vehicle.statustext, []
        reached, self.vehicle.reached = self.vehicle.reached, []
        for link in list(self.links):
            for text in texts:
                link.statustext(text)
            for seq in reached:
                link.mav.mission_item_reached_send(seq)
