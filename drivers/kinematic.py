"""Driver for robots with neither MAVLink nor a bridge: a kinematic body in process.

The body moves in a straight line toward its goal at up to `max_speed` (simulated m/s),
stepping every `period` wall seconds by the time that passed (`time_scale` simulated
seconds per wall second); battery drains with time. This is the one kinematic body of
ltlswarm: the robot actor drives it like any vehicle (headings are compass degrees, as
every driver reports them). It understands the same actions as the
other drivers (wait, actuate, route; takeoff/land when aerial; the bridge's postures and
operate when legged), so skill primitives run on it unchanged. `inject_failure()`
simulates a vehicle failure for tests of the robot actor.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import replace
from typing import Any

from ltlswarm.drivers.base import Driver, Health, Outcome, OutcomeStatus, Site
from ltlswarm.drivers.quadruped.codec import POSTURES, Command

LEGGED_ACTIONS = POSTURES | {Command.OPERATE}


class KinematicDriver(Driver):
    """See the module docstring."""

    platform = "kinematic"

    def __init__(self, robot_id: str, *, start: Site | None = None, max_speed: float = 2.0,
                 time_scale: float = 1.0, aerial: bool = False, legged: bool = False,
                 period: float = 0.05, endurance_s: float = 3600.0) -> None:
        super().__init__(robot_id, time_scale)
        if not max_speed > 0:
            raise ValueError(f"max_speed must be positive, got {max_speed!r}")
        self.max_speed = max_speed
        self.aerial, self.legged = aerial, legged
        self.period = period
        self.endurance_s = endurance_s
        origin = start or Site(0.0, 0.0, 0.0)
        self._publish(replace(self.state, x=origin.x, y=origin.y, z=origin.z,
                              battery=1.0, mode="idle"))
        self.connected = False

    @property
    def actions(self) -> frozenset[str]:
        names = {"wait", "actuate", "route"}
        if self.aerial:
            names |= {"takeoff", "land"}
        if self.legged:
            names |= LEGGED_ACTIONS
        return frozenset(names)

    async def connect(self) -> Outcome:
        self.connected = True
        self._set(armed=True, mode="ready")
        return Outcome.success("connect")

    async def close(self) -> None:
        self._cancel_active()
        self.connected = False

    def inject_failure(self, reason: str = "injected failure") -> None:
        """Make the vehicle fail now (the failure signal fires, the running command fails)."""
        self._signal_failure(Health.FAILED, reason)

    def _set(self, **fields: Any) -> None:
        self._publish(replace(self.state, stamp=time.monotonic(), **fields))

    async def _move_to(self, site: Site, speed: float) -> None:
        """Step toward `site` every `period`, by the time that really passed (the loop's
        clock: wall time, or a lockstep loop's virtual time), so a loaded loop does not
        slow the body down."""
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            state = self.state
            target_z = site.z if self.aerial else 0.0
            dx, dy, dz = site.x - state.x, site.y - state.y, target_z - state.z
            distance = math.sqrt(dx * dx + dy * dy + dz * dz)
            if distance < 1e-6:
                self._set(speed=0.0, mode="holding")
                return
            if state.mode != "moving":
                self._set(speed=speed, mode="moving")
            await asyncio.sleep(self.period)
            now = loop.time()
            dt = max(0.0, now - last) * self.time_scale
            last = now
            step = min(distance, speed * dt)
            heading = math.degrees(math.atan2(dx, dy)) % 360.0 if math.hypot(dx, dy) > 1e-6 \
                else state.heading_deg
            self._set(x=state.x + dx / distance * step, y=state.y + dy / distance * step,
                      z=state.z + dz / distance * step, speed=speed if dt > 0 else 0.0,
                      heading_deg=heading,
                      battery=max(0.0, (state.battery or 0.0) - dt / self.endurance_s),
                      mode="moving")
            if (self.state.battery or 0.0) <= 0.0:
                self._signal_failure(Health.FAILED, "battery empty")
                return

    async def goto(self, site: Site, *, speed: float | None = None, tolerance: float = 1.0,
                   timeout: float | None = None) -> Outcome:
        if not self.connected:
            return Outcome.refused("goto", "not connected")
        top = min(speed or self.max_speed, self.max_speed)
        if timeout is None:
            timeout = (self.state.distance_to(site) + 10.0) / top * 2.0 / self.time_scale + 5.0
        return await self._supervised("goto", self._goto(site, top), timeout)

    async def _goto(self, site: Site, speed: float) -> Outcome:
        await self._move_to(site, speed)
        return Outcome.success("goto")

    async def hold(self) -> Outcome:
        self._cancel_active()
        early = self._failure_outcome("hold")
        if early is not None:
            return early
        self._set(speed=0.0, mode="holding")
        return Outcome.success("hold")

    async def stop(self) -> Outcome:
        outcome = await self.hold()
        return replace(outcome, action="stop")

    async def perform(self, action: str, **args: Any) -> Outcome:
        if action not in self.actions:
            return Outcome.refused(action, f"{self.robot_id} cannot perform {action!r}; it can: "
                                   f"{', '.join(sorted(self.actions))}")
        try:
            body = self._action(action, args)
        except (TypeError, ValueError) as exc:
            return Outcome.refused(action, f"bad arguments: {exc}")
        return await self._supervised(action, body, args.get("timeout"))

    def _action(self, action: str, args: dict[str, Any]) -> Any:
        seconds = float(args.get("seconds", 0.0))
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"seconds must be a non-negative number, got {seconds}")
        if action == "route":
            waypoints = [Site.from_value(v) for v in args.get("waypoints") or []]
            if not waypoints:
                raise ValueError("route needs a non-empty list of waypoints")
            return self._route(waypoints)
        if action in ("takeoff", "land"):
            altitude = float(args.get("altitude", 10.0)) if action == "takeoff" else 0.0
            here = self.state
            return self._route([Site(here.x, here.y, altitude)])
        target = args.get("target")
        if action == Command.OPERATE and not (isinstance(target, str) and target):
            raise ValueError(f"{action} needs a target name, got {target!r}")
        return self._timed(action, seconds)

    async def _route(self, waypoints: list[Site]) -> Outcome:
        for site in waypoints:
            await self._move_to(site, self.max_speed)
        return Outcome.success("route")

    async def _timed(self, action: str, seconds: float) -> Outcome:
        self._set(speed=0.0, mode=action)
        await self.sim_sleep(seconds)
        self._set(mode="holding")
        return Outcome(OutcomeStatus.SUCCEEDED, action)
