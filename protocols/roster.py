"""Who is who in a deployment: the cloud, one edge per robot group, and the robots.

`Roster` is derived from a scenario's swarm file (`ltlswarm.actors.deploy.builder`); every
actor and core of a run holds the same one, so they agree on ids, groups, robot types,
start positions (the groups' bases) and cruise speeds. It is data only: nothing here reads
files. Ids are valid key chunks (`protocols.keys.check_chunk`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ltlswarm.protocols.keys import KeySpace, check_chunk


class RosterError(ValueError):
    """A roster that cannot work (duplicate ids, a robot of no group, ...)."""


@dataclass(frozen=True)
class RobotSpec:
    """One robot of the swarm."""

    robot_id: str  # unique id
    robot_type: str  # the domain's robot type
    group: str  # the group (edge) it belongs to
    position: tuple[float, float, float]  # start position, m (its group's base area)
    speed: float  # cruise speed, m/s


@dataclass(frozen=True)
class EdgeSpec:
    """One edge actor and the group it runs."""

    edge_id: str  # unique id
    group: str  # group name


@dataclass(frozen=True)
class Roster:
    """The whole swarm: ids, groups and rates (see the module docstring)."""

    deployment: str  # key space prefix chunk
    cloud_id: str  # the cloud actor's id
    edges: tuple[EdgeSpec, ...]  # one per group
    robots: tuple[RobotSpec, ...]  # all robots
    state_hz: float = 10.0  # robot state rate (wall Hz)
    status_hz: float = 1.0  # group status / heartbeat rate (wall Hz)
    speedup: float = 1.0  # simulated seconds per wall second

    def __post_init__(self) -> None:
        check_chunk(self.deployment, "deployment")
        ids = self.actor_ids
        for actor_id in ids:
            check_chunk(actor_id, "actor id")
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        if repeated:
            raise RosterError(f"actor ids must be unique: {repeated} repeated")
        groups = [e.group for e in self.edges]
        if len(set(groups)) != len(groups):
            raise RosterError("each group has exactly one edge")
        for robot in self.robots:
            if robot.group not in groups:
                raise RosterError(f"robot {robot.robot_id}: no edge runs group {robot.group!r}")

    @property
    def keys(self) -> KeySpace:
        """The deployment's key space."""
        return KeySpace(self.deployment)

    @property
    def actor_ids(self) -> tuple[str, ...]:
        """Every actor id: cloud, edges, robots."""
        return (self.cloud_id, *(e.edge_id for e in self.edges),
                *(r.robot_id for r in self.robots))

    @property
    def groups(self) -> tuple[str, ...]:
        """The groups, in edge order."""
        return tuple(e.group for e in self.edges)

    def members(self, group: str) -> tuple[RobotSpec, ...]:
        """Robots of one group."""
        return tuple(r for r in self.robots if r.group == group)

    def robot(self, robot_id: str) -> RobotSpec:
        """One robot's spec (KeyError if unknown)."""
        for robot in self.robots:
            if robot.robot_id == robot_id:
                return robot
        raise KeyError(robot_id)

    def edge_of(self, group: str) -> str | None:
        """The edge id running `group` (None if no edge does)."""
        return next((e.edge_id for e in self.edges if e.group == group), None)

    def group_of_edge(self, edge_id: str) -> str | None:
        """The group an edge runs (None for an unknown edge)."""
        return next((e.group for e in self.edges if e.edge_id == edge_id), None)

    def group_of_robot(self, robot_id: str) -> str:
        """The group of a robot ('' if unknown)."""
        return next((r.group for r in self.robots if r.robot_id == robot_id), "")

    def role_of(self, actor_id: str) -> str:
        """cloud, edge or robot; RosterError for an unknown id."""
        if actor_id == self.cloud_id:
            return "cloud"
        if any(e.edge_id == actor_id for e in self.edges):
            return "edge"
        if any(r.robot_id == actor_id for r in self.robots):
            return "robot"
        raise RosterError(f"no actor {actor_id!r} in the roster")
