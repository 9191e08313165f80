"""A pymavlink connection run on its own thread, feeding an asyncio loop.

pymavlink is blocking. `MavlinkLink` opens the connection (`tcp:HOST:PORT`,
`udpin:HOST:PORT`, `udpout:HOST:PORT`, serial devices — whatever
`mavutil.mavlink_connection` takes) in a worker thread, then runs a reader thread that
hands every decoded message to the loop with `loop.call_soon_threadsafe`. Sends happen
on the loop thread: the sockets pymavlink opens are non-blocking, and a lock keeps the
reader's change of MAVLink version and our writes apart. A closed TCP stream is reported
through `on_closed` at once (pymavlink's own handlers would print and spin).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import threading
from collections.abc import Callable
from typing import Any

import structlog

# Speak MAVLink 2 from the first byte (ArduPilot and PX4 both accept it); pymavlink reads
# this when it loads its dialect.
os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # mavutil was imported before us
    mavutil.set_dialect(mavutil.current_dialect)

log = structlog.get_logger(__name__)

SCHEMES = ("tcp:", "tcpin:", "udpin:", "udpout:", "udp:", "udpbcast:", "/dev/", "COM")


def check_connection_string(connection: str) -> str:
    """`connection` if pymavlink can take it; ValueError naming the problem otherwise."""
    if not isinstance(connection, str) or not connection.startswith(SCHEMES):
        raise ValueError(f"connection string must start with one of {SCHEMES}, "
                         f"got {connection!r}")
    if connection.startswith(("tcp:", "tcpin:", "udpin:", "udpout:", "udp:", "udpbcast:")):
        host_port = connection.split(":", 1)[1]
        host, _, port = host_port.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"connection string needs HOST:PORT, got {connection!r}")
    return connection


class MavlinkLink:
    """The threaded transport below `MavlinkDriver`."""

    def __init__(self, connection: str, on_message: Callable[[Any], None],
                 on_closed: Callable[[str], None], *, source_system: int = 255,
                 source_component: int = 190) -> None:
        self.connection = check_connection_string(connection)
        self.on_message = on_message
        self.on_closed = on_closed
        self.source_system = source_system
        self.source_component = source_component
        self.conn: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop = threading.Event()
        self._write_lock = threading.Lock()
        self._thread: threading.Thread | None = None

    async def open(self) -> None:
        """Open the connection (in a worker thread) and start reading."""
        self._loop = asyncio.get_running_loop()
        self.conn = await asyncio.to_thread(
            mavutil.mavlink_connection, self.connection, source_system=self.source_system,
            source_component=self.source_component, autoreconnect=False, retries=1,
            robust_parsing=True)
        # Replace pymavlink's EOF/reset handlers (they print and reconnect or spin).
        self.conn.handle_eof = lambda: self._closed("connection closed by the vehicle")
        self.conn.handle_disconnect = lambda: self._closed("connection reset by the vehicle")
        self._thread = threading.Thread(target=self._read_forever, daemon=True,
                                        name=f"mavlink:{self.connection}")
        self._thread.start()

    def send(self, name: str, *args: Any) -> None:
        """Call `conn.mav.<name>_send(*args)` (e.g. send("command_long", ...))."""
        if self.conn is None or self._stop.is_set():
            return
        with self._write_lock:
            try:
                getattr(self.conn.mav, f"{name}_send")(*args)
            except OSError as exc:
                log.info("mavlink_send_failed", error=str(exc))

    async def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join, 2.0)
        if self.conn is not None:
            with contextlib.suppress(Exception):
                self.conn.close()

    # -- reader thread -------------------------------------------------------------
    def _read_forever(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.2)
            except Exception as exc:  # socket errors, parser errors on garbage
                if self._stop.is_set():
                    return
                log.info("mavlink_read_error", error=repr(exc))
                if isinstance(exc, OSError):
                    self._closed(f"link error: {exc}")
                    return
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self._deliver(self.on_message, msg)

    def _closed(self, reason: str) -> None:
        if self._stop.is_set():
            return
        self._stop.set()
        self._deliver(self.on_closed, reason)

    def _deliver(self, callback: Callable[[Any], None], value: Any) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):  # loop closed meanwhile
            loop.call_soon_threadsafe(callback, value)
