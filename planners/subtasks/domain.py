"""Load a domain (skills, robot types, feature types, resources, plan library) from data.

A domain is a folder of data files a user can edit or copy for another domain, no code:

- `domain.toml` (or `.json`): `[domain]`, `[skills.*]`, `[robot_types.*]`, `[tasks.*]`,
  `[resources.*]`;
- `plans.toml` (optional): `[[plans]]` entries, the plan library;
- `groups.toml` (optional): example robot groups;
- `expert_schemes.json` (optional): hand-written schemes, ground truth for plan quality;
- `missions.toml` (optional): `[[missions]]` (name, formula, text), the domain's declared
  missions over its task types (planners.ltl.parametric), checked at load.

A single file holding all sections works too. Every cross-reference is checked (a robot
type's skills, a task's required skills, a resource's users, a plan's task type) and a bad
file raises `DomainError` naming the file and the key.

The default is the chemical-plant domain of the paper in `configs/domain/chemical_plant/`.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

from ltlswarm.planners.ltl import LtlSyntaxError
from ltlswarm.planners.ltl.parametric import DeclaredMission, MissionDeclarationError, declare
from ltlswarm.planners.subtasks.domain_model import (
    PLATFORMS,
    PRIMITIVES,
    Domain,
    ExpertScheme,
    ExpertStep,
    FeatureType,
    GroupSpec,
    PlanEntry,
    Resource,
    RobotSpec,
    RobotType,
    Skill,
)

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_DOMAIN_DIR = REPO_ROOT / "configs" / "domain" / "chemical_plant"
_PARTS = ("domain", "plans", "groups", "expert_schemes", "missions")


class DomainError(ValueError):
    """Domain data is malformed or inconsistent; the message names the file and key."""


def load_domain(path: str | Path | None = None) -> Domain:
    """Load the domain in folder or file `path` (default: the shipped chemical-plant domain)."""
    root = Path(path) if path is not None else DEFAULT_DOMAIN_DIR
    if not root.exists():
        raise DomainError(f"{root}: no such domain folder or file")
    data: dict[str, Any] = {}
    files = [root] if root.is_file() else _part_files(root)
    if not files:
        raise DomainError(f"{root}: no domain.toml or domain.json in the folder")
    for file in files:
        content = _read(file)
        if file.stem == "expert_schemes" and "expert_schemes" not in content:
            content = {"expert_schemes": content}
        for key, value in content.items():
            if key in data and isinstance(value, dict) and isinstance(data[key], dict):
                data[key] = {**data[key], **value}
            else:
                data[key] = value
    return build_domain(data, source=str(root))


def _part_files(folder: Path) -> list[Path]:
    found = []
    for part in _PARTS:
        for suffix in (".toml", ".json"):
            candidate = folder / f"{part}{suffix}"
            if candidate.is_file():
                found.append(candidate)
    if not any(f.stem == "domain" for f in found):
        return []
    return found


def _read(file: Path) -> dict[str, Any]:
    try:
        if file.suffix == ".toml":
            return tomllib.loads(file.read_text(encoding="utf-8"))
        if file.suffix == ".json":
            loaded = json.loads(file.read_text(encoding="utf-8"))
            if not isinstance(loaded, dict):
                raise DomainError(f"{file}: top level must be an object")
            return loaded
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise DomainError(f"{file}: cannot parse: {exc}") from exc
    raise DomainError(f"{file}: unsupported file type (use .toml or .json)")


def build_domain(data: dict[str, Any], source: str = "<data>") -> Domain:
    """Build and cross-check a `Domain` from already-parsed data (same keys as the files)."""
    where = source
    head = _table(data, "domain", where, required=False)
    skills = {name: _skill(name, spec, f"{where}: skills.{name}")
              for name, spec in _table(data, "skills", where).items()}
    if not skills:
        raise DomainError(f"{where}: [skills] is empty")
    robot_types = {name: _robot_type(name, spec, skills, f"{where}: robot_types.{name}")
                   for name, spec in _table(data, "robot_types", where).items()}
    resources = {name: _resource(name, spec, skills, f"{where}: resources.{name}")
                 for name, spec in _table(data, "resources", where, required=False).items()}
    features: dict[str, FeatureType] = {}
    for name, spec in _table(data, "tasks", where).items():
        features[name] = _task(name, spec, skills, f"{where}: tasks.{name}")
    for name, resource in resources.items():
        if name in features:
            raise DomainError(f"{where}: {name!r} is both a task and a resource")
        features[name] = FeatureType(name, "resource", resource.description,
                                     aliases=resource.aliases)
    exploration = tuple(head.get("exploration_skills", ()))
    preparatory = tuple(head.get("preparatory_skills", ()))
    for key, listed in (("exploration_skills", exploration), ("preparatory_skills", preparatory)):
        for skill in listed:
            if skill not in skills:
                raise DomainError(f"{where}: domain.{key} names unknown skill {skill!r}")
    for skill in exploration:  # an exploration skill searches unless it says otherwise
        declared = _table(data, "skills", where)[skill].get("primitive", "search")
        if declared != "search":
            raise DomainError(f"{where}: exploration skill {skill!r} needs primitive = "
                              f"\"search\", got {declared!r}")
        skills[skill] = replace(skills[skill], primitive="search")
    domain = Domain(
        name=str(head.get("name", Path(source).stem)),
        description=str(head.get("description", "")),
        skills=skills,
        robot_types=robot_types,
        feature_types=features,
        resources=resources,
        plans=(),
        exploration_skills=exploration,
        preparatory_skills=preparatory,
        exploration_duration_s=float(head.get("exploration_duration_s", 60.0)),
        exploration_success=float(head.get("exploration_success", 0.7)),
        source=source,
    )
    _check_aliases(domain, where)
    plans = tuple(_plan(i, spec, domain, f"{where}: plans[{i}]")
                  for i, spec in enumerate(data.get("plans", [])))
    if len({p.id for p in plans}) != len(plans):
        raise DomainError(f"{where}: plan ids are not unique")
    groups = {name: parse_group(name, spec, domain, f"{where}: groups.{name}")
              for name, spec in _table(data, "groups", where, required=False).items()}
    experts = _expert_schemes(data.get("expert_schemes", {}), domain, where)
    missions = _missions(data.get("missions", []), domain, where)
    return Domain(**{**domain.__dict__, "plans": plans, "groups": groups,
                     "expert_schemes": experts, "missions": missions})


def _missions(data: Any, domain: Domain, where: str) -> tuple[DeclaredMission, ...]:
    """The domain's declared missions, each checked against its task types."""
    if not isinstance(data, list):
        raise DomainError(f"{where}: missions must be a list of tables ([[missions]])")
    types = domain.task_propositions()
    missions: list[DeclaredMission] = []
    for index, spec in enumerate(data):
        at = f"{where}: missions[{index}]"
        if not isinstance(spec, dict) or not isinstance(spec.get("formula"), str):
            raise DomainError(f"{at}: needs name and formula (text)")
        name = str(spec.get("name", ""))
        if any(m.name == name for m in missions):
            raise DomainError(f"{at}: mission name {name!r} twice")
        try:
            missions.append(declare(name, spec["formula"], types,
                                    text=" ".join(str(spec.get("text", "")).split())))
        except (LtlSyntaxError, MissionDeclarationError) as error:
            raise DomainError(f"{at} ({name}): {error}") from error
    return tuple(missions)


def _table(data: dict, key: str, where: str, required: bool = True) -> dict[str, Any]:
    value = data.get(key)
    if value is None:
        if required:
            raise DomainError(f"{where}: missing [{key}]")
        return {}
    if not isinstance(value, dict):
        raise DomainError(f"{where}: [{key}] must be a table")
    return value


def _strings(spec: dict, key: str, where: str) -> tuple[str, ...]:
    value = spec.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise DomainError(f"{where}: {key} must be a list of strings")
    return tuple(value)


def _number(spec: dict, key: str, default: float, where: str, low: float, high: float) -> float:
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise DomainError(f"{where}: {key} must be a number in [{low}, {high}], got {value!r}")
    return float(value)


def _skill(name: str, spec: Any, where: str) -> Skill:
    if not isinstance(spec, dict):
        raise DomainError(f"{where}: must be a table")
    return Skill(
        name=name,
        description=str(spec.get("description", "")),
        aliases=_strings(spec, "aliases", where),
        phrases=_strings(spec, "phrases", where),
        duration_s=_number(spec, "duration_s", 30.0, where, 0.001, 1e6),
        success=_number(spec, "success", 0.9, where, 0.001, 1.0),
        primitive=_choice(spec, "primitive", PRIMITIVES, where),
        payload=str(spec.get("payload", name)),
        search_radius_m=_number(spec, "search_radius_m", 15.0, where, 0.1, 1e5),
        search_spacing_m=_number(spec, "search_spacing_m", 5.0, where, 0.1, 1e4),
    )


def _choice(spec: dict, key: str, allowed: tuple[str, ...], where: str) -> str:
    value = spec.get(key, allowed[0])
    if value not in allowed:
        raise DomainError(f"{where}: {key} must be one of {', '.join(allowed)}, got {value!r}")
    return str(value)


def _known_skills(names: tuple[str, ...], skills: dict, where: str, key: str) -> frozenset[str]:
    unknown = [n for n in names if n not in skills]
    if unknown:
        raise DomainError(f"{where}: {key} names unknown skills {unknown}")
    return frozenset(names)


def _robot_type(name: str, spec: Any, skills: dict, where: str) -> RobotType:
    if not isinstance(spec, dict):
        raise DomainError(f"{where}: must be a table")
    own = _known_skills(_strings(spec, "skills", where), skills, where, "skills")
    reserved = _strings(spec, "reserved_skills", where)
    if not set(reserved) <= own:
        raise DomainError(f"{where}: reserved_skills {sorted(set(reserved) - own)} are not "
                          f"among the type's skills")
    rings = spec.get("patrol_rings_m", [])
    if not isinstance(rings, list) or not all(
            isinstance(r, (int, float)) and not isinstance(r, bool) and r > 0 for r in rings):
        raise DomainError(f"{where}: patrol_rings_m must be a list of positive numbers (m)")
    platform = str(spec.get("platform", "kinematic"))
    if platform not in PLATFORMS:
        raise DomainError(f"{where}: platform must be one of {', '.join(sorted(PLATFORMS))}, "
                          f"got {platform!r}")
    return RobotType(
        abbreviation=name,
        name=str(spec.get("name", name)),
        platform=platform,
        max_speed_mps=_number(spec, "max_speed_mps", 1.0, where, 0.001, 1e4),
        skills=own,
        cruise_speed_mps=(_number(spec, "cruise_speed_mps", 1.0, where, 0.001, 1e4)
                          if "cruise_speed_mps" in spec else None),
        patrol_rings_m=tuple(float(r) for r in rings),
        reserved_skills=reserved,
    )


def _resource(name: str, spec: Any, skills: dict, where: str) -> Resource:
    if not isinstance(spec, dict):
        raise DomainError(f"{where}: must be a table")
    return Resource(
        name=name,
        description=str(spec.get("description", "")),
        used_by=_known_skills(_strings(spec, "used_by", where), skills, where, "used_by"),
        portable=bool(spec.get("portable", True)),
        aliases=_strings(spec, "aliases", where),
    )


def _task(name: str, spec: Any, skills: dict, where: str) -> FeatureType:
    if not isinstance(spec, dict):
        raise DomainError(f"{where}: must be a table")
    required = spec.get("required_skills", {})
    if not isinstance(required, dict) or not required:
        raise DomainError(f"{where}: required_skills must be a non-empty table skill = count")
    _known_skills(tuple(required), skills, where, "required_skills")
    for skill, count in required.items():
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise DomainError(f"{where}: required_skills.{skill} must be an integer >= 1")
    return FeatureType(
        name=name,
        kind="task",
        description=str(spec.get("name", spec.get("description", name))),
        required_skills=tuple(required.items()),
        proposition=spec.get("proposition"),
        category=spec.get("category"),
        aliases=_strings(spec, "aliases", where),
    )


def _check_aliases(domain: Domain, where: str) -> None:
    for label, table in (("skill", domain.skills), ("feature", domain.feature_types)):
        seen: dict[str, str] = {}
        for name, item in table.items():
            for alias in (name, *item.aliases):
                key = alias.lower().replace(" ", "_")
                if seen.get(key, name) != name:
                    raise DomainError(f"{where}: {label} alias {alias!r} of {name!r} "
                                      f"already names {seen[key]!r}")
                seen[key] = name


def _plan(index: int, spec: Any, domain: Domain, where: str) -> PlanEntry:
    if not isinstance(spec, dict) or not isinstance(spec.get("text"), str) or not spec["text"]:
        raise DomainError(f"{where}: a plan needs a non-empty text")
    task_type = domain.canonical_feature(str(spec.get("task_type", "")))
    if task_type is None or domain.feature_types[task_type].kind != "task":
        raise DomainError(f"{where}: task_type {spec.get('task_type')!r} is not a task of the "
                          f"domain")
    return PlanEntry(id=str(spec.get("id", f"plan_{index}")), task_type=task_type,
                     text=" ".join(spec["text"].split()),
                     titles=_strings(spec, "titles", where), source=str(spec.get("source", "")))


def parse_group(name: str, spec: Any, domain: Domain, where: str) -> GroupSpec:
    """A group table `{robots = [{id, type, skills?}, ...]}` checked against the domain."""
    robots = spec.get("robots") if isinstance(spec, dict) else None
    if not isinstance(robots, list) or not robots:
        raise DomainError(f"{where}: robots must be a non-empty list")
    specs = []
    for i, robot in enumerate(robots):
        if not isinstance(robot, dict) or robot.get("type") not in domain.robot_types:
            raise DomainError(f"{where}: robots[{i}] needs a type among "
                              f"{sorted(domain.robot_types)}")
        skills = (_known_skills(_strings(robot, "skills", where), dict(domain.skills), where,
                                f"robots[{i}].skills") if "skills" in robot
                  else domain.robot_types[robot["type"]].skills)
        specs.append(RobotSpec(str(robot.get("id", f"{name}_{i}")), robot["type"], skills))
    if len({r.id for r in specs}) != len(specs):
        raise DomainError(f"{where}: robot ids are not unique")
    return GroupSpec(name, str(spec.get("description", "")), tuple(specs))


def _expert_schemes(data: Any, domain: Domain, where: str) -> dict:
    if not isinstance(data, dict):
        raise DomainError(f"{where}: expert_schemes must be an object task_type -> schemes")
    result: dict[str, tuple[ExpertScheme, ...]] = {}
    for task_type, schemes in data.get("schemes", data).items():
        if task_type in ("source", "quirks"):
            continue
        ctx = f"{where}: expert_schemes.{task_type}"
        if domain.canonical_feature(task_type) != task_type:
            raise DomainError(f"{ctx}: not a canonical task type of the domain")
        parsed = []
        for scheme in schemes:
            steps = tuple(ExpertStep(str(s["id"]), s["skill"], s.get("resource") or None,
                                     tuple(str(d) for d in s.get("depends_on", [])))
                          for s in scheme["steps"])
            for step in steps:
                if step.skill not in domain.skills:
                    raise DomainError(f"{ctx}: unknown skill {step.skill!r}")
                if step.resource is not None and step.resource not in domain.resources:
                    raise DomainError(f"{ctx}: unknown resource {step.resource!r}")
            parsed.append(ExpertScheme(task_type, str(scheme.get("name", "")), steps))
        result[task_type] = tuple(parsed)
    return result


def load_paraphrases(path: str | Path | None = None) -> dict[str, str]:
    """Retrieval test queries of a domain folder (`paraphrases.toml`): text -> task type."""
    root = Path(path) if path is not None else DEFAULT_DOMAIN_DIR
    file = root / "paraphrases.toml" if root.is_dir() else root
    if not file.is_file():
        return {}
    queries = _table(_read(file), "queries", str(file))
    if not all(isinstance(v, str) for v in queries.values()):
        raise DomainError(f"{file}: every query must map to a task type name")
    return dict(queries)
