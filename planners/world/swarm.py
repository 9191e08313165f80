"""Swarm configs (TOML): robots, their groups and bodies, and what each group can staff.

`configs/scenarios/swarm_paper.toml` is the paper's swarm. Groups give robot counts per
type (`robots = { <type> = 2, <type> = 1 }`) and a base; robot ids are `<group>_<type><n>`;
`[bodies]` picks a body per type and `[[robot]]` overrides one robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ltlswarm.planners.world.config import ScenarioError, _Reader, read_toml

BODIES = ("mavlink", "quadruped", "kinematic")


@dataclass(frozen=True)
class RobotConfig:
    """One robot of the swarm."""

    id: str
    type: str
    group: str
    body: str
    start: tuple[float, float]


@dataclass(frozen=True)
class SwarmConfig:
    """The swarm: robots with their groups and bodies."""

    name: str
    robots: tuple[RobotConfig, ...]

    @property
    def groups(self) -> dict[str, tuple[RobotConfig, ...]]:
        """Robots of each group, in file order."""
        result: dict[str, list[RobotConfig]] = {}
        for robot in self.robots:
            result.setdefault(robot.group, []).append(robot)
        return {name: tuple(robots) for name, robots in result.items()}


def load_swarm(path: str | Path, domain: Any) -> SwarmConfig:
    """Parse a swarm file: groups with robot counts per type, bodies, optional overrides."""
    path = Path(path)
    data = read_toml(path)
    root = _Reader(data, str(path))
    root.only("swarm", "bodies", "groups", "robot")
    bodies = root.sub("bodies")
    for robot_type, body in bodies.table.items():
        if robot_type not in domain.robot_types or body not in BODIES:
            raise ScenarioError(
                f"{bodies.where}.{robot_type}: needs a robot type and a body in {BODIES}"
            )
    overrides = {}
    robot_tables = data.get("robot", [])
    if not isinstance(robot_tables, list):
        raise ScenarioError(f"{path}: [[robot]] must be an array of tables")
    for i, spec in enumerate(robot_tables):
        reader = _Reader(spec, f"{path}: robot[{i}]")
        reader.only("id", "body", "start")
        if not isinstance(spec.get("id"), str):
            raise ScenarioError(f"{reader.where}.id: must name a robot")
        if spec.get("body") not in (*BODIES, None):
            raise ScenarioError(f"{reader.where}.body: must be one of {BODIES}")
        if "start" in spec:
            reader.point("start", (0.0, 0.0))
        overrides[spec["id"]] = spec
    robots: list[RobotConfig] = []
    for group, spec in root.sub("groups").table.items():
        reader = _Reader(spec, f"{path}: groups.{group}")
        reader.only("base", "robots")
        base = reader.point("base", (50.0, 50.0))
        counts = reader.sub("robots")
        for robot_type in counts.table:
            if robot_type not in domain.robot_types:
                raise ScenarioError(f"{counts.where}.{robot_type}: not a robot type")
            for k in range(1, counts.integer(robot_type, low=0) + 1):
                robot_id = f"{group}_{robot_type}{k}"
                over = overrides.pop(robot_id, {})
                offset = 6.0 * len([r for r in robots if r.group == group])
                start = tuple(over.get("start", (base[0] + offset, base[1])))  # checked above
                body = over.get("body") or bodies.table.get(robot_type, "kinematic")
                robots.append(
                    RobotConfig(
                        robot_id, robot_type, group, body, (float(start[0]), float(start[1]))
                    )
                )
    if overrides:
        raise ScenarioError(f"{path}: [[robot]] overrides name unknown robots {sorted(overrides)}")
    if not robots:
        raise ScenarioError(f"{path}: the swarm has no robots")
    return SwarmConfig(str(data.get("swarm", {}).get("name", path.stem)), tuple(robots))


def group_capability_gaps(
    swarm: SwarmConfig, domain: Any, task_types: list[str] | None = None
) -> dict[str, list[str]]:
    """Per group, the table S3 requirements it cannot staff ("task: skill needs n, has m")."""
    gaps: dict[str, list[str]] = {}
    for group, robots in swarm.groups.items():
        for task in task_types or list(domain.task_types()):
            for skill, count in domain.feature_types[task].required_skills:
                able = sum(skill in domain.robot_types[r.type].skills for r in robots)
                if able < count:
                    gaps.setdefault(group, []).append(
                        f"{task}: {skill} needs {count} robots, group has {able}"
                    )
    return gaps
