"""Swarm and deployment configs (TOML): who the actors are, and how to build each one.

`load_swarm_config(path)` reads a swarm file (see configs/swarm.toml): deployment name,
rates, clock, the cloud, the edges (one per group) and the robots. Every problem raises
`ConfigError` naming the field (`robots[3].group`, ...). `build_actor(config, actor_id,
clock)` makes the actor for one id — the single place that maps ids to actor classes, so
`swarm`, `deploy` and `actor` build identical actors. `load_deploy_config(path)` reads a
deployment file (see configs/deploy/local.toml).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace, KeySpaceError, check_chunk

ROBOT_TYPES = ("uheli", "uav", "ugv", "tugv", "dog")


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the field."""


@dataclass(frozen=True)
class RobotSpec:
    """One robot of the swarm."""

    robot_id: str  # unique id
    robot_type: str  # platform abbreviation: uheli, uav, ugv, tugv, dog
    group: str  # the group (edge) it belongs to
    position: tuple[float, float, float]  # start position, m
    speed: float  # cruise speed, m/s


@dataclass(frozen=True)
class EdgeSpec:
    """One edge actor and the group it runs."""

    edge_id: str  # unique id
    group: str  # group name


@dataclass(frozen=True)
class SwarmConfig:
    """The whole swarm: ids, groups and rates."""

    deployment: str  # key space prefix chunk
    cloud_id: str  # the cloud actor's id
    edges: tuple[EdgeSpec, ...]  # one per group
    robots: tuple[RobotSpec, ...]  # all robots
    state_hz: float = 10.0  # robot state rate
    status_hz: float = 1.0  # group status / heartbeat rate
    speedup: float = 1.0  # simulated seconds per wall second

    @property
    def keys(self) -> KeySpace:
        """The deployment's key space."""
        return KeySpace(self.deployment)

    @property
    def actor_ids(self) -> tuple[str, ...]:
        """Every actor id: cloud, edges, robots."""
        return (self.cloud_id, *(e.edge_id for e in self.edges), *(r.robot_id for r in self.robots))

    def members(self, group: str) -> tuple[RobotSpec, ...]:
        """Robots of one group."""
        return tuple(r for r in self.robots if r.group == group)

    def role_of(self, actor_id: str) -> str:
        """cloud, edge or robot; ConfigError for an unknown id."""
        if actor_id == self.cloud_id:
            return "cloud"
        if any(e.edge_id == actor_id for e in self.edges):
            return "edge"
        if any(r.robot_id == actor_id for r in self.robots):
            return "robot"
        raise ConfigError(f"no actor {actor_id!r} in the swarm config")


@dataclass(frozen=True)
class DeployConfig:
    """A deployment: the swarm file, the router endpoint, whether to start the router."""

    swarm_path: Path  # absolute path of the swarm config
    router: str  # router endpoint, e.g. tcp/127.0.0.1:7447
    start_router: bool = True  # start an embedded router (else use a running one)


def load_swarm_config(path: str | Path) -> SwarmConfig:
    """Read and check a swarm TOML file."""
    data = read_toml(path)
    return parse_swarm_config(data)


def parse_swarm_config(data: dict[str, Any]) -> SwarmConfig:
    """Check a swarm config already parsed into plain values."""
    known = {"deployment", "state_hz", "status_hz", "clock", "cloud", "edges", "robots"}
    only_fields(data, known, "")
    deployment = _id(data.get("deployment", "default"), "deployment")
    cloud = _table(data.get("cloud", {}), "cloud")
    only_fields(cloud, {"id"}, "cloud.")
    edges = tuple(_edge(item, i) for i, item in enumerate(_list(data.get("edges"), "edges")))
    robots = tuple(_robot(item, i) for i, item in enumerate(_list(data.get("robots"), "robots")))
    clock = _table(data.get("clock", {}), "clock")
    only_fields(clock, {"speedup"}, "clock.")
    config = SwarmConfig(
        deployment=deployment,
        cloud_id=_id(cloud.get("id", "cloud"), "cloud.id"),
        edges=edges,
        robots=robots,
        state_hz=positive_number(data.get("state_hz", 10.0), "state_hz"),
        status_hz=positive_number(data.get("status_hz", 1.0), "status_hz"),
        speedup=positive_number(clock.get("speedup", 1.0), "clock.speedup"),
    )
    ids = config.actor_ids
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ConfigError(f"actor ids must be unique: {duplicates} repeated")
    groups = [e.group for e in edges]
    if len(set(groups)) != len(groups):
        raise ConfigError("edges: each group has exactly one edge")
    for index, robot in enumerate(robots):
        if robot.group not in groups:
            raise ConfigError(f"robots[{index}].group: no edge runs group {robot.group!r}")
    return config


def load_deploy_config(path: str | Path) -> DeployConfig:
    """Read a deployment TOML file; `swarm` is resolved relative to it."""
    data = read_toml(path)
    only_fields(data, {"swarm", "router", "start_router"}, "")
    swarm = data.get("swarm")
    if not isinstance(swarm, str):
        raise ConfigError("swarm: expected the path of a swarm config")
    router, start_router = router_fields(data)
    swarm_path = (Path(path).resolve().parent / swarm).resolve()
    load_swarm_config(swarm_path)  # fail early, naming the field
    return DeployConfig(swarm_path=swarm_path, router=router, start_router=start_router)


def build_actor(
    config: SwarmConfig, actor_id: str, clock: SimClock, classes: Mapping[str, type] | None = None
):
    """The actor for `actor_id` (cloud, edge or robot), built from the config.

    `classes` maps a role to the class to build (default: CloudActor, EdgeActor,
    RobotActor); a later capability passes its subclasses here instead of editing this.
    Constructors: cloud `(actor_id, *, config, clock)`, edge `(EdgeSpec, *, config,
    clock)`, robot `(RobotSpec, *, config, clock)`.
    """
    from ltlswarm.actors.cloud import CloudActor
    from ltlswarm.actors.edge import EdgeActor
    from ltlswarm.actors.robot import RobotActor

    chosen = {"cloud": CloudActor, "edge": EdgeActor, "robot": RobotActor, **(classes or {})}
    role = config.role_of(actor_id)
    if role == "cloud":
        return chosen["cloud"](actor_id, config=config, clock=clock)
    if role == "edge":
        edge = next(e for e in config.edges if e.edge_id == actor_id)
        return chosen["edge"](edge, config=config, clock=clock)
    robot = next(r for r in config.robots if r.robot_id == actor_id)
    return chosen["robot"](robot, config=config, clock=clock)


# field checks (also used by actors.mission_deploy_config)
def router_fields(data: Mapping[str, Any]) -> tuple[str, bool]:
    """The deploy file's `router` endpoint and `start_router` flag, checked."""
    router = data.get("router", "tcp/127.0.0.1:7447")
    if not isinstance(router, str) or "/" not in router:
        raise ConfigError(f"router: expected an endpoint like tcp/127.0.0.1:7447, got {router!r}")
    start_router = data.get("start_router", True)
    if not isinstance(start_router, bool):
        raise ConfigError("start_router: expected true or false")
    return router, start_router


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML file's tables; ConfigError when it is missing or not TOML."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None


def only_fields(table: Mapping[str, Any], allowed: set[str], prefix: str) -> None:
    """ConfigError naming the first field of `table` not in `allowed`."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown field; known: {sorted(allowed)}")


def _table(value: Any, field: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{field}: expected a table")
    return value


def _list(value: Any, field: str) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{field}: expected a non-empty array of tables")
    return value


def _id(value: Any, field: str) -> str:
    try:
        return check_chunk(value, field)
    except KeySpaceError as error:
        raise ConfigError(f"{field}: {error}") from None


def positive_number(value: Any, field: str) -> float:
    """`value` as a float > 0 (not a bool), else ConfigError naming `field`."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ConfigError(f"{field}: expected a positive number, got {value!r}")
    return float(value)


def _edge(item: Any, index: int) -> EdgeSpec:
    table = _table(item, f"edges[{index}]")
    only_fields(table, {"id", "group"}, f"edges[{index}].")
    return EdgeSpec(
        edge_id=_id(table.get("id"), f"edges[{index}].id"),
        group=_id(table.get("group"), f"edges[{index}].group"),
    )


def _robot(item: Any, index: int) -> RobotSpec:
    where = f"robots[{index}]"
    table = _table(item, where)
    only_fields(table, {"id", "type", "group", "position", "speed"}, f"{where}.")
    robot_type = table.get("type")
    if robot_type not in ROBOT_TYPES:
        raise ConfigError(f"{where}.type: {robot_type!r} is not one of {list(ROBOT_TYPES)}")
    position = table.get("position", [0.0, 0.0, 0.0])
    if (
        not isinstance(position, list)
        or len(position) != 3
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in position)
    ):
        raise ConfigError(f"{where}.position: expected [x, y, z] in metres")
    return RobotSpec(
        robot_id=_id(table.get("id"), f"{where}.id"),
        robot_type=robot_type,
        group=_id(table.get("group"), f"{where}.group"),
        position=(float(position[0]), float(position[1]), float(position[2])),
        speed=positive_number(table.get("speed", 1.0), f"{where}.speed"),
    )
