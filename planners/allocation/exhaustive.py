"""Exhaustive oracle for small instances: every completion order x every assignment.

Written independently of the search (no tree, no dominance, no completion oracle, no
`timing` module): it enumerates every permutation of the tasks as the completion order,
checks the letter sequence with the LTL engine's `Monitor` (one per mission, fed the raw
letter {proposition}), and for every accepted order evaluates ALL assignments of tasks to
capable groups at once with a vectorised (numpy) earliest-start pass of the same
scheduling model (see `timing` for the constraints). Returns the least makespan (eq. S2)
and, among the plans that reach it, the least objective chi = makespan + eta1 * sum of
group costs - the same lexicographic order the search uses.

Cost grows as n! * prod_t |capable(t)|; meant for n <= 8 tasks and a handful of groups.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.missions import NO_SYNC, SyncConstraints

TIE = 1e-9
"""Makespans closer than this are equal (as in the search)."""

CHUNK = 1 << 17
"""(order, assignment) pairs evaluated per numpy batch."""


@dataclass(frozen=True)
class OracleAnswer:
    """The optimum over every order and assignment (None fields: infeasible): the least
    makespan, and the least chi among the plans with that makespan."""

    makespan: float | None
    objective: float | None
    order: tuple[str, ...] = ()
    assignment: tuple[str, ...] = ()
    """Group id per task of `order`, for the least-objective plan."""
    accepted_orders: int = 0


def _default_monitors(formulas: Sequence[str]) -> Callable[[Sequence[str]], bool]:
    from ltlswarm.planners.ltl import MissionAutomata, Monitor

    missions = [MissionAutomata.from_formula(f) for f in formulas]

    def accepts(letters: Sequence[str]) -> bool:
        for mission in missions:
            monitor = Monitor(mission)
            status = monitor.status()
            for proposition in letters:
                status = monitor.record(proposition)
                if status.status == "violated":
                    return False
            if status.status != "satisfied":
                return False
        return True

    return accepts


def exhaustive_optimum(
    instance: Instance,
    sync: SyncConstraints = NO_SYNC,
    accepts: Callable[[Sequence[str]], bool] | None = None,
) -> OracleAnswer:
    """The optimal makespan and objective by brute force (see the module docstring)."""
    tasks, groups = instance.tasks, instance.groups
    n = len(tasks)
    check = accepts or _default_monitors([m.formula for m in instance.missions])
    capable = [[g for g, group in enumerate(groups) if t.skills <= group.skills] for t in tasks]
    if any(not c for c in capable):
        return OracleAnswer(None, None)
    assignments = np.array(list(itertools.product(*capable)), dtype=np.int64).reshape(-1, n)
    verdicts: dict[tuple[str, ...], bool] = {}
    orders = []
    for order in itertools.permutations(range(n)):
        letters = tuple(tasks[t].proposition for t in order)
        if letters not in verdicts:
            verdicts[letters] = check(letters)
        if verdicts[letters]:
            orders.append(order)
    if not orders:
        return OracleAnswer(None, None)
    props = sorted(sync.propositions)
    slot = {p: i for i, p in enumerate(props)}
    task_slot = np.array([slot.get(t.proposition, -1) for t in tasks])
    after_start = np.zeros((n, max(1, len(props))), dtype=bool)
    after_end = np.zeros_like(after_start)
    for t, task in enumerate(tasks):
        for q in props:
            if q != task.proposition:
                after_start[t, slot[q]] = (q, task.proposition) in sync.precedence
                after_end[t, slot[q]] = (q, task.proposition) in sync.exclusion
    site = np.array([t.site for t in tasks], dtype=float).reshape(n, 2)
    duration = np.array([t.duration for t in tasks], dtype=float)
    speed = np.array([g.speed for g in groups], dtype=float)
    # wait[t, g]: the latest time group g's robots with one of task t's skills are free
    wait = np.array([[max([at for skill, at in g.skill_ready if skill in t.skills], default=0.0)
                      for g in groups] for t in tasks], dtype=float).reshape(n, len(groups))
    eta1 = instance.options.eta1
    best_makespan, best_objective, best_plan = math.inf, math.inf, ((), ())
    order_array = np.array(orders, dtype=np.int64).reshape(-1, n)
    per_chunk = max(1, CHUNK // len(assignments))
    for first in range(0, len(order_array), per_chunk):
        chunk = order_array[first : first + per_chunk]
        result = _evaluate(chunk, assignments, groups, site, duration, speed, wait, task_slot,
                           after_start, after_end, len(props))
        makespan, cost = result
        low = float(makespan.min())
        objective = np.where(makespan <= low + TIE, makespan + eta1 * cost, math.inf)
        flat = int(np.argmin(objective))
        chunk_objective = float(objective.flat[flat])
        if low < best_makespan - TIE or (low <= best_makespan + TIE
                                         and chunk_objective < best_objective):
            best_makespan = min(best_makespan, low)
            best_objective = chunk_objective
            o, a = divmod(flat, len(assignments))
            order = chunk[o]
            best_plan = (tuple(tasks[t].id for t in order),
                         tuple(groups[assignments[a, t]].id for t in order))
    return OracleAnswer(best_makespan, best_objective, best_plan[0], best_plan[1], len(orders))


def _evaluate(orders, assignments, groups, site, duration, speed, wait, task_slot,
              after_start, after_end, n_props):
    """Makespan and summed cost for every (order, assignment) pair: shape (O, A)."""
    n_orders, n_tasks = orders.shape
    n_assign, n_groups = len(assignments), len(groups)
    shape = (n_orders, n_assign)
    ready = np.broadcast_to(np.array([g.available_at for g in groups], dtype=float),
                            (*shape, n_groups)).copy()
    where_x = np.broadcast_to(np.array([g.position[0] for g in groups], dtype=float),
                              (*shape, n_groups)).copy()
    where_y = np.broadcast_to(np.array([g.position[1] for g in groups], dtype=float),
                              (*shape, n_groups)).copy()
    sync_start = np.zeros((*shape, max(1, n_props)))
    sync_end = np.zeros_like(sync_start)
    last_end = np.zeros(shape)
    cost = np.zeros(shape)
    rows = np.arange(n_orders)[:, None]
    cols = np.arange(n_assign)[None, :]
    for step in range(n_tasks):
        task = orders[:, step]                              # (O,)
        group = assignments[:, task].T                      # (O, A)
        gx, gy = where_x[rows, cols, group], where_y[rows, cols, group]
        tx, ty = site[task, 0][:, None], site[task, 1][:, None]
        travel = np.hypot(gx - tx, gy - ty) / speed[group]
        d = duration[task][:, None]
        start = np.maximum(ready[rows, cols, group] + travel, last_end - d)
        start = np.maximum(start, np.maximum(wait[task[:, None], group], 0.0))
        if n_props:
            bound_s = np.where(after_start[task][:, None, :], sync_start, 0.0).max(axis=2)
            bound_e = np.where(after_end[task][:, None, :], sync_end, 0.0).max(axis=2)
            start = np.maximum(start, np.maximum(bound_s, bound_e))
        end = start + d
        ready[rows, cols, group] = end
        where_x[rows, cols, group] = tx
        where_y[rows, cols, group] = ty
        cost += travel + d
        last_end = end
        own = task_slot[task]
        for o in np.nonzero(own >= 0)[0]:
            sync_start[o, :, own[o]] = np.maximum(sync_start[o, :, own[o]], start[o])
            sync_end[o, :, own[o]] = np.maximum(sync_end[o, :, own[o]], end[o])
    return ready.max(axis=2), cost
