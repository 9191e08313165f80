"""Baseline: give each task to the capable group with the fewest tasks (DEXTER-LLM-Plus).

The authors' public code assigns every task to the capable group that has the fewest tasks
so far (ties: the first group listed) and ignores the missions. To make its plans
comparable (and valid), the baseline takes the tasks in a completion order that satisfies
every mission (a witness of `CompletionOracle`, instances of a proposition in instance
order), assigns them by that rule, and schedules the trace with the same model as the
search (`timing`). Same missions, same scheduling model: only the allocation differs.
"""

from __future__ import annotations

from dataclasses import dataclass

from ltlswarm.planners.allocation.feasibility import CompletionOracle
from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.missions import (
    NO_SYNC,
    MissionBank,
    MissionFactory,
    SyncConstraints,
    compile_missions,
)
from ltlswarm.planners.allocation.timing import (
    ScheduledTask,
    SyncIndex,
    append_step,
    earliest_schedule,
    earliest_start,
    initial_timing,
)


@dataclass(frozen=True)
class GreedyPlan:
    """The baseline's plan (makespan None: no mission-satisfying order, or no capable group)."""

    makespan: float | None
    objective: float | None
    tasks: tuple[ScheduledTask, ...] = ()


def greedy_allocation(
    instance: Instance,
    sync: SyncConstraints = NO_SYNC,
    factory: MissionFactory | None = None,
    ordering: str = "earliest",
) -> GreedyPlan:
    """Fewest-tasks-first allocation along a mission-satisfying completion order.

    `ordering="witness"` completes the tasks exactly in the witness order; "earliest"
    keeps the allocation and each group's task order but lets the group whose next task
    completes first go next whenever the missions allow it (list scheduling).
    """
    tasks, groups = instance.tasks, instance.groups
    bank = MissionBank(compile_missions(((m.id, m.formula) for m in instance.missions), factory))
    propositions = sorted({t.proposition for t in tasks})
    oracle = CompletionOracle(bank, propositions)
    counts = tuple(sum(1 for t in tasks if t.proposition == p) for p in propositions)
    order = oracle.witness(bank.initial(), counts)
    if order is None:
        return GreedyPlan(None, None)
    pending = {p: [i for i, t in enumerate(tasks) if t.proposition == p] for p in propositions}
    load = [0] * len(groups)
    steps = []
    for proposition in order:
        t = pending[proposition].pop(0)
        capable = [g for g, group in enumerate(groups) if group.can_do(tasks[t])]
        if not capable:
            return GreedyPlan(None, None)
        g = min(capable, key=lambda index: load[index])
        load[g] += 1
        steps.append((t, g))
    if ordering == "earliest":
        steps = _earliest_interleaving(instance, bank, oracle, steps, sync) or steps
    scheduled, state = earliest_schedule(tasks, groups, steps, sync)
    objective = state.makespan + instance.options.eta1 * sum(state.cost)
    return GreedyPlan(state.makespan, objective, tuple(scheduled))


def _earliest_interleaving(
    instance: Instance,
    bank: MissionBank,
    oracle: CompletionOracle,
    steps: list[tuple[int, int]],
    sync: SyncConstraints,
) -> list[tuple[int, int]] | None:
    """Re-interleave the groups' queues by earliest completion; None if it dead-ends."""
    tasks, groups = instance.tasks, instance.groups
    index = SyncIndex(sync)
    queues: list[list[int]] = [[t for t, g in steps if g == m] for m in range(len(groups))]
    slot = {p: i for i, p in enumerate(oracle.propositions)}
    counts = [0] * len(slot)
    for task in tasks:
        counts[slot[task.proposition]] += 1
    states, timing = bank.initial(), initial_timing(groups, index)
    order: list[tuple[int, int]] = []
    while any(queues):
        best: tuple[float, int] | None = None
        for m, queue in enumerate(queues):
            if not queue:
                continue
            task = tasks[queue[0]]
            following = bank.step(states, task.proposition)
            left = list(counts)
            left[slot[task.proposition]] -= 1
            if not oracle.can_finish(following, tuple(left)):
                continue
            start, _ = earliest_start(timing, task, m, groups[m], index)
            if best is None or (start + task.duration, m) < best:
                best = (start + task.duration, m)
        if best is None:
            return None
        m = best[1]
        t = queues[m].pop(0)
        states = bank.step(states, tasks[t].proposition)
        counts[slot[tasks[t].proposition]] -= 1
        timing, _, _, _ = append_step(timing, tasks[t], m, groups[m], index)
        order.append((t, m))
    return order
