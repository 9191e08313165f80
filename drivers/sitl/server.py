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

Each connection is a `link.GcsLink` (TCP here, UDP through `udp`). Hostile input is
expected: bytes that are not MAVLink are skipped by the parser, a message that makes a
handler fail is logged and dropped, and a reader that stops reading is disconnected when
its backlog passes a bound.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from typing import Any

import structlog

from ltlswarm.drivers.geo import GeoPoint
from ltlswarm.drivers.sitl import udp
from ltlswarm.drivers.sitl.link import GcsLink
from ltlswarm.drivers.sitl.params import Param, default_params
from ltlswarm.drivers.sitl.vehicle import Battery, SimVehicle

log = structlog.get_logger(__name__)

BASE_PORT = 5760
PHYSICS_PERIOD_S = 0.05
MAX_SUBSTEP_S = 0.25
# ArduPilot's default SITL home (Canberra model flying club); override with `home`.
DEFAULT_HOME = GeoPoint(-35.363261, 149.165230, 584.0)


def instance_port(instance: int) -> int:
    """The TCP port ArduPilot SITL instance N listens on."""
    if not 0 <= instance <= 5000:
        raise ValueError(f"instance must be in 0..5000, got {instance}")
    return BASE_PORT + 10 * instance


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
