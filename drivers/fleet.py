"""A simulated fleet in one process: one simulator per robot, and the driver configs.

`start_fleet(robots, origin=..., speedup=...)` starts, for each robot `{"id", "type",
"x", "y"}` (type = a robot type of the domain, `domain_path=`), the simulator its
platform talks to — a `SitlServer` copter for helicopters and multirotors, a rover for
wheeled and tracked vehicles, a `QuadrupedServer` for quadrupeds — on an OS-chosen
loopback port, with its home at the robot's start position, and returns a
`SimulatedFleet` whose `configs[robot_id]` is ready for `make_driver`. With
`kind="kinematic"` no simulator is started and every robot gets a kinematic body.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ltlswarm.drivers.geo import GeoPoint, offset
from ltlswarm.drivers.quadruped.server import QuadrupedServer
from ltlswarm.drivers.sitl.server import DEFAULT_HOME, SitlServer

PLATFORM_SIMULATOR = {"helicopter": "copter", "multirotor": "copter", "wheeled": "rover",
                      "tracked": "rover", "quadruped": "quadruped"}


@dataclass
class SimulatedFleet:
    """Running simulators and the driver config of each robot."""

    configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    servers: dict[str, SitlServer | QuadrupedServer] = field(default_factory=dict)

    async def close(self) -> None:
        for server in self.servers.values():
            await server.close()


def _robot_type(domain: Any, robot: dict[str, Any]) -> Any:
    kind = domain.robot_types.get(robot.get("type"))
    if kind is None:
        raise ValueError(f"robot {robot.get('id')!r}: unknown type {robot.get('type')!r}; "
                         f"known: {sorted(domain.robot_types)}")
    return kind


async def start_fleet(robots: list[dict[str, Any]], *, origin: GeoPoint = DEFAULT_HOME,
                      speedup: float = 1.0, kind: str = "simulated",
                      domain_path: str | None = None) -> SimulatedFleet:
    """Start one simulator per robot (see module docstring); closes them all on error."""
    from ltlswarm.planners.subtasks.domain import load_domain

    if kind not in ("simulated", "kinematic"):
        raise ValueError(f"kind must be simulated or kinematic, got {kind!r}")
    domain = load_domain(domain_path)
    fleet = SimulatedFleet()
    try:
        for robot in robots:
            robot_id = str(robot.get("id") or "")
            if not robot_id or robot_id in fleet.configs:
                raise ValueError(f"robot ids must be unique and non-empty, got {robot_id!r}")
            robot_type = _robot_type(domain, robot)
            x, y = float(robot.get("x", 0.0)), float(robot.get("y", 0.0))
            simulator = PLATFORM_SIMULATOR.get(robot_type.platform, "kinematic")
            speed = robot_type.max_speed_mps
            if kind == "kinematic" or simulator == "kinematic":  # no simulator for it
                fleet.configs[robot_id] = {
                    "id": robot_id, "driver": "kinematic", "start": [x, y, 0.0],
                    "max_speed": speed, "time_scale": speedup,
                    "aerial": robot_type.aerial, "legged": robot_type.legged}
            elif simulator == "quadruped":
                bridge = QuadrupedServer(port=0, speedup=speedup, x=x, y=y)
                await bridge.start()
                fleet.servers[robot_id] = bridge
                fleet.configs[robot_id] = {"id": robot_id, "driver": "quadruped",
                                           "port": bridge.port, "time_scale": speedup}
            else:
                sysid = len(fleet.servers) % 254 + 1
                vehicle = SitlServer(simulator, port=0, sysid=sysid, speed=speed,
                                     speedup=speedup, home=offset(origin, y, x))
                await vehicle.start()
                fleet.servers[robot_id] = vehicle
                fleet.configs[robot_id] = {
                    "id": robot_id, "driver": "mavlink", "vehicle_type": simulator,
                    "connection": f"tcp:127.0.0.1:{vehicle.port}", "max_speed": speed,
                    "origin": {"lat": origin.lat, "lon": origin.lon, "alt": origin.alt},
                    "time_scale": speedup}
    except BaseException:
        await fleet.close()
        raise
    return fleet
