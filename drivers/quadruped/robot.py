"""The simulated quadruped: posture, planar kinematics, velocity limits, timed skills.

Pure logic (no I/O); `ltlswarm.drivers.quadruped.server` drives it. Pose is world ENU: x east,
y north (metres), yaw counter-clockwise from east (radians). `move` sets a body-frame
velocity command; the body accelerates toward it (`accel` m/s², `yaw_accel` rad/s²).

Safety rule of real legged robots: a move command is valid for `move_timeout` seconds
(0.5). The caller passes wall-clock `now` to `command_move` and `step`, so the
watchdog is about communication freshness, independent of the simulation speed-up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.drivers.quadruped.codec import Limits

LYING, STANDING, BALANCE = "lying", "standing", "balance"
STAND_SECONDS = 1.0


class Refused(Exception):
    """The robot declines the command; the message is the reason."""


@dataclass
class Activity:
    """A timed skill in progress."""

    name: str
    remaining: float
    target: str = ""


@dataclass
class QuadrupedRobot:
    """See the module docstring."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    limits: Limits = field(default_factory=Limits)
    move_timeout: float = 0.5
    accel: float = 4.0
    yaw_accel: float = 6.0
    posture: str = LYING
    transition_left: float = 0.0
    command: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_move_at: float | None = None
    activity: Activity | None = None
    completed: list[str] = field(default_factory=list)
    battery: float = 1.0
    time_s: float = 0.0
    watchdog_stops: int = 0

    @property
    def moving(self) -> bool:
        return any(abs(v) > 1e-3 for v in self.velocity)

    def _require_ready(self, what: str) -> None:
        if self.transition_left > 0:
            raise Refused(f"{what}: posture change in progress")
        if self.posture == LYING:
            raise Refused(f"{what}: robot is lying down, stand up first")
        if self.activity is not None:
            raise Refused(f"{what}: busy with {self.activity.name}")

    def stand_up(self) -> None:
        if self.activity is not None:
            raise Refused(f"stand_up: busy with {self.activity.name}")
        if self.posture == LYING:
            self.transition_left = STAND_SECONDS
        self.posture = STANDING

    def balance_stand(self) -> None:
        self.stand_up()
        self.posture = BALANCE

    def stand_down(self) -> None:
        if self.moving or any(self.command):
            raise Refused("stand_down: robot is moving, stop first")
        if self.activity is not None:
            raise Refused(f"stand_down: busy with {self.activity.name}")
        if self.posture != LYING:
            self.transition_left = STAND_SECONDS
        self.posture = LYING

    def command_move(self, vx: float, vy: float, vyaw: float, now: float) -> None:
        self._require_ready("move")
        self.command = (vx, vy, vyaw)
        self.last_move_at = now

    def stop(self) -> None:
        self.command = (0.0, 0.0, 0.0)
        self.last_move_at = None
        if self.activity is not None:
            self.activity = None

    def start_skill(self, name: str, seconds: float, target: str = "") -> None:
        self._require_ready(name)
        if self.moving or any(self.command):
            raise Refused(f"{name}: robot is moving, stop first")
        if self.battery <= 0.0:
            raise Refused(f"{name}: battery empty")
        self.activity = Activity(name, seconds, target)

    def step(self, dt: float, now: float) -> None:
        """Advance `dt` simulated seconds; `now` is wall-clock time for the watchdog."""
        self.time_s += dt
        if self.last_move_at is not None and now - self.last_move_at > self.move_timeout:
            self.command = (0.0, 0.0, 0.0)
            self.last_move_at = None
            self.watchdog_stops += 1
        if self.transition_left > 0:
            self.transition_left = max(0.0, self.transition_left - dt)
        if self.activity is not None:
            self.activity.remaining -= dt
            if self.activity.remaining <= 0:
                self.completed.append(self.activity.name)
                self.activity = None
        if self.battery <= 0.0:
            self.command = (0.0, 0.0, 0.0)
        self._integrate(dt)
        load = 1.0 + 2.0 * math.hypot(self.velocity[0], self.velocity[1])
        if self.posture != LYING:
            self.battery = max(0.0, self.battery - load * dt / (90 * 60 * 3.0))

    def _integrate(self, dt: float) -> None:
        def toward(current: float, wanted: float, rate: float) -> float:
            change = max(-rate * dt, min(rate * dt, wanted - current))
            return current + change

        vx = toward(self.velocity[0], self.command[0], self.accel)
        vy = toward(self.velocity[1], self.command[1], self.accel)
        vyaw = toward(self.velocity[2], self.command[2], self.yaw_accel)
        self.velocity = (vx, vy, vyaw)
        self.yaw = (self.yaw + vyaw * dt + math.pi) % (2 * math.pi) - math.pi
        cos_yaw, sin_yaw = math.cos(self.yaw), math.sin(self.yaw)
        self.x += (vx * cos_yaw - vy * sin_yaw) * dt
        self.y += (vx * sin_yaw + vy * cos_yaw) * dt

    def snapshot(self) -> dict[str, Any]:
        """The state map sent with every reply."""
        activity = None
        if self.activity is not None:
            activity = {"name": self.activity.name, "remaining": self.activity.remaining,
                        "target": self.activity.target}
        return {
            "x": self.x, "y": self.y, "yaw": self.yaw,
            "vx": self.velocity[0], "vy": self.velocity[1], "vyaw": self.velocity[2],
            "posture": self.posture, "ready": self.transition_left <= 0,
            "activity": activity, "completed": len(self.completed),
            "battery": self.battery, "time": self.time_s,
            "watchdog_stops": self.watchdog_stops,
        }
