"""The scheduling LP of stage II (OR-Tools GLOP) over task start and end times.

Given local plans (each group's task sequence) and the trace (the global completion
order the automata were advanced in), minimise the makespan subject to

    S_t >= 0,  E_t = S_t + d_t                                   (eq. S8)
    S_t' >= E_t + travel(t, t')    t' follows t in one group's plan (eq. S6, with navigation)
    S_t  >= available_at + travel(position, t)   for a group's first task
    S_t  >= ready_for(t)          the group's robots with a skill t needs are free (skill_ready)
    E_t' >= E_t                    t' follows t in the trace (letters arrive in order)
    S_t' >= S_t                    t precedes t' in the trace, R-poset precedence (a, b)
    S_t' >= E_t                    t precedes t' in the trace, R-poset exclusion {a, b}
    T    >= E_t                    (eq. S7)

with objective T + eps * sum S_t (eps small: among makespan-optimal schedules, every task
as early as possible). The search uses the equivalent forward pass of `timing` on its hot
path; this LP schedules the returned plan and is checked against that pass in the tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ortools.linear_solver import pywraplp

from ltlswarm.planners.allocation.instance import Group, Task
from ltlswarm.planners.allocation.missions import NO_SYNC, SyncConstraints
from ltlswarm.planners.allocation.timing import ScheduledTask


class ScheduleError(RuntimeError):
    """The LP did not solve to optimality (should not happen: it is always feasible)."""


@dataclass(frozen=True)
class LpSchedule:
    """The LP's answer: makespan and one ScheduledTask per trace step, in trace order."""

    makespan: float
    tasks: tuple[ScheduledTask, ...]


def solve_schedule_lp(
    tasks: Sequence[Task],
    groups: Sequence[Group],
    steps: Sequence[tuple[int, int]],
    sync: SyncConstraints = NO_SYNC,
) -> LpSchedule:
    """Schedule a trace of (task index, group index) steps optimally (GLOP)."""
    solver = pywraplp.Solver.CreateSolver("GLOP")
    if solver is None:  # pragma: no cover - GLOP ships with every OR-Tools wheel
        raise ScheduleError("OR-Tools GLOP is unavailable")
    infinity = solver.infinity()
    makespan = solver.NumVar(0.0, infinity, "makespan")
    starts = [solver.NumVar(0.0, infinity, f"start_{k}") for k in range(len(steps))]
    ends = [starts[k] + tasks[t].duration for k, (t, _) in enumerate(steps)]
    travels: list[float] = []
    last_in_group: dict[int, int] = {}
    for k, (task_index, group_index) in enumerate(steps):
        task, group = tasks[task_index], groups[group_index]
        previous = last_in_group.get(group_index)
        if previous is None:
            travel = group.travel_time(group.position, task.site)
            solver.Add(starts[k] >= group.available_at + travel)
        else:
            travel = group.travel_time(tasks[steps[previous][0]].site, task.site)
            solver.Add(starts[k] >= ends[previous] + travel)
        travels.append(travel)
        if (ready := group.ready_for(task)) > 0.0:
            solver.Add(starts[k] >= ready)
        last_in_group[group_index] = k
        if k > 0:
            solver.Add(ends[k] >= ends[k - 1])
        solver.Add(makespan >= ends[k])
    for k, (task_index, _) in enumerate(steps):
        later = tasks[task_index].proposition
        for j in range(k):
            earlier = tasks[steps[j][0]].proposition
            if earlier == later:
                continue
            if (earlier, later) in sync.precedence:
                solver.Add(starts[k] >= starts[j])
            if (earlier, later) in sync.exclusion:
                solver.Add(starts[k] >= ends[j])
    epsilon = 1e-6 / max(1, len(steps))
    solver.Minimize(makespan + epsilon * solver.Sum(starts))
    status = solver.Solve()
    if status != pywraplp.Solver.OPTIMAL:
        raise ScheduleError(f"scheduling LP ended with status {status}")
    scheduled = tuple(
        ScheduledTask(
            task_id=tasks[t].id,
            group_id=groups[g].id,
            start=starts[k].solution_value(),
            end=starts[k].solution_value() + tasks[t].duration,
            travel=travels[k],
        )
        for k, (t, g) in enumerate(steps)
    )
    return LpSchedule(max((s.end for s in scheduled), default=0.0), scheduled)
