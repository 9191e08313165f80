"""Independent check of a returned plan: allocation, schedule, and every mission's monitor.

`plan_problems(instance, result)` returns human-readable problems (empty: the plan is
valid). It re-derives everything from the instance and the result's JSON-level content,
not from the search's internals: every task allocated exactly once to a group with its
skills; each group's tasks sequential with travel time between sites; completions in the
order of `result.trace`; the reported makespan is the latest end; with `sync` (the
R-poset constraints the plan was scheduled under) every later task of a preceded
proposition starts no earlier, and every later task of an exclusive one starts after the
end; and the letters of the trace, fed to a fresh `ltlswarm.planners.ltl.Monitor` per mission, end
`satisfied`.
"""

from __future__ import annotations

import itertools

from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.missions import NO_SYNC, SyncConstraints
from ltlswarm.planners.allocation.result import AllocationResult

TOLERANCE = 1e-6


def plan_problems(instance: Instance, result: AllocationResult,
                  sync: SyncConstraints = NO_SYNC) -> list[str]:
    """Everything wrong with a feasible result's plan (empty list: valid)."""
    from ltlswarm.planners.ltl import MissionAutomata, Monitor

    problems: list[str] = []
    tasks = {t.id: t for t in instance.tasks}
    groups = {g.id: g for g in instance.groups}
    seen: dict[str, str] = {}
    starts: dict[str, float] = {}
    ends: dict[str, float] = {}
    for plan in result.groups:
        group = groups.get(plan.group_id)
        if group is None:
            problems.append(f"unknown group {plan.group_id!r}")
            continue
        where, ready = group.position, group.available_at
        for item in plan.tasks:
            task = tasks.get(item.task_id)
            if task is None:
                problems.append(f"unknown task {item.task_id!r}")
                continue
            if item.task_id in seen:
                problems.append(f"task {item.task_id!r} allocated twice")
            seen[item.task_id] = plan.group_id
            if not task.skills <= group.skills:
                problems.append(f"group {group.id!r} lacks skills for {task.id!r}")
            earliest = max(ready + group.travel_time(where, task.site), group.ready_for(task))
            if item.start < earliest - TOLERANCE:
                problems.append(f"{task.id!r} starts at {item.start:.3f} before {earliest:.3f}")
            if abs(item.end - item.start - task.duration) > TOLERANCE:
                problems.append(f"{task.id!r} does not last its duration")
            where, ready = task.site, item.end
            starts[task.id], ends[task.id] = item.start, item.end
    missing = set(tasks) - set(seen)
    if missing:
        problems.append(f"tasks not allocated: {sorted(missing)}")
    if sorted(result.trace) != sorted(tasks):
        problems.append("trace is not a permutation of the tasks")
    trace_ends = [ends.get(t, 0.0) for t in result.trace]
    if any(b < a - TOLERANCE for a, b in itertools.pairwise(trace_ends)):
        problems.append("completion times do not follow the trace order")
    makespan = max(ends.values(), default=0.0)
    if result.makespan is not None and abs(result.makespan - makespan) > TOLERANCE:
        problems.append(f"reported makespan {result.makespan} != latest end {makespan}")
    problems += _sync_problems(instance, result.trace, starts, ends, sync)
    for mission in instance.missions:
        monitor = Monitor(MissionAutomata.from_formula(mission.formula))
        status = monitor.status()
        for task_id in result.trace:
            if task_id in tasks:
                status = monitor.record(tasks[task_id].proposition)
        if status.status != "satisfied":
            problems.append(f"mission {mission.id!r} is {status.status} after the trace")
    return problems


def _sync_problems(instance: Instance, trace: tuple[str, ...], starts: dict[str, float],
                   ends: dict[str, float], sync: SyncConstraints) -> list[str]:
    """R-poset synchronisation, pair by pair along the trace (see `SyncConstraints`)."""
    proposition = {t.id: t.proposition for t in instance.tasks}
    placed = [t for t in trace if t in starts]
    problems = []
    for i, earlier in enumerate(placed):
        for later in placed[i + 1:]:
            a, b = proposition[earlier], proposition[later]
            if (a, b) in sync.precedence and starts[later] < starts[earlier] - TOLERANCE:
                problems.append(f"{later!r} starts before {earlier!r} ({a} precedes {b})")
            exclusive = (a, b) in sync.exclusion or (b, a) in sync.exclusion
            if exclusive and starts[later] < ends[earlier] - TOLERANCE:
                problems.append(f"{later!r} starts before {earlier!r} ends ({a}, {b} exclusive)")
    return problems
