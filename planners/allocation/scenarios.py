"""Instance generators: random small instances (oracle tests) and a domain's benchmark case.

`random_small_instance(rng)` draws 2-7 tasks over propositions a-d, 1-3 groups with random
skill subsets, and 1-3 missions from the patterns of S1's conjuncts: precedence `!b U a`,
response `G(a -> F b)`, eventually `F a`, ordering `F(a & F b)`, exclusion-after
`G(b -> G !a)` (no a once b happened).

`bench_instance(spec, seed)` draws a domain's benchmark case from data (`bench_spec(domain)`):
task instances of its task types (their propositions and required skills) and exploration
tasks, groups of its robot types (the union of their skills, moving at the slowest one's
speed) and missions over the task propositions. What the domain files do not say — how many
instances of each type, their mean durations, the groups, the missions and the bench's
online changes — is read from `allocation_bench.toml` in the domain's folder when there is
one, else defaulted: five instances per type lasting the sum of its skills' duration_s, the
domain's example groups (one group per robot type without them) and the missions derived
from its declared ones (`derived_missions`). `paper_instance(seed)` is the plant's case
(configs/domain/chemical_plant/allocation_bench.toml): 41 task instances, five groups of
the paper's twenty robots, six missions that encode Fig. S2's order plus response and
eventuality conjuncts.
"""

from __future__ import annotations

import random
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ltlswarm.planners.allocation.instance import Group, Instance, Mission, Options, Task
from ltlswarm.planners.ltl.parametric import DeclaredMission, ParametricMonitor, type_order
from ltlswarm.planners.subtasks.domain import load_domain
from ltlswarm.planners.subtasks.domain_model import Domain

PATTERNS = (
    "!{b} U {a}",
    "G({a} -> F {b})",
    "F {a}",
    "F({a} & F {b})",
    "G({b} -> G !{a})",
)
SMALL_PROPS = ("a", "b", "c", "d")
SMALL_SKILLS = ("s1", "s2", "s3")


def random_formula(rng: random.Random, props: tuple[str, ...] = SMALL_PROPS) -> str:
    """One pattern instantiated with two distinct propositions."""
    a, b = rng.sample(props, 2)
    return rng.choice(PATTERNS).format(a=a, b=b)


def random_small_instance(rng: random.Random, max_tasks: int = 7, max_groups: int = 3,
                          options: Options | None = None) -> Instance:
    """A random instance small enough for `exhaustive_optimum`."""
    n_tasks = rng.randint(2, max_tasks)
    n_groups = rng.randint(1, max_groups)
    props = SMALL_PROPS[: rng.randint(2, 4)]
    groups = []
    for g in range(n_groups):
        skills = frozenset(s for s in SMALL_SKILLS if rng.random() < 0.7)
        groups.append(Group(f"g{g}", skills, (rng.uniform(0, 50), rng.uniform(0, 50)),
                            rng.choice((1.0, 2.0))))
    # Every task needs skills some group has, so most instances are feasible.
    tasks = []
    for t in range(n_tasks):
        owner = rng.choice(groups)
        needed = frozenset(s for s in owner.skills if rng.random() < 0.5)
        tasks.append(Task(f"t{t}", rng.choice(props), (rng.uniform(0, 50), rng.uniform(0, 50)),
                          float(rng.randint(1, 20)), needed))
    missions = []
    for k in range(rng.randint(1, 3)):
        missions.append(Mission(f"m{k}", random_formula(rng, props)))
    return Instance(tuple(missions), tuple(tasks), tuple(groups), options or Options())


BENCH_FILE = "allocation_bench.toml"
DEFAULT_COUNT = 5  # instances per task type without a bench file
EXPLORATION_PROPOSITION = "explore"


class BenchSpecError(ValueError):
    """A bad benchmark spec; the message names the file and the key."""


@dataclass(frozen=True)
class TaskDraw:
    """`count` task instances of one proposition, lasting `duration` s ±20 %."""

    proposition: str
    type: str
    count: int
    duration: float
    skills: frozenset[str]


@dataclass(frozen=True)
class GroupDraw:
    """A benchmark group: its skills and speed (placed by `bench_instance`)."""

    id: str
    skills: frozenset[str]
    speed: float


@dataclass(frozen=True)
class BenchSpec:
    """A domain's benchmark case, seed aside: what to draw, and the online changes."""

    draws: tuple[TaskDraw, ...]
    groups: tuple[GroupDraw, ...]
    missions: tuple[Mission, ...]
    added_mission: Mission
    removed_group: str


def bench_spec(domain: Domain) -> BenchSpec:
    """`domain`'s benchmark spec: its folder's BENCH_FILE, defaults for what that omits."""
    file = Path(domain.source) / BENCH_FILE
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8")) if file.is_file() else {}
    except tomllib.TOMLDecodeError as error:
        raise BenchSpecError(f"{file}: cannot parse: {error}") from error
    return spec_from_data(domain, data, str(file))


def spec_from_data(domain: Domain, data: Mapping[str, Any], where: str = "<data>"
                   ) -> BenchSpec:
    """A benchmark spec from parsed data (the keys of BENCH_FILE, all optional)."""
    draws = [_task_draw(domain, name, entry, f"{where}: tasks.{name}")
             for name, entry in _table(data, "tasks", where, _default_tasks(domain)).items()]
    explore = _table(data, "exploration", where, {})
    skills = tuple(explore.get("skills", domain.exploration_skills[:1]))
    if any(s not in domain.skills for s in skills):
        raise BenchSpecError(f"{where}: exploration.skills: unknown skill among {skills}")
    count = _count(explore, DEFAULT_COUNT, f"{where}: exploration")
    if skills and count:
        proposition = str(explore.get("proposition", EXPLORATION_PROPOSITION))
        draws.append(TaskDraw(proposition, proposition, count,
                              float(explore.get("duration_s", domain.exploration_duration_s)),
                              frozenset(skills)))
    groups = ([_group_draw(domain, name, robots, f"{where}: groups.{name}")
               for name, robots in _table(data, "groups", where, {}).items()]
              if "groups" in data else _default_groups(domain))
    if not draws or not groups:
        raise BenchSpecError(f"{where}: a benchmark needs tasks and groups")
    missions = (tuple(_mission(m, f"{where}: missions[{i}]")
                      for i, m in enumerate(data["missions"]))
                if "missions" in data else derived_missions(domain))
    online = _table(data, "online", where, {})
    added = (_mission(online["mission"], f"{where}: online.mission") if "mission" in online
             else _default_added(domain, draws))
    removed = str(online.get("remove_group", groups[len(groups) // 2].id))
    if removed not in {g.id for g in groups}:
        raise BenchSpecError(f"{where}: online.remove_group {removed!r} is not a group")
    return BenchSpec(tuple(draws), tuple(groups), missions, added, removed)


def _table(data: Mapping[str, Any], key: str, where: str, default: Mapping[str, Any]
           ) -> Mapping[str, Any]:
    value = data.get(key, default)
    if not isinstance(value, Mapping):
        raise BenchSpecError(f"{where}: [{key}] must be a table")
    return value


def _count(entry: Mapping[str, Any], default: int, where: str) -> int:
    value = entry.get("count", default)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise BenchSpecError(f"{where}: count must be an integer >= 0, got {value!r}")
    return value


def _default_tasks(domain: Domain) -> dict[str, Any]:
    return {name: {} for name in domain.task_types() if domain.feature_types[name].proposition}


def _task_draw(domain: Domain, name: str, entry: Any, where: str) -> TaskDraw:
    try:
        feature = domain.task(name)
    except KeyError as error:
        raise BenchSpecError(f"{where}: {error.args[0]}") from error
    if not isinstance(entry, Mapping) or not feature.proposition:
        raise BenchSpecError(f"{where}: needs a table and a task type with a proposition")
    skills = frozenset(skill for skill, _ in feature.required_skills)
    duration = entry.get("duration_s", sum(domain.skills[s].duration_s for s in skills))
    return TaskDraw(feature.proposition, feature.name, _count(entry, DEFAULT_COUNT, where),
                    float(duration), skills)


def _default_groups(domain: Domain) -> list[GroupDraw]:
    """The domain's example groups (their robots' skills), else one robot per type."""
    speed = {name: kind.max_speed_mps for name, kind in domain.robot_types.items()}
    if domain.groups:
        return [GroupDraw(name, frozenset().union(*(r.skills for r in group.robots)),
                          min(speed[r.type] for r in group.robots))
                for name, group in domain.groups.items()]
    return [GroupDraw(name, kind.skills, kind.max_speed_mps)
            for name, kind in domain.robot_types.items()]


def _group_draw(domain: Domain, name: str, robots: Any, where: str) -> GroupDraw:
    if not isinstance(robots, Mapping) or not robots or any(
            t not in domain.robot_types or isinstance(n, bool) or not isinstance(n, int) or n < 1
            for t, n in robots.items()):
        raise BenchSpecError(f"{where}: needs robot type = count (>= 1), types among "
                             f"{sorted(domain.robot_types)}")
    kinds = [domain.robot_types[t] for t in robots]
    return GroupDraw(name, frozenset().union(*(k.skills for k in kinds)),
                     min(k.max_speed_mps for k in kinds))


def _mission(entry: Any, where: str) -> Mission:
    if not isinstance(entry, Mapping) or not all(
            isinstance(entry.get(k), str) for k in ("id", "formula")):
        raise BenchSpecError(f"{where}: a mission needs id and formula (text)")
    return Mission(entry["id"], entry["formula"])


def _any(names: Sequence[str]) -> str:
    return names[0] if len(names) == 1 else f"({' | '.join(names)})"


def derived_missions(domain: Domain) -> tuple[Mission, ...]:
    """Missions over task propositions read off the domain's declared missions: for the
    types that the same types wait for (`type_order`, Fig. S2's order), `!(later | ...) U
    (first | ...)` (none of the later ones done before one of the first is); and `F t & ...`
    over the types the missions oblige to be done once found. Types in file order."""
    props = [f.proposition for f in domain.feature_types.values()
             if f.kind == "task" and f.proposition]
    order = type_order(domain.missions, props)
    firsts: dict[tuple[str, ...], list[str]] = {}
    for first in props:
        later = tuple(p for p in props if (first, p) in order)
        if later:
            firsts.setdefault(later, []).append(first)
    missions = [Mission(f"order_{k + 1}", f"!{_any(later)} U {_any(first)}")
                for k, (later, first) in enumerate(firsts.items())]
    due = [p for p in props if _obliged(domain.missions, p)]
    if due:
        missions.append(Mission("complete", " & ".join(f"F {p}" for p in due)))
    return tuple(missions)


def _obliged(missions: Sequence[DeclaredMission], proposition: str) -> bool:
    """Whether one found task of the type, never done, leaves a declared mission unmet."""
    monitor = ParametricMonitor(missions)
    monitor.record(f"{proposition}#", proposition, "found", 0.0)
    monitor.close()
    return any(monitor.verdict(m.name).verdict == "unmet" for m in missions)


def _default_added(domain: Domain, draws: Sequence[TaskDraw]) -> Mission:
    """The online change's new mission without a bench file: a response along the first
    pair of the domain's order (else an eventuality)."""
    order = sorted(type_order(domain.missions, [d.proposition for d in draws]))
    formula = f"G({order[0][0]} -> F {order[0][1]})" if order else f"F {draws[0].proposition}"
    return Mission("added", formula)


def bench_instance(spec: BenchSpec, seed: int = 0, area: float = 400.0,
                   options: Options | None = None) -> Instance:
    """A benchmark case of `spec` (deterministic for a seed): sites in a square of `area` m,
    the groups on a line 20 m apart at the middle of its lower edge."""
    rng = random.Random(seed)
    tasks = []
    for draw in spec.draws:
        for index in range(draw.count):
            tasks.append(Task(
                f"{draw.proposition}_{index + 1}", draw.proposition,
                (round(rng.uniform(0, area), 1), round(rng.uniform(0, area), 1)),
                draw.duration * rng.uniform(0.8, 1.2), draw.skills, draw.type))
    rng.shuffle(tasks)
    middle = (len(spec.groups) - 1) / 2
    groups = tuple(Group(g.id, g.skills, (area / 2 + 20.0 * (index - middle), 0.0), g.speed)
                   for index, g in enumerate(spec.groups))
    return Instance(spec.missions, tuple(tasks), groups, options or Options())


def paper_instance(seed: int = 0, area: float = 400.0, options: Options | None = None,
                   domain: Domain | None = None) -> Instance:
    """The paper-sized case of `domain` (default: the plant's 41 tasks and 5 groups)."""
    return bench_instance(bench_spec(domain or load_domain()), seed, area, options)
