"""Allocation results: status, makespan, per-group plans with times, explanations, stats.

JSON form (`AllocationResult.to_json()`):

    {"status": "optimal" | "feasible" | "infeasible" | "unknown",
     "makespan": 312.5, "objective": 318.2,
     "groups": [{"id": "g1", "end": 312.5, "cost": 290.0,
                 "tasks": [{"id": "tp1", "start": 12.0, "end": 72.0, "travel": 12.0}]}],
     "trace": ["tp1", "af2", ...],
     "missions": [{"id": "m1", "satisfied": true, "distance": 0.0}],
     "explanations": [{"kind": "no_capable_group", "subject": "t7", "message": "..."}],
     "stats": {"expansions": 812, "nodes": 20311, ...}}

`optimal`: the frontier was exhausted, nothing better exists under the model; `feasible`:
the budget ended first; `infeasible`: proved impossible, `explanations` say why (naming the
task, mission or constraint); `unknown`: the budget ended before any feasible plan was found
and nothing was proved. `trace` is the completion order the missions' monitor will see.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from ltlswarm.planners.allocation.timing import ScheduledTask


@dataclass(frozen=True)
class Explanation:
    """Why (part of) an instance cannot be allocated."""

    kind: str
    """no_capable_group | bad_formula | unsatisfiable_mission | contradictory_missions |
    missing_propositions | no_order | unknown_task | unknown_group."""
    subject: str
    """The task, mission(s) or constraint concerned (ids, comma-separated)."""
    message: str


@dataclass(frozen=True)
class GroupPlan:
    """One group's local plan Gamma_m with its schedule."""

    group_id: str
    tasks: tuple[ScheduledTask, ...]
    end: float
    cost: float


@dataclass(frozen=True)
class MissionVerdict:
    """How a mission stands at the end of the plan."""

    mission_id: str
    satisfied: bool
    distance: float


@dataclass
class SearchStats:
    """Counters of one solve() call (times in seconds since that call started)."""

    expansions: int = 0
    nodes: int = 0
    dominated: int = 0
    bounded: int = 0
    dives: int = 0
    improvements: int = 0
    first_feasible_s: float | None = None
    best_found_s: float | None = None
    elapsed_s: float = 0.0
    open_nodes: int = 0
    exhausted: bool = False


@dataclass(frozen=True)
class AllocationResult:
    """The answer of the allocator (see the module docstring for the JSON form)."""

    status: str
    makespan: float | None
    objective: float | None
    groups: tuple[GroupPlan, ...] = ()
    trace: tuple[str, ...] = ()
    missions: tuple[MissionVerdict, ...] = ()
    explanations: tuple[Explanation, ...] = ()
    stats: SearchStats = field(default_factory=SearchStats)

    @property
    def feasible(self) -> bool:
        """A plan satisfying every mission is attached."""
        return self.status in {"optimal", "feasible"}

    def plan_of(self, group_id: str) -> GroupPlan:
        """The local plan of one group (KeyError if unknown)."""
        for plan in self.groups:
            if plan.group_id == group_id:
                return plan
        raise KeyError(group_id)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready data."""
        return {
            "status": self.status,
            "makespan": self.makespan,
            "objective": self.objective,
            "groups": [
                {"id": plan.group_id, "end": plan.end, "cost": plan.cost,
                 "tasks": [{"id": t.task_id, "start": t.start, "end": t.end, "travel": t.travel}
                           for t in plan.tasks]}
                for plan in self.groups
            ],
            "trace": list(self.trace),
            "missions": [{"id": v.mission_id, "satisfied": v.satisfied,
                          "distance": None if v.distance == float("inf") else v.distance}
                         for v in self.missions],
            "explanations": [asdict(e) for e in self.explanations],
            "stats": asdict(self.stats),
        }
