"""Allocation instances: typed data, JSON in, validation that names the offending field.

An instance is what the cloud knows when it allocates (times in seconds, sites in metres):

    {"missions": [{"id": "a_first", "formula": "!b U a"}],
     "tasks":    [{"id": "a1", "proposition": "a", "site": [10.0, 4.0],
                   "duration": 60.0, "skills": ["look", "lift"]}],
     "groups":   [{"id": "g1", "skills": ["look", "lift", "watch"],
                   "position": [0.0, 0.0], "speed": 2.0, "available_at": 0.0,
                   "skill_ready": {"lift": 120.0}}],
     "options":  {"eta1": 0.01, "eta2": 5.0, "H": 4, "poset_sync": true}}

A task may give `type` instead of (or beside) `proposition`; without `proposition` the type
*is* the proposition. `available_at` (optional, default 0) is when the group is free at its
`position`. `skill_ready` (optional, default none) says when the group's robots with a
skill are next free: a task that needs the skill starts no earlier (a group whose only
robot able to lift is committed until 120 s cannot start a lift before then, however free
its other robots are). Every option is optional (see `Options`). Structural errors raise
`InstanceError` whose message starts with the JSON path of the bad field
(`tasks[3].site: ...`). Magnitudes are bounded so that no travel time or schedule can
overflow: coordinates within +-MAX_COORDINATE metres, durations and `available_at` at most
MAX_SECONDS, speeds at least MIN_SPEED. A proposition must be a name the LTL parser reads
as that one proposition (`ltlswarm.planners.ltl.parser.is_proposition_name`: not `G`, `true`, or
`Fire`, which reads as `F ire`). Semantic trouble (no capable group, unsatisfiable missions) is
not an error here: the allocator explains it in its result.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ltlswarm.planners.ltl.parser import is_proposition_name

MAX_COORDINATE = 1e7
"""Largest |x| or |y| of a site or position, metres (10,000 km)."""
MAX_SECONDS = 1e8
"""Largest duration or `available_at`, seconds (about three years)."""
MIN_SPEED = 1e-3
"""Slowest group speed, metres per second."""


class InstanceError(ValueError):
    """A malformed instance; the message names the offending field path."""


@dataclass(frozen=True)
class Mission:
    """One active mission."""

    id: str
    formula: str
    """LTL text over task propositions (syntax of planners.ltl.parse)."""


@dataclass(frozen=True)
class Task:
    """One task instance to allocate to exactly one group."""

    id: str
    proposition: str
    """The atomic proposition its completion makes true (one letter `{proposition}`)."""
    site: tuple[float, float]
    duration: float
    skills: frozenset[str]
    """Skills the executing group must have (all of them)."""
    type: str = ""
    """Task type (informational; defaults to the proposition)."""


@dataclass(frozen=True)
class Group:
    """One robot group: the union of its robots' skills, moving at `speed`."""

    id: str
    skills: frozenset[str]
    position: tuple[float, float]
    speed: float
    available_at: float = 0.0
    skill_ready: tuple[tuple[str, float], ...] = ()
    """(skill, seconds): a task needing the skill starts no earlier (its robots are busy)."""

    def can_do(self, task: Task) -> bool:
        """True when the group has every skill the task requires."""
        return task.skills <= self.skills

    def ready_for(self, task: Task) -> float:
        """The earliest start the group's committed robots allow `task` (0: no bound)."""
        return max((at for skill, at in self.skill_ready if skill in task.skills), default=0.0)

    def travel_time(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """Straight-line travel time between two sites."""
        return math.hypot(a[0] - b[0], a[1] - b[1]) / self.speed


@dataclass(frozen=True)
class Options:
    """Search weights and limits (paper eq. S10 and stage I)."""

    eta1: float = 0.01
    """Weight of the summed group cost C_m (travel plus work seconds) in chi."""
    eta2: float = 5.0
    """Weight of the summed distance-to-acceptance in chi (seconds per automaton step)."""
    H: int = 4
    """Nodes selected for expansion per round."""
    poset_sync: bool = True
    """Add R-poset precedence (start after start) and exclusion (no overlap) to the LP."""
    selection: str = "bound"
    """'bound': chi with max T_m replaced by an admissible makespan bound; 'paper': eq. S10."""
    seed: int = 0
    """Seed of the randomised dives (results are reproducible for a given seed)."""


@dataclass(frozen=True)
class Instance:
    """Missions, tasks, groups and options; ids are unique within each list."""

    missions: tuple[Mission, ...]
    tasks: tuple[Task, ...]
    groups: tuple[Group, ...]
    options: Options = field(default_factory=Options)

    def to_json(self) -> dict[str, Any]:
        """The instance as JSON-ready data (inverse of `instance_from_data`)."""
        return {
            "missions": [{"id": m.id, "formula": m.formula} for m in self.missions],
            "tasks": [
                {"id": t.id, "proposition": t.proposition, "type": t.type or t.proposition,
                 "site": list(t.site), "duration": t.duration, "skills": sorted(t.skills)}
                for t in self.tasks
            ],
            "groups": [
                {"id": g.id, "skills": sorted(g.skills), "position": list(g.position),
                 "speed": g.speed, "available_at": g.available_at,
                 **({"skill_ready": dict(g.skill_ready)} if g.skill_ready else {})}
                for g in self.groups
            ],
            "options": {
                "eta1": self.options.eta1, "eta2": self.options.eta2, "H": self.options.H,
                "poset_sync": self.options.poset_sync, "selection": self.options.selection,
                "seed": self.options.seed,
            },
        }


def _fail(path: str, message: str) -> InstanceError:
    return InstanceError(f"{path}: {message}")


def _mapping(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _fail(path, f"expected an object, got {type(value).__name__}")
    return value


def _list(value: Any, path: str) -> Sequence[Any]:
    if not isinstance(value, list | tuple):
        raise _fail(path, f"expected a list, got {type(value).__name__}")
    return value


def _string(value: Any, path: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(path, "expected a non-empty string")
    return value.strip()


def _number(value: Any, path: str, *, minimum: float = 0.0, strict: bool = False,
            maximum: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(path, f"expected a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise _fail(path, "expected a finite number")
    if number < minimum or (strict and number <= minimum):
        raise _fail(path, f"must be {'>' if strict else '>='} {minimum}, got {number}")
    if number > maximum:
        raise _fail(path, f"must be <= {maximum:g}, got {number:g}")
    return number


def _point(value: Any, path: str) -> tuple[float, float]:
    items = _list(value, path)
    if len(items) != 2:
        raise _fail(path, f"expected [x, y], got {len(items)} numbers")
    return (
        _number(items[0], f"{path}[0]", minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE),
        _number(items[1], f"{path}[1]", minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE),
    )


def _skills(value: Any, path: str) -> frozenset[str]:
    return frozenset(_string(s, f"{path}[{i}]") for i, s in enumerate(_list(value, path)))


def _unique(ids: list[str], path: str) -> None:
    seen: set[str] = set()
    for index, item in enumerate(ids):
        if item in seen:
            raise _fail(f"{path}[{index}].id", f"duplicate id {item!r}")
        seen.add(item)


def mission_from_data(data: Any, path: str = "mission") -> Mission:
    """One mission from JSON data."""
    raw = _mapping(data, path)
    return Mission(_string(raw.get("id"), f"{path}.id"),
                   _string(raw.get("formula"), f"{path}.formula"))


def task_from_data(data: Any, path: str = "task") -> Task:
    """One task instance from JSON data."""
    raw = _mapping(data, path)
    if raw.get("proposition") is None and raw.get("type") is None:
        raise _fail(f"{path}.proposition", "missing (give 'proposition' or 'type')")
    kind = _string(raw["type"], f"{path}.type") if raw.get("type") is not None else ""
    proposition = (_string(raw["proposition"], f"{path}.proposition")
                   if raw.get("proposition") is not None else kind)
    if not is_proposition_name(proposition):
        raise _fail(f"{path}.proposition", f"{proposition!r} is not an atomic proposition "
                    "(an LTL keyword or constant, operators glued to a name such as "
                    "'Fire' = F ire, or not one identifier)")
    return Task(
        id=_string(raw.get("id"), f"{path}.id"),
        proposition=proposition,
        site=_point(raw.get("site"), f"{path}.site"),
        duration=_number(raw.get("duration"), f"{path}.duration", maximum=MAX_SECONDS),
        skills=_skills(raw.get("skills", []), f"{path}.skills"),
        type=kind or proposition,
    )


def group_from_data(data: Any, path: str = "group") -> Group:
    """One robot group from JSON data."""
    raw = _mapping(data, path)
    return Group(
        id=_string(raw.get("id"), f"{path}.id"),
        skills=_skills(raw.get("skills", []), f"{path}.skills"),
        position=_point(raw.get("position"), f"{path}.position"),
        speed=_number(raw.get("speed"), f"{path}.speed", minimum=MIN_SPEED),
        available_at=_number(raw.get("available_at", 0.0), f"{path}.available_at",
                             maximum=MAX_SECONDS),
        skill_ready=_skill_ready(raw.get("skill_ready", {}), f"{path}.skill_ready"),
    )


def _skill_ready(value: Any, path: str) -> tuple[tuple[str, float], ...]:
    """{skill: seconds} -> sorted (skill, seconds) pairs."""
    raw = _mapping(value, path)
    pairs = []
    for skill, at in raw.items():
        if not isinstance(skill, str) or not skill:
            raise _fail(path, f"skill names must be non-empty strings, not {skill!r}")
        pairs.append((skill, _number(at, f"{path}.{skill}", maximum=MAX_SECONDS)))
    return tuple(sorted(pairs))


def options_from_data(data: Any, path: str = "options") -> Options:
    """Search options from JSON data (unknown keys are an error: they are typos)."""
    raw = _mapping(data if data is not None else {}, path)
    known = set(Options.__dataclass_fields__)
    for key in raw:
        if key not in known:
            raise _fail(f"{path}.{key}", f"unknown option (known: {', '.join(sorted(known))})")
    options = Options()
    if "eta1" in raw:
        options = replace(options, eta1=_number(raw["eta1"], f"{path}.eta1"))
    if "eta2" in raw:
        options = replace(options, eta2=_number(raw["eta2"], f"{path}.eta2"))
    if "H" in raw:
        h = raw["H"]
        if isinstance(h, bool) or not isinstance(h, int) or h < 1:
            raise _fail(f"{path}.H", "expected an integer >= 1")
        options = replace(options, H=h)
    if "poset_sync" in raw:
        if not isinstance(raw["poset_sync"], bool):
            raise _fail(f"{path}.poset_sync", "expected true or false")
        options = replace(options, poset_sync=raw["poset_sync"])
    if "selection" in raw:
        if raw["selection"] not in {"bound", "paper"}:
            raise _fail(f"{path}.selection", "expected 'bound' or 'paper'")
        options = replace(options, selection=raw["selection"])
    if "seed" in raw:
        if isinstance(raw["seed"], bool) or not isinstance(raw["seed"], int):
            raise _fail(f"{path}.seed", "expected an integer")
        options = replace(options, seed=raw["seed"])
    return options


def instance_from_data(data: Any) -> Instance:
    """Validate JSON data (as from json.load) and build an Instance."""
    raw = _mapping(data, "instance")
    for key in raw:
        if key not in {"missions", "tasks", "groups", "options"}:
            raise _fail(key, "unknown top-level key (expected missions, tasks, groups, options)")
    missions = [mission_from_data(m, f"missions[{i}]")
                for i, m in enumerate(_list(raw.get("missions", []), "missions"))]
    tasks = [task_from_data(t, f"tasks[{i}]")
             for i, t in enumerate(_list(raw.get("tasks", []), "tasks"))]
    groups = [group_from_data(g, f"groups[{i}]")
              for i, g in enumerate(_list(raw.get("groups", []), "groups"))]
    _unique([m.id for m in missions], "missions")
    _unique([t.id for t in tasks], "tasks")
    _unique([g.id for g in groups], "groups")
    return Instance(tuple(missions), tuple(tasks), tuple(groups),
                    options_from_data(raw.get("options"), "options"))


def load_instance(text: str) -> Instance:
    """Parse JSON text into an Instance (InstanceError on bad JSON or bad fields)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InstanceError(f"instance: not JSON ({error.msg} at line {error.lineno}, "
                            f"column {error.colno})") from error
    return instance_from_data(data)
