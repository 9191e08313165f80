"""The simulated vehicle's physics and autopilot rules, with no I/O.

`SimVehicle` is an ArduPilot-like state machine: modes, arming with preconditions,
takeoff, guided position targets, a mission it flies in AUTO, a speed limit, and a
battery that drains with use. `step(dt)` advances simulated time. The MAVLink server
(`ltlswarm.drivers.sitl.server`) turns messages into calls on it and its state into telemetry.

Positions are local NED metres relative to home (ArduPilot's LOCAL_POSITION_NED frame).
`has_gps=False` models a vehicle without GPS (indoor, external vision): it knows its
local position only, so global (lat/lon) targets are refused.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from ltlswarm.drivers.geo import GeoPoint, displacement, offset
from ltlswarm.drivers.sitl.modes import HOLDING, INITIAL_MODE, MODES, NO_ARM_MODES

NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 19, 20, 21, 22
DO_CHANGE_SPEED = 178
NAV_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF})


class Refusal(Exception):
    """A command the autopilot declines; `str()` is the reason (sent as STATUSTEXT)."""


class Result(enum.IntEnum):
    """MAV_RESULT values."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


@dataclass
class MissionItem:
    """One stored mission item (MISSION_ITEM_INT fields that matter here)."""

    command: int
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0
    """Relative altitude above home, metres."""
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    frame: int = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT
    autocontinue: int = 1


@dataclass
class Battery:
    """A battery pack: capacity in mAh, voltage sagging linearly with charge."""

    capacity_mah: float = 10_000.0
    used_mah: float = 0.0
    cells: int = 4

    @property
    def remaining(self) -> float:
        """Fraction left in [0, 1]."""
        return max(0.0, 1.0 - self.used_mah / self.capacity_mah)

    @property
    def voltage(self) -> float:
        return self.cells * (3.3 + 0.9 * self.remaining)

    def drain(self, current_a: float, dt: float) -> None:
        self.used_mah = min(self.capacity_mah, self.used_mah + current_a * dt * 1000.0 / 3600.0)


def draw_amps(vehicle_type: str, armed: bool, landed: bool, ground_speed: float) -> float:
    """Current the vehicle draws (A): idle, armed on the ground, or moving at a speed."""
    if not armed:
        return 0.5
    if vehicle_type == "copter":
        return 2.0 if landed else 15.0 + 3.0 * ground_speed
    return 1.0 + 2.0 * ground_speed


def battery_for(vehicle_type: str, speed: float, seconds: float, margin: float = 1.5) -> float:
    """Capacity (mAh) that keeps a vehicle moving at `speed` m/s (a copter: flying) for
    `seconds` simulated seconds, times `margin`."""
    if vehicle_type not in MODES:
        raise ValueError(f"vehicle_type must be copter or rover, got {vehicle_type!r}")
    for name, value in (("speed", speed), ("seconds", seconds), ("margin", margin)):
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    amps = draw_amps(vehicle_type, True, False, speed)
    return amps * seconds * 1000.0 / 3600.0 * margin


@dataclass
class SimVehicle:
    """An ArduPilot-like copter or rover. Units: metres, seconds, m/s, NED."""

    vehicle_type: str
    home: GeoPoint
    max_speed: float = 2.0
    climb_speed: float = 1.5
    battery: Battery = field(default_factory=Battery)
    mode: str = ""
    armed: bool = False
    north: float = 0.0
    east: float = 0.0
    down: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    speed_setting: float = 0.0
    target: tuple[float, float, float] | None = None
    mission: list[MissionItem] = field(default_factory=list)
    mission_current: int = 0
    loiter_until: float | None = None
    reached: list[int] = field(default_factory=list)
    time_s: float = 0.0
    disarm_delay_s: float = 10.0
    idle_since: float = 0.0
    statustext: list[str] = field(default_factory=list)
    relays: dict[int, int] = field(default_factory=dict)
    has_gps: bool = True

    def __post_init__(self) -> None:
        if self.vehicle_type not in MODES:
            raise ValueError(f"vehicle_type must be copter or rover, got {self.vehicle_type!r}")
        if not self.max_speed > 0:
            raise ValueError(f"max_speed must be positive, got {self.max_speed!r}")
        self.mode = self.mode or INITIAL_MODE[self.vehicle_type]
        self.speed_setting = self.speed_setting or self.max_speed
        if not self.mission:
            self.mission = [self.home_item()]

    # -- derived state ---------------------------------------------------------
    @property
    def is_copter(self) -> bool:
        return self.vehicle_type == "copter"

    @property
    def altitude(self) -> float:
        """Height above home, metres."""
        return -self.down

    @property
    def landed(self) -> bool:
        return self.altitude <= 0.05

    @property
    def position(self) -> GeoPoint:
        return offset(self.home, self.north, self.east, self.altitude)

    @property
    def ground_speed(self) -> float:
        return math.hypot(self.velocity[0], self.velocity[1])

    def home_item(self) -> MissionItem:
        return MissionItem(NAV_WAYPOINT, self.home.lat, self.home.lon, 0.0, frame=0)

    # -- commands ----------------------------------------------------------------
    def set_mode(self, name: str) -> None:
        if name not in MODES[self.vehicle_type]:
            raise Refusal(f"mode {name} not available on {self.vehicle_type}")
        if name == "AUTO" and len(self.mission) <= 1:
            raise Refusal("AUTO needs a mission")
        self.mode = name
        self.target = None
        self.loiter_until = None
        if name == "AUTO" and self.mission_current == 0:
            self.mission_current = 1

    def arm(self, force: bool = False) -> None:
        if self.armed:
            return
        if not force:
            if self.mode in NO_ARM_MODES[self.vehicle_type]:
                raise Refusal(f"Arm: mode {self.mode} not armable")
            if self.battery.remaining < 0.05:
                raise Refusal("PreArm: Battery below minimum")
        self.armed = True
        self.idle_since = self.time_s
        self.statustext.append("Arming motors")

    def disarm(self, force: bool = False) -> None:
        if not self.armed:
            return
        if self.is_copter and not self.landed and not force:
            raise Refusal("Disarm: vehicle is flying")
        self.armed = False
        self.velocity = (0.0, 0.0, 0.0)
        self.statustext.append("Disarming motors")

    def takeoff(self, altitude: float) -> None:
        if not self.is_copter:
            raise Refusal("takeoff is not supported by a rover")
        if self.mode != "GUIDED":
            raise Refusal(f"Takeoff: mode {self.mode} is not GUIDED")
        if not self.armed:
            raise Refusal("Takeoff: vehicle not armed")
        if not self.landed:
            raise Refusal("Takeoff: already flying")
        if not 0.5 <= altitude <= 500.0 or not math.isfinite(altitude):
            raise Refusal(f"Takeoff: altitude {altitude} out of range 0.5..500 m")
        self.target = (self.north, self.east, -altitude)

    def set_position_target(self, north: float, east: float, down: float | None) -> None:
        if self.mode != "GUIDED":
            raise Refusal(f"position target ignored: mode {self.mode} is not GUIDED")
        if not self.armed:
            raise Refusal("position target ignored: not armed")
        if self.is_copter and self.landed and (down is None or down >= -0.05):
            raise Refusal("position target ignored: copter is landed, take off first")
        for value in (north, east, down if down is not None else 0.0):
            if not math.isfinite(value):
                raise Refusal("position target ignored: non-finite coordinate")
        if not self.is_copter or down is None:
            down = self.down if self.is_copter else 0.0
        self.target = (north, east, down)

    def set_global_target(self, lat: float, lon: float, rel_alt: float | None) -> None:
        if not self.has_gps:
            raise Refusal("global position target ignored: no GPS")
        north, east, _ = displacement(self.home, GeoPoint(lat, lon, self.home.alt))
        self.set_position_target(north, east, None if rel_alt is None else -rel_alt)

    def change_speed(self, speed: float) -> None:
        if not math.isfinite(speed) or speed <= 0:
            raise Refusal(f"speed {speed} must be positive")
        self.speed_setting = min(speed, self.max_speed)

    def set_mission(self, items: list[MissionItem]) -> None:
        self.mission = [self.home_item(), *items[1:]] if items else [self.home_item()]
        self.mission_current = 0 if len(self.mission) <= 1 else 1
        if self.mode == "AUTO":
            self.target = None

    def start_mission(self, first: int = 1) -> None:
        if len(self.mission) <= 1:
            raise Refusal("Mission start: no mission")
        if not self.armed:
            raise Refusal("Mission start: not armed")
        self.mission_current = max(1, min(first, len(self.mission) - 1))
        self.mode = "AUTO"
        self.target = None

    # -- physics -----------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance `dt` simulated seconds."""
        self.time_s += dt
        self._drain(dt)
        if not self.armed:
            self.velocity = (0.0, 0.0, 0.0)
            return
        if self.battery.remaining <= 0.0 and self.mode not in ("LAND", HOLDING["rover"]):
            self.statustext.append("Battery failsafe")
            self.mode = "LAND" if self.is_copter else HOLDING["rover"]
            self.target = None
        if self.mode == "AUTO":
            self._auto_step()
        elif self.mode == "LAND" and self.is_copter:
            self.target = (self.north, self.east, 0.0)
        elif self.mode == "RTL":
            self._rtl_step()
        elif self.mode in ("LOITER", "HOLD", "BRAKE", "STABILIZE", "ALT_HOLD", "MANUAL"):
            self.target = None
        self._move(dt)
        self._auto_disarm()

    def _drain(self, dt: float) -> None:
        current = draw_amps(self.vehicle_type, self.armed, self.landed, self.ground_speed)
        self.battery.drain(current, dt)

    def _move(self, dt: float) -> None:
        if self.target is None:
            self.velocity = (0.0, 0.0, 0.0)
            return
        d_north, d_east = self.target[0] - self.north, self.target[1] - self.east
        d_down = self.target[2] - self.down if self.is_copter else 0.0
        horizontal = math.hypot(d_north, d_east)
        step_h = min(horizontal, self.speed_setting * dt)
        step_v = max(-self.climb_speed * dt, min(self.climb_speed * dt, d_down))
        if self.is_copter and self.landed and d_down < 0:
            step_h = 0.0  # climb clear of the ground before moving
        if horizontal > 1e-9:
            self.north += d_north / horizontal * step_h
            self.east += d_east / horizontal * step_h
            if step_h > 1e-6:
                self.heading_deg = math.degrees(math.atan2(d_east, d_north)) % 360.0
        self.down = min(0.0, self.down + step_v)
        scale = 1.0 / dt if dt > 0 else 0.0
        if horizontal > 1e-9:
            self.velocity = (d_north / horizontal * step_h * scale,
                             d_east / horizontal * step_h * scale, step_v * scale)
        else:
            self.velocity = (0.0, 0.0, step_v * scale)

    def _rtl_step(self) -> None:
        cruise = self.down if self.is_copter else 0.0
        self.target = (0.0, 0.0, cruise)
        if math.hypot(self.north, self.east) <= 0.5:
            self.mode = "LAND" if self.is_copter else HOLDING["rover"]
            self.target = (0.0, 0.0, 0.0) if self.is_copter else None

    def _auto_disarm(self) -> None:
        """ArduCopter's DISARM_DELAY: idle on the ground too long → disarm (rovers don't)."""
        if not self.is_copter:
            return
        moving = self.target is not None or self.mode == "AUTO"
        if not self.landed or (moving and self.mode != "LAND"):
            self.idle_since = self.time_s
            return
        if self.disarm_delay_s > 0 and self.time_s - self.idle_since >= self.disarm_delay_s:
            self.armed = False
            self.statustext.append("Auto disarmed")

    def _auto_step(self) -> None:
        while 0 < self.mission_current < len(self.mission):
            item = self.mission[self.mission_current]
            if item.command == DO_CHANGE_SPEED:
                if item.param2 > 0:
                    self.speed_setting = min(item.param2, self.max_speed)
                self._advance()
                continue
            if item.command not in NAV_COMMANDS:
                self._advance()  # DO commands we do not model complete at once
                continue
            if self._nav_item_done(item):
                self._advance()
                continue
            return
        self.target = None  # mission complete: hold here

    def _nav_item_done(self, item: MissionItem) -> bool:
        if item.command == NAV_TAKEOFF:
            if not self.is_copter:
                return True
            self.target = (self.north, self.east, -max(item.alt, 1.0))
            return abs(self.altitude - max(item.alt, 1.0)) < 0.3
        if self.is_copter and self.landed and item.command != NAV_LAND:
            return False  # ArduPilot waits on the ground for a takeoff item
        if item.command == NAV_LAND:
            self.target = (self.north, self.east, 0.0)
            return self.landed
        if item.command == NAV_RTL:
            self.target = (0.0, 0.0, self.down if self.is_copter else 0.0)
        else:
            north, east, _ = displacement(self.home, GeoPoint(item.lat, item.lon, self.home.alt))
            self.target = (north, east, -item.alt if self.is_copter else 0.0)
        radius = item.param2 if item.command == NAV_WAYPOINT and item.param2 > 0 else 0.5
        close = (math.hypot(self.target[0] - self.north, self.target[1] - self.east) <= radius
                 and abs(self.target[2] - self.down) <= 0.5)
        if not close:
            return False
        if item.command == NAV_LOITER_TIME:
            if self.loiter_until is None:
                self.loiter_until = self.time_s + max(0.0, item.param1)
            if self.time_s < self.loiter_until:
                return False
            self.loiter_until = None
        return True

    def _advance(self) -> None:
        self.reached.append(self.mission_current)
        self.mission_current += 1
