"""Typed domain data: skills, robot types, feature types, resources, plans, expert schemes.

Everything here is immutable and built by `ltlswarm.planners.subtasks.domain.load_domain`. Names
are canonical (the paper's table S2 skill names, table S3 feature names); `Domain` resolves
the aliases that other sources use (`inspect` -> `inspection`) through its lookup methods.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ltlswarm.planners.ltl.parametric import DeclaredMission

# the platform kinds the drivers know (drivers.fleet, drivers.primitives)
AERIAL_PLATFORMS = frozenset({"helicopter", "multirotor"})
LEGGED_PLATFORMS = frozenset({"quadruped"})
PLATFORMS = AERIAL_PLATFORMS | LEGGED_PLATFORMS | frozenset({"wheeled", "tracked", "kinematic"})
PRIMITIVES = ("work", "operate", "search", "carry")


@dataclass(frozen=True)
class Skill:
    """A robot skill (table S2)."""

    name: str
    description: str
    aliases: tuple[str, ...] = ()
    phrases: tuple[str, ...] = ()  # words in plan text that name this skill (offline reasoner)
    duration_s: float = 30.0  # default duration estimate of one step with this skill
    success: float = 0.9  # default success-probability estimate
    # how a robot carries it out (drivers.primitives): "work" (go to the site and run the
    # payload), "operate" (go to a fixed resource and operate it), "search" (sweep a square
    # around the site) or "carry" (pick up, drop off)
    primitive: str = "work"
    payload: str = ""  # the payload actuated while working (default: the skill's name)
    search_radius_m: float = 15.0  # half-width of a search's square
    search_spacing_m: float = 5.0  # distance between a search's sweep lines


@dataclass(frozen=True)
class RobotType:
    """A robot platform type (table S2 row)."""

    abbreviation: str  # the type's key in the domain
    name: str
    platform: str  # helicopter, multirotor, wheeled, tracked, quadruped (PLATFORMS)
    max_speed_mps: float
    skills: frozenset[str]
    cruise_speed_mps: float | None = None  # simulated bodies' speed (default max_speed_mps)
    patrol_rings_m: tuple[float, ...] = ()  # idle patrol loops' half-sizes; () waits at base
    reserved_skills: tuple[str, ...] = ()  # offered only these while others cover the rest

    @property
    def aerial(self) -> bool:
        return self.platform in AERIAL_PLATFORMS

    @property
    def legged(self) -> bool:
        return self.platform in LEGGED_PLATFORMS

    @property
    def cruise_speed(self) -> float:
        return self.cruise_speed_mps if self.cruise_speed_mps is not None else self.max_speed_mps


@dataclass(frozen=True)
class FeatureType:
    """A feature the swarm can perceive: a task to carry out or a resource to use (table S3)."""

    name: str
    kind: str  # "task" or "resource"
    description: str
    required_skills: tuple[tuple[str, int], ...] = ()  # (skill, robot count), table S3 order
    proposition: str | None = None  # LTL proposition of table S1 (tasks only)
    category: str | None = None  # the domain's category of the type (any name)
    aliases: tuple[str, ...] = ()

    def robot_count(self, skill: str, default: int = 1) -> int:
        """Robots table S3 asks for `skill` in this task (default when it names none)."""
        return dict(self.required_skills).get(skill, default)


@dataclass(frozen=True)
class Resource:
    """A resource: carried to the task (portable) or operated in place (fixed)."""

    name: str
    description: str
    used_by: frozenset[str]  # skills that use it
    portable: bool = True
    aliases: tuple[str, ...] = ()


@dataclass(frozen=True)
class PlanEntry:
    """One plan of the plan library: the RAG corpus."""

    id: str
    task_type: str
    text: str
    titles: tuple[str, ...] = ()
    source: str = ""

    def index_texts(self) -> tuple[str, ...]:
        """The texts the retriever embeds for this entry: the plan and its titles."""
        return (self.text, *self.titles)


@dataclass(frozen=True)
class ExpertStep:
    """One step of a hand-written expert scheme (ground truth for plan quality)."""

    id: str
    skill: str
    resource: str | None
    depends_on: tuple[str, ...]


@dataclass(frozen=True)
class ExpertScheme:
    """A hand-written scheme for a task type (from the authors' config.json)."""

    task_type: str
    name: str
    steps: tuple[ExpertStep, ...]


@dataclass(frozen=True)
class RobotSpec:
    """A robot of an example group: id, type and its skills."""

    id: str
    type: str
    skills: frozenset[str]


@dataclass(frozen=True)
class GroupSpec:
    """An example robot group declared in groups.toml."""

    name: str
    description: str
    robots: tuple[RobotSpec, ...]


@dataclass(frozen=True)
class Domain:
    """All domain data a planner needs; built by `load_domain`."""

    name: str
    description: str
    skills: Mapping[str, Skill]
    robot_types: Mapping[str, RobotType]
    feature_types: Mapping[str, FeatureType]  # tasks and resources
    resources: Mapping[str, Resource]
    plans: tuple[PlanEntry, ...]
    expert_schemes: Mapping[str, tuple[ExpertScheme, ...]] = field(default_factory=dict)
    groups: Mapping[str, GroupSpec] = field(default_factory=dict)
    exploration_skills: tuple[str, ...] = ()
    # skills that only observe: a task may use them before its LTL predecessors are done
    preparatory_skills: tuple[str, ...] = ()
    exploration_duration_s: float = 60.0
    exploration_success: float = 0.7
    source: str = ""  # where it was loaded from
    missions: tuple[DeclaredMission, ...] = ()  # declared missions over task types

    def category_names(self) -> tuple[str, ...]:
        """The task types' categories, in file order, each once."""
        return tuple(dict.fromkeys(f.category for f in self.feature_types.values()
                                   if f.kind == "task" and f.category))

    def skills_with_primitive(self, primitive: str) -> frozenset[str]:
        """The skills carried out by `primitive` ("carry", "search", ...)."""
        return frozenset(n for n, s in self.skills.items() if s.primitive == primitive)

    def task_propositions(self) -> frozenset[str]:
        """The proposition abbreviations of the domain's task types."""
        return frozenset(f.proposition for f in self.feature_types.values()
                         if f.kind == "task" and f.proposition)

    def task_with_proposition(self, proposition: str) -> FeatureType | None:
        """The task type whose proposition abbreviation is `proposition` (None: none)."""
        return next((f for f in self.feature_types.values()
                     if f.kind == "task" and f.proposition == proposition), None)

    # -- lookups that resolve aliases ------------------------------------------------
    def canonical_skill(self, name: str) -> str | None:
        """The table S2 name of a skill given its name or an alias; None if unknown."""
        return _resolve(name, self.skills, lambda s: s.aliases)

    def canonical_resource(self, name: str) -> str | None:
        """The canonical name of a resource given its name or an alias; None if unknown."""
        return _resolve(name, self.resources, lambda r: r.aliases)

    def canonical_feature(self, name: str) -> str | None:
        """The canonical name of a feature type (task or resource); None if unknown."""
        return _resolve(name, self.feature_types, lambda f: f.aliases)

    def task_types(self) -> tuple[str, ...]:
        """Names of the task feature types, in file order."""
        return tuple(n for n, f in self.feature_types.items() if f.kind == "task")

    def task(self, name: str) -> FeatureType:
        """The task feature type called `name` (or an alias); KeyError naming it if unknown."""
        canonical = self.canonical_feature(name)
        if canonical is None or self.feature_types[canonical].kind != "task":
            raise KeyError(f"unknown task type {name!r}; known: {', '.join(self.task_types())}")
        return self.feature_types[canonical]

    def plans_for(self, task_type: str) -> tuple[PlanEntry, ...]:
        """Plan-library entries of one task type."""
        return tuple(p for p in self.plans if p.task_type == task_type)


def _resolve(name: str, table: Mapping, aliases_of) -> str | None:
    key = name.strip()
    if key in table:
        return key
    folded = key.lower().replace(" ", "_")
    for canonical, item in table.items():
        if folded == canonical.lower() or folded in (a.lower().replace(" ", "_")
                                                     for a in aliases_of(item)):
            return canonical
    return None

