"""Driver for a quadruped behind the TCP bridge (our `ltlswarm quadruped-sim` or a robot).

Requests carry ids; a reader task matches replies to waiting futures. Each request is
answered within `reply_timeout` or re-sent (bounded `retries`); `max_silent` unanswered
requests in a row, or a closed stream, raise the link-lost signal.

`goto` closes the loop: every `control_period` wall seconds it reads the pose from the
reply and sends a fresh move(vx, 0, vyaw) toward the site — turn toward it, slow down
near it — so the robot's 0.5 s move watchdog never fires while it is being driven, and
stops it at once when the driver goes quiet.

`perform` takes the postures, operate(target, seconds), actuate(payload, seconds) (the
bridge's tool command), wait and route.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from typing import Any

import structlog

from ltlswarm.drivers.base import (
    Driver,
    Health,
    Outcome,
    OutcomeStatus,
    Site,
    VehicleState,
    wait_for,
)
from ltlswarm.drivers.quadruped.codec import (
    DEFAULT_LIMITS,
    POSTURES,
    Command,
    FrameDecoder,
    Limits,
    decode_body,
    encode_frame,
)

log = structlog.get_logger(__name__)


class BridgeRefused(Exception):
    """The robot answered ok=false; the message is its reason."""


class QuadrupedDriver(Driver):
    """See the module docstring."""

    platform = "quadruped"

    def __init__(self, robot_id: str, host: str = "127.0.0.1", port: int = 9100, *,
                 time_scale: float = 1.0, limits: Limits = DEFAULT_LIMITS,
                 control_period: float = 0.05, reply_timeout: float = 1.0, retries: int = 2,
                 max_silent: int = 3) -> None:
        super().__init__(robot_id, time_scale)
        self.host, self.port = host, port
        self.limits = limits
        self.control_period = control_period
        self.reply_timeout = reply_timeout
        self.retries = retries
        self.max_silent = max_silent
        self.raw: dict[str, Any] = {}
        self._writer: asyncio.StreamWriter | None = None
        self._reader_task: asyncio.Task[None] | None = None
        self._pending: dict[int, asyncio.Future[dict[str, Any]]] = {}
        self._next_id = 1
        self._silent = 0
        self._closing = False

    @property
    def actions(self) -> frozenset[str]:
        return POSTURES | {Command.OPERATE, "actuate", "wait", "route"}

    # -- link ----------------------------------------------------------------------
    async def connect(self) -> Outcome:
        started = time.monotonic()
        try:
            reader, self._writer = await asyncio.wait_for(
                asyncio.open_connection(self.host, self.port), self.reply_timeout * 3)
        except (OSError, TimeoutError) as exc:
            return Outcome(OutcomeStatus.FAILED, "connect",
                           f"cannot reach bridge {self.host}:{self.port}: {exc!r}")
        self._reader_task = asyncio.get_running_loop().create_task(self._read(reader))
        try:
            await self.request("get_state")
            await self.request("balance_stand")
            while not self.raw.get("ready"):
                await asyncio.sleep(self.control_period)
                await self.request("get_state")
        except (BridgeRefused, TimeoutError, ConnectionError) as exc:
            return Outcome(OutcomeStatus.FAILED, "connect", str(exc))
        return Outcome.success("connect", time.monotonic() - started)

    async def close(self) -> None:
        self._closing = True
        self._cancel_active()
        if self._writer is not None:
            self._writer.close()
        if self._reader_task is not None:
            self._reader_task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._reader_task

    async def _read(self, reader: asyncio.StreamReader) -> None:
        decoder = FrameDecoder()
        try:
            while True:
                data = await reader.read(65536)
                if not data:
                    break
                for body in decoder.feed(data):
                    self._on_reply(body)
        except (ConnectionError, OSError, ValueError) as exc:
            log.info("bridge_read_error", robot=self.robot_id, error=str(exc))
        if not self._closing:
            self._signal_failure(Health.LINK_LOST, "bridge connection closed")
        for future in self._pending.values():
            if not future.done():
                future.set_exception(ConnectionError("bridge connection closed"))

    def _on_reply(self, body: bytes) -> None:
        try:
            reply = decode_body(body)
        except ValueError:
            log.info("bridge_bad_reply", robot=self.robot_id)
            return
        if not isinstance(reply, dict):
            return
        state = reply.get("state")
        if isinstance(state, dict):
            self._absorb(state)
        reply_id = reply.get("id")
        future = self._pending.pop(reply_id, None) if isinstance(reply_id, int) else None
        if future is not None and not future.done():
            future.set_result(reply)

    def _absorb(self, state: dict[str, Any]) -> None:
        try:
            x, y, yaw = float(state["x"]), float(state["y"]), float(state["yaw"])
            vx, vy = float(state.get("vx", 0.0)), float(state.get("vy", 0.0))
            battery = float(state.get("battery", 1.0))
        except (KeyError, TypeError, ValueError):
            log.info("bridge_bad_state", robot=self.robot_id)
            return
        self.raw = state
        health = Health.DEGRADED if battery < 0.1 else Health.OK
        if self.failed.is_set():
            health = self.state.health
        heading = (90.0 - math.degrees(yaw)) % 360.0
        self._publish(VehicleState(self.robot_id, x, y, 0.0, heading, math.hypot(vx, vy),
                                   battery, str(state.get("posture")) != "lying",
                                   str(state.get("posture", "")), health))

    async def request(self, cmd: str, **args: Any) -> dict[str, Any]:
        """Send one request, wait for its reply; BridgeRefused on ok=false."""
        for _attempt in range(self.retries + 1):
            if self.failed.is_set() or self._writer is None:
                raise ConnectionError(self.failure_reason or "not connected")
            request_id = self._next_id
            self._next_id += 1
            future: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
            self._pending[request_id] = future
            self._writer.write(encode_frame({"id": request_id, "cmd": cmd, "args": args}))
            try:
                reply = await wait_for(future, self.reply_timeout)
            except TimeoutError:
                self._pending.pop(request_id, None)
                self._silent += 1
                if self._silent >= self.max_silent:
                    self._signal_failure(Health.LINK_LOST,
                                         f"{self._silent} bridge requests unanswered")
                continue
            self._silent = 0
            if not reply.get("ok"):
                reason = str(reply.get("reason") or "refused")
                raise BridgeRefused(reason if reason.startswith(cmd) else f"{cmd}: {reason}")
            return reply
        raise TimeoutError(f"{cmd}: no reply after {self.retries + 1} attempts")

    # -- Driver interface --------------------------------------------------------------
    async def goto(self, site: Site, *, speed: float | None = None, tolerance: float = 1.0,
                   timeout: float | None = None) -> Outcome:
        top = min(speed or self.limits.vx, self.limits.vx)
        if timeout is None:
            timeout = (self.state.distance_to(site) + 10.0) / top * 3.0 / self.time_scale + 10.0
        return await self._supervised("goto", self._goto(site, top, tolerance), timeout)

    async def _goto(self, site: Site, top: float, tolerance: float) -> Outcome:
        try:
            if self.raw.get("posture") == "lying":
                await self.request("balance_stand")
            while True:
                state = self.raw
                dx, dy = site.x - float(state["x"]), site.y - float(state["y"])
                distance = math.hypot(dx, dy)
                if distance <= tolerance * 0.3:
                    await self.halt()
                    if self.state.distance_to(site) <= tolerance:
                        break
                    continue
                if self._superseded():  # only the active command steers the robot
                    return Outcome(OutcomeStatus.CANCELLED, "goto", "superseded")
                await self.request("move", **self._control(dx, dy, distance, top))
                await asyncio.sleep(self.control_period)
        except (BridgeRefused, TimeoutError, ConnectionError) as exc:
            return Outcome.refused("goto", str(exc)) if isinstance(exc, BridgeRefused) \
                else Outcome(OutcomeStatus.FAILED, "goto", str(exc))
        return Outcome.success("goto")

    async def halt(self) -> None:
        """Send stop and wait until the body is still."""
        await self.request("stop")
        while abs(float(self.raw.get("vx", 0))) + abs(float(self.raw.get("vy", 0))) \
                + abs(float(self.raw.get("vyaw", 0))) > 0.01:
            await asyncio.sleep(self.control_period)
            await self.request("get_state")

    def _control(self, dx: float, dy: float, distance: float, top: float) -> dict[str, float]:
        """Unicycle control: turn toward the site, drive when facing it, slow near it."""
        yaw = float(self.raw["yaw"])
        error = (math.atan2(dy, dx) - yaw + math.pi) % (2 * math.pi) - math.pi
        tick = self.control_period * self.time_scale  # simulated seconds per control tick
        vyaw = max(-self.limits.vyaw, min(self.limits.vyaw, 0.5 * error / tick))
        forward = 0.0 if abs(error) > math.radians(45) else math.cos(error)
        vx = max(0.0, min(top, 0.3 * distance / tick)) * forward
        return {"vx": vx, "vy": 0.0, "vyaw": vyaw}

    async def hold(self) -> Outcome:
        return await self._supervised("hold", self._simple("stop"), 5.0)

    async def stop(self) -> Outcome:
        self._cancel_active()
        early = self._failure_outcome("stop")
        if early is not None:
            return early
        return await self._simple("stop", action="stop")

    async def _simple(self, cmd: str, action: str | None = None, **args: Any) -> Outcome:
        try:
            await self.request(cmd, **args)
        except BridgeRefused as exc:
            return Outcome.refused(action or cmd, str(exc))
        except (TimeoutError, ConnectionError) as exc:
            return Outcome(OutcomeStatus.FAILED, action or cmd, str(exc))
        return Outcome.success(action or cmd)

    async def perform(self, action: str, **args: Any) -> Outcome:
        if action not in self.actions:
            return Outcome.refused(action, f"quadruped cannot perform {action!r}; it can: "
                                   f"{', '.join(sorted(self.actions))}")
        return await self._supervised(action, self._perform(action, args), args.get("timeout"))

    async def _perform(self, action: str, args: dict[str, Any]) -> Outcome:
        args = {k: v for k, v in args.items() if k != "timeout"}
        if action in POSTURES:
            return await self._simple(action)
        if action == "route":
            try:
                sites = [Site.from_value(v) for v in args.get("waypoints") or []]
            except (TypeError, ValueError, KeyError) as exc:
                return Outcome.refused("route", f"bad waypoints: {exc}")
            if not sites:
                return Outcome.refused("route", "route needs a non-empty list of waypoints")
            for site in sites:
                outcome = await self._goto(site, self.limits.vx, 1.0)
                if not outcome.ok:
                    return Outcome(outcome.status, "route", outcome.reason)
            return Outcome.success("route")
        if action == "wait":
            outcome = await self._simple("stop", action="wait")
            if outcome.ok:
                await self.sim_sleep(float(args.get("seconds", 0.0)))
            return outcome
        if action == "actuate":
            cmd, args = "tool", {"name": str(args.get("payload", "tool")),
                                 "seconds": args.get("seconds", 5.0)}
        else:
            cmd = action
        try:
            await self.halt()
        except (BridgeRefused, TimeoutError, ConnectionError) as exc:
            return Outcome(OutcomeStatus.FAILED, action, str(exc))
        before = int(self.raw.get("completed", 0))
        outcome = await self._simple(cmd, action=action, **args)
        if not outcome.ok:
            return outcome
        try:
            while int(self.raw.get("completed", 0)) <= before:
                if self.raw.get("activity") is None:
                    return Outcome(OutcomeStatus.FAILED, action, "interrupted on the robot")
                await asyncio.sleep(self.control_period)
                await self.request("get_state")
        except (TimeoutError, ConnectionError) as exc:
            return Outcome(OutcomeStatus.FAILED, action, str(exc))
        return Outcome.success(action)
