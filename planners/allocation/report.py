"""Turn the allocator's incumbent into an `AllocationResult` (LP-scheduled, explained).

What it reads from the search is the `Reportable` protocol below (`search.Allocator`
provides it), so this module does not depend on the search that calls it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import structlog

from ltlswarm.planners.allocation.frontier import Node
from ltlswarm.planners.allocation.instance import Group, Options, Task
from ltlswarm.planners.allocation.missions import MissionBank, SyncConstraints
from ltlswarm.planners.allocation.result import (
    AllocationResult,
    Explanation,
    GroupPlan,
    MissionVerdict,
    SearchStats,
)
from ltlswarm.planners.allocation.schedule_lp import solve_schedule_lp

log = structlog.get_logger(__name__)


class Reportable(Protocol):
    """The search state a result is built from."""

    @property
    def options(self) -> Options: ...
    @property
    def tasks(self) -> Sequence[Task]: ...
    @property
    def groups(self) -> Sequence[Group]: ...
    @property
    def sync(self) -> SyncConstraints: ...
    @property
    def bank(self) -> MissionBank: ...
    @property
    def root(self) -> Node: ...
    @property
    def incumbent(self) -> Node | None: ...
    @property
    def explanations(self) -> Sequence[Explanation]:
        """Why the instance is infeasible (empty when it may be feasible)."""
        ...


def _verdicts(allocator: Reportable, state: int) -> tuple[MissionVerdict, ...]:
    bank = allocator.bank
    distances = bank.distances(state)
    states = bank.states_of(state)
    return tuple(
        MissionVerdict(mission_id, automata.is_satisfied(state), distance)
        for mission_id, automata, state, distance in zip(
            bank.ids, bank.automata, states, distances, strict=True)
    )


def build(allocator: Reportable, stats: SearchStats) -> AllocationResult:
    """The result for the allocator's current state."""
    if allocator.explanations:
        return AllocationResult("infeasible", None, None,
                                missions=_verdicts(allocator, allocator.root.states),
                                explanations=tuple(allocator.explanations), stats=stats)
    incumbent = allocator.incumbent
    if incumbent is None:
        if not stats.exhausted:
            return AllocationResult("unknown", None, None, stats=stats,
                                    missions=_verdicts(allocator, allocator.root.states))
        explanation = Explanation(
            "no_order", ",".join(allocator.bank.ids),
            "the search exhausted every allocation and order without satisfying every "
            "mission")
        return AllocationResult("infeasible", None, None, explanations=(explanation,),
                                missions=_verdicts(allocator, allocator.root.states),
                                stats=stats)
    steps = incumbent.steps()
    schedule = solve_schedule_lp(allocator.tasks, allocator.groups, steps, allocator.sync)
    if abs(schedule.makespan - incumbent.timing.makespan) > 1e-6 * max(1.0, schedule.makespan):
        log.warning("allocation.lp_mismatch", lp=schedule.makespan,
                    forward=incumbent.timing.makespan)
    plans = []
    for g, group in enumerate(allocator.groups):
        own = tuple(s for s in schedule.tasks if s.group_id == group.id)
        plans.append(GroupPlan(group.id, own, own[-1].end if own else group.available_at,
                               incumbent.timing.cost[g]))
    objective = schedule.makespan + allocator.options.eta1 * sum(incumbent.timing.cost)
    return AllocationResult(
        status="optimal" if stats.exhausted else "feasible",
        makespan=schedule.makespan,
        objective=objective,
        groups=tuple(plans),
        trace=tuple(s.task_id for s in schedule.tasks),
        missions=_verdicts(allocator, incumbent.states),
        stats=stats,
    )
