"""Build a driver from a config dict, and launch the simulators as processes.

`make_driver(config)` — the one entry point robot actors use:

    {"id": "copter1", "driver": "mavlink", "connection": "tcp:127.0.0.1:5770",
     "vehicle_type": "copter", "origin": "-35.363261,149.165230,584", "time_scale": 10}
    {"id": "legged1", "driver": "quadruped", "host": "127.0.0.1", "port": 9100, "max_speed": 2.0}
    {"id": "rover9", "driver": "kinematic", "start": [0, 0, 0], "max_speed": 2.0}

Unknown keys are an error naming them. `spawn_sitl` / `spawn_quadruped_sim` start
`ltlswarm sitl` / `ltlswarm quadruped-sim` as child processes (for in-process use,
construct `SitlServer` / `QuadrupedServer` and `await server.start()`).
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from typing import Any

from ltlswarm.drivers.base import Driver, Site
from ltlswarm.drivers.geo import GeoPoint, parse_geo

COMMON = {"id", "driver", "time_scale"}
ALLOWED = {
    "mavlink": COMMON | {"connection", "vehicle_type", "origin", "cruise_altitude", "max_speed",
                         "heartbeat_period", "missed_heartbeats", "command_timeout",
                         "command_retries", "connect_timeout", "source_system",
                         "local_origin", "position_timeout"},
    "quadruped": COMMON | {"host", "port", "control_period", "reply_timeout", "retries",
                           "max_silent", "max_speed"},
    "kinematic": COMMON | {"start", "max_speed", "aerial", "legged", "period", "endurance_s"},
}


def _origin(value: Any) -> GeoPoint | None:
    if value is None or isinstance(value, GeoPoint):
        return value
    if isinstance(value, str):
        return parse_geo(value)
    if isinstance(value, dict):
        return GeoPoint(float(value["lat"]), float(value["lon"]), float(value.get("alt", 0.0)))
    if isinstance(value, (list, tuple)) and len(value) in (2, 3):
        return GeoPoint(*(float(v) for v in value))
    raise ValueError(f"origin must be 'LAT,LON[,ALT]', a dict or a list, got {value!r}")


def make_driver(config: dict[str, Any]) -> Driver:
    """A driver for the robot described by `config` (see module docstring)."""
    kind = config.get("driver")
    if kind not in ALLOWED:
        raise ValueError(f"driver must be one of {sorted(ALLOWED)}, got {kind!r}")
    unknown = set(config) - ALLOWED[kind]
    if unknown:
        raise ValueError(f"unknown {kind} driver settings: {sorted(unknown)}")
    robot_id = str(config.get("id", "")) or "robot"
    options = {k: v for k, v in config.items() if k not in {"id", "driver"}}
    if kind == "mavlink":
        from ltlswarm.drivers.mavlink_driver import MavlinkDriver

        if "connection" not in options:
            raise ValueError("mavlink driver needs 'connection' (e.g. tcp:127.0.0.1:5760)")
        connection = options.pop("connection")
        options["origin"] = _origin(options.get("origin"))
        if "local_origin" in options:
            options["local_origin"] = _origin(options["local_origin"])
        return MavlinkDriver(robot_id, connection, **options)
    if kind == "quadruped":
        from ltlswarm.drivers.quadruped.codec import DEFAULT_LIMITS
        from ltlswarm.drivers.quadruped.driver import QuadrupedDriver

        if "max_speed" in options:  # the robot's forward limit (its simulator's --max-speed)
            top = float(options.pop("max_speed"))
            if not math.isfinite(top) or top <= 0:
                raise ValueError(f"quadruped max_speed must be positive m/s, got {top!r}")
            options["limits"] = replace(DEFAULT_LIMITS, vx=top)
        return QuadrupedDriver(robot_id, **options)
    from ltlswarm.drivers.kinematic import KinematicDriver

    if "start" in options:
        options["start"] = Site.from_value(options["start"])
    return KinematicDriver(robot_id, **options)


def spawn_sitl(vehicle_type: str, instance: int, *, speedup: float = 1.0,
               home: str | None = None, speed: float = 2.0, **popen: Any) -> subprocess.Popen:
    """Start `ltlswarm sitl` as a child process (listening on 5760 + 10·instance)."""
    argv = [sys.executable, "-m", "ltlswarm.tools.cli", "sitl", "--type", vehicle_type,
            "--instance", str(instance), "--speedup", str(speedup), "--speed", str(speed)]
    if home:
        argv += ["--home", home]
    return subprocess.Popen(argv, **popen)


def spawn_quadruped_sim(port: int, *, speedup: float = 1.0, **popen: Any) -> subprocess.Popen:
    """Start `ltlswarm quadruped-sim` as a child process."""
    argv = [sys.executable, "-m", "ltlswarm.tools.cli", "quadruped-sim", "--port", str(port),
            "--speedup", str(speedup)]
    return subprocess.Popen(argv, **popen)
