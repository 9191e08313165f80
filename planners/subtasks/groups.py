"""Resolve a `--group` argument into a `GroupProfile`.

Accepted forms, tried in order:

- a group name declared in the domain's groups.toml (`alpha`);
- a path to a TOML or JSON file: either `robots = [{id, type, skills?}, ...]` at top level
  or a `[groups.NAME]` table (the first group, or `path#NAME`);
- inline robot-type counts: `<type>:2,<type>:1`.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from ltlswarm.planners.subtasks.domain import DomainError, parse_group
from ltlswarm.planners.subtasks.domain_model import Domain
from ltlswarm.planners.subtasks.models import GroupProfile


def resolve_group(spec: str, domain: Domain) -> GroupProfile:
    """The group `spec` names (see module docstring); ValueError saying what is wrong."""
    if spec in domain.groups:
        return GroupProfile.from_spec(domain.groups[spec])
    path_text, _, name = spec.partition("#")
    path = Path(path_text)
    if path.suffix in (".toml", ".json") or path.is_file():
        return _from_file(path, name or None, domain)
    counts: dict[str, int] = {}
    for part in filter(None, (p.strip() for p in spec.split(","))):
        robot_type, _, count = part.partition(":")
        if robot_type not in domain.robot_types:
            raise ValueError(f"--group {spec!r}: not a group of the domain "
                             f"({', '.join(domain.groups) or 'none'}), not a file, and "
                             f"{robot_type!r} is not a robot type "
                             f"({', '.join(domain.robot_types)})")
        try:
            counts[robot_type] = counts.get(robot_type, 0) + int(count or 1)
        except ValueError as exc:
            raise ValueError(f"--group {spec!r}: bad count {count!r}") from exc
    if not counts:
        raise ValueError("--group is empty")
    return GroupProfile.from_types(spec, counts, domain)


def _from_file(path: Path, name: str | None, domain: Domain) -> GroupProfile:
    if not path.is_file():
        raise ValueError(f"group file {path} does not exist")
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"group file {path}: cannot parse: {exc}") from exc
    if "robots" in data:
        table, group_name = data, name or path.stem
    else:
        groups = data.get("groups") or {}
        if not groups:
            raise ValueError(f"group file {path}: needs `robots` or [groups.NAME]")
        group_name = name or next(iter(groups))
        if group_name not in groups:
            raise ValueError(f"group file {path}: no group {group_name!r} "
                             f"(has {', '.join(groups)})")
        table = groups[group_name]
    try:
        return GroupProfile.from_spec(parse_group(group_name, table, domain, str(path)))
    except DomainError as exc:
        raise ValueError(str(exc)) from exc
