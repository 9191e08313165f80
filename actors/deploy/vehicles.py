"""The bodies of a mission's robots: which driver each one has, and the simulated vehicles.

In the demo every robot has the in-process kinematic body (`drivers.kinematic`). With
`vehicles = "simulated"` in a deploy config, every helicopter and multirotor flies a
MAVLink copter simulator (`ltlswarm sitl --type copter`) and every legged robot walks a
quadruped simulator (`ltlswarm quadruped-sim`), each its own OS process started by deploy;
wheeled and tracked ground robots keep the kinematic body.

`vehicle_plan(robots, platforms, speedup, flight_s, base_port)` -> one `Vehicle` per simulated
robot (`platforms`: the domain's platform of each robot type):
its simulator's command line (port `base_port + k` for the k-th such robot in swarm order,
home at the robot's start, the robot type's cruise speed as the vehicle's speed limit, the
mission's speed-up; a copter's battery sized by `drivers.sitl.vehicle.battery_for` to fly
at cruise speed for `flight_s` with a 1.5 margin, as kinematic bodies never run flat) and
the `drivers.config.make_driver` config the robot uses to reach it. Deploy and the robots
processes compute the same plan from the same setup.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ltlswarm.protocols.roster import RobotSpec

DEFAULT_BASE_PORT = 15760
BATTERY_MARGIN = 1.5


@dataclass(frozen=True)
class Vehicle:
    """One simulated vehicle: how to start it and how its robot reaches it."""

    robot_id: str
    simulator: str  # copter or quadruped
    port: int
    argv: tuple[str, ...]  # ltlswarm arguments of the simulator process
    driver: dict[str, Any]  # make_driver config


def kinematic_body(robot: RobotSpec, speedup: float, state_hz: float,
                   aerial: bool, legged: bool) -> dict[str, Any]:
    """The in-process body of a robot: steps at the state rate, cruise speed as limit."""
    return {"id": robot.robot_id, "driver": "kinematic", "start": list(robot.position),
            "max_speed": robot.speed, "time_scale": speedup, "aerial": aerial,
            "legged": legged, "period": 1.0 / state_hz, "endurance_s": 1e9}


def simulator_of(platform: str) -> str | None:
    """The simulator process a platform flies or walks in (the drivers' own choice,
    `drivers.fleet.PLATFORM_SIMULATOR`): copter or quadruped; None — the kinematic body —
    for ground vehicles, which a deployment keeps in process, and unknown platforms."""
    from ltlswarm.drivers.fleet import PLATFORM_SIMULATOR

    simulator = PLATFORM_SIMULATOR.get(platform)
    return simulator if simulator in ("copter", "quadruped") else None


def vehicle_plan(robots: Sequence[RobotSpec], platforms: Mapping[str, str], speedup: float,
                 flight_s: float, base_port: int = DEFAULT_BASE_PORT) -> list[Vehicle]:
    """The simulated vehicles of a swarm (see the module docstring)."""
    from ltlswarm.drivers.geo import offset
    from ltlswarm.drivers.sitl.server import DEFAULT_HOME
    from ltlswarm.drivers.sitl.vehicle import battery_for

    origin = {"lat": DEFAULT_HOME.lat, "lon": DEFAULT_HOME.lon, "alt": DEFAULT_HOME.alt}
    plan: list[Vehicle] = []
    for robot in robots:
        simulator = simulator_of(platforms[robot.robot_type])
        if simulator is None:
            continue
        port = base_port + len(plan)
        x, y = robot.position[0], robot.position[1]
        argv: tuple[str, ...]
        driver: dict[str, Any]
        if simulator == "copter":
            home = offset(DEFAULT_HOME, y, x)
            argv = ("sitl", "--type", "copter", "--port", str(port), "--sysid",
                    str(len(plan) % 254 + 1), "--speed", repr(robot.speed), "--speedup",
                    repr(speedup), f"--home={home.lat!r},{home.lon!r},{home.alt!r}",
                    "--battery-mah",
                    repr(round(battery_for("copter", robot.speed, flight_s, BATTERY_MARGIN))))
            driver = {"id": robot.robot_id, "driver": "mavlink", "vehicle_type": "copter",
                      "connection": f"tcp:127.0.0.1:{port}", "max_speed": robot.speed,
                      "origin": origin, "time_scale": speedup}
        else:
            argv = ("quadruped-sim", "--port", str(port), "--speedup", repr(speedup),
                    f"--x={x!r}", f"--y={y!r}", "--max-speed", repr(robot.speed))
            driver = {"id": robot.robot_id, "driver": "quadruped", "port": port,
                      "time_scale": speedup, "max_speed": robot.speed}
        plan.append(Vehicle(robot.robot_id, simulator, port, argv, driver))
    return plan
