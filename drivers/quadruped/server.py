"""The simulated quadruped behind the TCP bridge (`ltlswarm quadruped-sim`).

`QuadrupedServer` runs one `QuadrupedRobot`, stepping it every 20 ms of wall time with
`speedup` simulated seconds per wall second, and answers bridge requests from any
number of connections (codec in `ltlswarm.drivers.quadruped.codec`). Malformed or out-of-range
requests get `ok: false` and a reason; an impossible frame length closes only that
connection; the server stays up through all of it.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from typing import Any

import structlog

from ltlswarm.drivers.quadruped.codec import (
    DEFAULT_LIMITS,
    Command,
    FrameDecoder,
    FrameTooLarge,
    Limits,
    ProtocolError,
    Request,
    decode_body,
    encode_frame,
    parse_request,
    request_id_of,
)
from ltlswarm.drivers.quadruped.robot import QuadrupedRobot, Refused

log = structlog.get_logger(__name__)

DEFAULT_PORT = 9100
STEP_PERIOD_S = 0.02


class QuadrupedServer:
    """See the module docstring."""

    def __init__(self, *, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 speedup: float = 1.0, x: float = 0.0, y: float = 0.0, yaw: float = 0.0,
                 limits: Limits = DEFAULT_LIMITS, move_timeout: float = 0.5) -> None:
        if not speedup > 0 or not math.isfinite(speedup):
            raise ValueError(f"speedup must be positive, got {speedup!r}")
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be in 0..65535, got {port}")
        for name, value in (("x", x), ("y", y), ("yaw", yaw)):
            if not math.isfinite(value):
                raise ValueError(f"start {name} must be a finite number, got {value!r}")
        self.host, self.port, self.speedup = host, port, float(speedup)
        self.limits = limits
        self.robot = QuadrupedRobot(x, y, yaw, limits=limits, move_timeout=move_timeout)
        self._server: asyncio.AbstractServer | None = None
        self._tasks: set[asyncio.Task[Any]] = set()
        self._writers: set[asyncio.StreamWriter] = set()
        self.refusals = 0

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._accept, self.host, self.port,
                                                  reuse_address=True)
        self.port = self._server.sockets[0].getsockname()[1]
        task = asyncio.get_running_loop().create_task(self._simulate())
        self._tasks.add(task)
        log.info("quadruped_sim_started", port=self.port, speedup=self.speedup)

    async def serve_forever(self) -> None:
        if self._server is None:
            await self.start()
        assert self._server is not None
        await self._server.serve_forever()

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
        for writer in list(self._writers):
            writer.close()
        for task in list(self._tasks):
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if self._server is not None:
            with contextlib.suppress(Exception):
                await self._server.wait_closed()

    async def _simulate(self) -> None:
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            await asyncio.sleep(STEP_PERIOD_S)
            now = loop.time()
            self.robot.step((now - last) * self.speedup, time.monotonic())
            last = now

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        self._writers.add(writer)
        decoder = FrameDecoder()
        try:
            while True:
                data = await reader.read(65536)
                if not data:
                    break
                try:
                    bodies = decoder.feed(data)
                except FrameTooLarge as exc:
                    self._reply(writer, 0, False, f"{exc}; closing connection")
                    log.info("bridge_frame_too_large", peer=peer)
                    break
                for body in bodies:
                    self._serve(writer, body)
                await writer.drain()
        except (ConnectionError, OSError) as exc:
            log.info("bridge_connection_error", peer=peer, error=str(exc))
        finally:
            self._writers.discard(writer)
            writer.close()

    def _serve(self, writer: asyncio.StreamWriter, body: bytes) -> None:
        obj: Any = None
        try:
            obj = decode_body(body)
            request = parse_request(obj, self.limits)
            self._execute(request)
        except (ProtocolError, Refused) as exc:
            self.refusals += 1
            log.info("bridge_request_refused", reason=str(exc))
            self._reply(writer, request_id_of(obj), False, str(exc))
            return
        self._reply(writer, request.id, True, "")

    def _execute(self, request: Request) -> None:
        robot, args = self.robot, request.args
        if request.cmd is Command.MOVE:
            robot.command_move(args["vx"], args["vy"], args["vyaw"], time.monotonic())
        elif request.cmd is Command.OPERATE:
            robot.start_skill(str(request.cmd), args["seconds"], args["target"])
        elif request.cmd is Command.TOOL:
            robot.start_skill(f"tool:{args['name']}", args["seconds"])
        elif request.cmd is not Command.GET_STATE:
            getattr(robot, request.cmd)()  # stand_up, stand_down, balance_stand, stop

    def _reply(self, writer: asyncio.StreamWriter, request_id: int, ok: bool, reason: str) -> None:
        if writer.is_closing():
            return
        writer.write(encode_frame({"id": request_id, "ok": ok, "reason": reason,
                                   "state": self.robot.snapshot()}))
