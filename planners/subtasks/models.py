"""Inputs and outputs of subtask generation: task, group, perception context, schemes.

A `Scheme` is the paper's layered DAG G_ω = (S_ω, D_ω, L_ω): steps (skill, resource, robot
count, duration and success estimates) with `depends_on` edges; exploration steps inserted
for missing resources carry candidate locations (the paper's (σ_r^exp, ℓ_r)). Only the
validator (`ltlswarm.planners.subtasks.validation`) builds schemes, so every `Scheme` that exists
has passed validation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.subtasks.domain_model import Domain, GroupSpec

Location = tuple[float, float]


@dataclass(frozen=True)
class TaskRequest:
    """A task a group must carry out."""

    task_id: str
    description: str  # natural language, e.g. "high-voltage electrical flame"
    task_type: str | None = None  # a task feature type of the domain, when perception knows it
    location: Location | None = None


@dataclass(frozen=True)
class RobotProfile:
    """One robot of the group as subtask generation sees it."""

    robot_id: str
    robot_type: str
    skills: frozenset[str]


@dataclass(frozen=True)
class GroupProfile:
    """The robots of a group (their skills bound what a scheme may use)."""

    group_id: str
    robots: tuple[RobotProfile, ...]

    @property
    def skills(self) -> frozenset[str]:
        """Union of the robots' skills."""
        return frozenset().union(*(r.skills for r in self.robots)) if self.robots else frozenset()

    def capable(self, skill: str) -> int:
        """How many robots of the group have `skill`."""
        return sum(skill in r.skills for r in self.robots)

    @classmethod
    def from_spec(cls, spec: GroupSpec) -> GroupProfile:
        """A profile of an example group of groups.toml."""
        return cls(spec.name, tuple(RobotProfile(r.id, r.type, r.skills) for r in spec.robots))

    @classmethod
    def from_types(cls, group_id: str, counts: Mapping[str, int], domain: Domain) -> GroupProfile:
        """A group of `counts[type]` robots of each type, ids `type1`, `type2`, ..."""
        robots = []
        for robot_type, count in counts.items():
            if robot_type not in domain.robot_types:
                raise KeyError(f"unknown robot type {robot_type!r}; "
                               f"known: {', '.join(domain.robot_types)}")
            skills = domain.robot_types[robot_type].skills
            robots += [RobotProfile(f"{robot_type}{i + 1}", robot_type, skills)
                       for i in range(count)]
        return cls(group_id, tuple(robots))


@dataclass(frozen=True)
class ResourceSighting:
    """A resource instance the group knows of (perceived or in the cloud repository)."""

    resource: str
    location: Location | None = None


@dataclass(frozen=True)
class PerceptionContext:
    """What the group perceives now: resources nearby and where missing ones may be."""

    resources: tuple[ResourceSighting, ...] = ()
    # resource -> regions worth exploring for it; "*" applies to every resource
    candidate_locations: Mapping[str, tuple[Location, ...]] = field(default_factory=dict)
    # resources searched for and not found (a scheme needing one is not offered)
    unavailable: frozenset[str] = frozenset()
    notes: str = ""  # free text from perception (fed to the LLM prompt)

    def available(self) -> frozenset[str]:
        """Names of the resources the group knows where to find."""
        return frozenset(s.resource for s in self.resources)

    def location_of(self, resource: str) -> Location | None:
        """Location of the first sighting of `resource`, if any."""
        return next((s.location for s in self.resources if s.resource == resource), None)

    def candidates_for(self, resource: str) -> tuple[Location, ...]:
        """Regions to explore for a missing `resource`."""
        return tuple(self.candidate_locations.get(resource, ())) + tuple(
            self.candidate_locations.get("*", ()))


@dataclass(frozen=True)
class Step:
    """One node of a scheme's layered DAG."""

    id: str
    skill: str
    resource: str | None
    robots: int
    duration: float  # seconds (estimate)
    success: float  # probability (estimate)
    depends_on: tuple[str, ...] = ()
    kind: str = "action"  # "action" or "exploration"
    candidate_locations: tuple[Location, ...] = ()  # exploration steps: where to look
    layer: int = 0  # longest dependency path from a root


@dataclass(frozen=True)
class Scheme:
    """A validated candidate way to carry out a task (a layered DAG of steps)."""

    scheme_id: str
    task_id: str
    task_type: str | None
    steps: tuple[Step, ...]
    reasoner: str  # which reasoner produced it
    used_llm: bool
    plan_id: str | None = None  # plan-library entry it was grounded in
    notes: tuple[str, ...] = ()  # repairs applied by the validator, in words

    def layers(self) -> list[list[Step]]:
        """Steps grouped by layer (layer 0 first)."""
        out: list[list[Step]] = [[] for _ in range(1 + max((s.layer for s in self.steps),
                                                             default=-1))]
        for step in self.steps:
            out[step.layer].append(step)
        return out

    def critical_path_s(self) -> float:
        """Longest chain of step durations (a lower bound of the scheme's makespan)."""
        finish: dict[str, float] = {}
        for step in sorted(self.steps, key=lambda s: s.layer):
            finish[step.id] = step.duration + max((finish[d] for d in step.depends_on),
                                                  default=0.0)
        return max(finish.values(), default=0.0)

    def success_estimate(self) -> float:
        """Product of the steps' success estimates (all must succeed)."""
        product = 1.0
        for step in self.steps:
            product *= step.success
        return product

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able form."""
        return {
            "scheme_id": self.scheme_id, "task_id": self.task_id, "task_type": self.task_type,
            "reasoner": self.reasoner, "used_llm": self.used_llm, "plan_id": self.plan_id,
            "notes": list(self.notes),
            "critical_path_s": self.critical_path_s(),
            "success_estimate": round(self.success_estimate(), 6),
            "steps": [{"id": s.id, "skill": s.skill, "resource": s.resource, "robots": s.robots,
                       "duration": s.duration, "success": s.success,
                       "depends_on": list(s.depends_on), "kind": s.kind, "layer": s.layer,
                       "candidate_locations": [list(c) for c in s.candidate_locations]}
                      for s in self.steps],
        }


@dataclass(frozen=True)
class GenerationEvent:
    """Something worth recording that happened while generating (repair, fallback, drop)."""

    kind: str  # retrieval, invalid_answer, repair_request, fallback, dropped_scheme, backend_error
    detail: str


@dataclass(frozen=True)
class RetrievalHit:
    """A plan-library entry retrieved for a task, with its similarity score."""

    plan_id: str
    task_type: str
    score: float
    text: str


@dataclass(frozen=True)
class GenerationResult:
    """What `SchemeGenerator.generate` returns: schemes and how they were made."""

    task_id: str
    schemes: tuple[Scheme, ...]
    events: tuple[GenerationEvent, ...]
    timings: Mapping[str, float]  # seconds per stage: retrieval, analysis, guide, sequencing...
    used_llm: bool  # True only if the returned schemes came from an LLM
    reasoner: str
    retrieved: tuple[RetrievalHit, ...] = ()
    attempts: int = 0  # LLM sequencing answers requested (0 for the offline reasoner)
    # what each LLM stage said (analysis, guide, answer_N): for the operator to verify
    stage_outputs: Mapping[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able form."""
        return {
            "task_id": self.task_id, "used_llm": self.used_llm, "reasoner": self.reasoner,
            "attempts": self.attempts, "timings": dict(self.timings),
            "stage_outputs": dict(self.stage_outputs),
            "schemes": [s.to_dict() for s in self.schemes],
            "events": [{"kind": e.kind, "detail": e.detail} for e in self.events],
            "retrieved": [{"plan_id": h.plan_id, "task_type": h.task_type,
                           "score": round(h.score, 4)} for h in self.retrieved],
        }


def to_assignment_subtasks(scheme: Scheme, task: TaskRequest,
                           context: PerceptionContext | None = None) -> list[dict[str, Any]]:
    """The scheme's steps as `planners/assignment` subtasks (JSON objects).

    Keys: id (`task/scheme/step`), skill, robots, duration, success, location, after,
    task, scheme; plus resource, resource_location and kind (ignored by the assignment
    parser). An action step is located at the task; an exploration step at its first
    candidate location, or at the task when there is none. Needs `task.location`.
    """
    if task.location is None:
        raise ValueError(f"task {task.task_id!r} has no location; the assignment needs one")
    context = context or PerceptionContext()
    prefix = f"{task.task_id}/{scheme.scheme_id}/"
    out = []
    for step in scheme.steps:
        if step.kind == "exploration":
            location = (step.candidate_locations[0] if step.candidate_locations
                        else task.location)
        else:
            location = task.location
        out.append({
            "id": prefix + step.id, "skill": step.skill, "robots": step.robots,
            "duration": step.duration, "success": step.success,
            "location": list(location),
            "after": [prefix + d for d in step.depends_on],
            "task": task.task_id, "scheme": scheme.scheme_id,
            "resource": step.resource, "kind": step.kind,
            "resource_location": (list(loc) if step.resource and
                                  (loc := context.location_of(step.resource)) else None),
        })
    return out
