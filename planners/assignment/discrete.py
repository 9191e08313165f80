"""The screened instance on the solvers' integer time grid (ticks relative to `time`).

Durations, travel times, releases and robot availability are rounded UP to whole ticks
(`TICKS_PER_SECOND` per second), so a schedule that is feasible on the grid is feasible in
continuous time. Travel times rounded up keep the triangle inequality
(ceil(a) + ceil(b) >= ceil(a + b) >= ceil(c) when c <= a + b), so constraining only
consecutive subtasks of a robot is enough. Also home of the shared helpers that turn a
solver's assignment into the earliest (left-shifted) schedule and into a `Result`.

The objective's third level, after the dispatched value and the makespan, is the
priority-weighted sum of the dispatched subtasks' end ticks (`end_weight`, `plan_cost`):
among plans of least makespan, the one that finishes important work first. Without it the
robots off the critical chain get an arbitrary order (a rescue that unblocks other tasks
could wait behind a repair that nothing waits for).
"""

from __future__ import annotations

from dataclasses import dataclass

from ltlswarm.planners.assignment.instance import (
    BUDGET_SCALE,
    Instance,
    Result,
    ScheduledSubtask,
    Subtask,
    Unassigned,
    budget_units,
    from_ticks,
    risk_units,
    to_ticks,
    travel_seconds,
)
from ltlswarm.planners.assignment.screening import Screened, screen

MAX_END_WEIGHT = 100
"""Largest weight of a subtask's end in the third objective level (keeps the combined
CP-SAT objective far from the 64-bit limit whatever the priorities)."""


def end_weight(priority: float) -> int:
    """Weight of a subtask's end tick in the third objective level: its priority rounded
    to an integer, clamped to 1..MAX_END_WEIGHT (the default priority 1 weighs 1)."""
    return min(MAX_END_WEIGHT, max(1, round(priority)))


@dataclass(frozen=True)
class Discretised:
    """Integer data of the candidates; index i is `subtasks[i]` (a topological order)."""

    instance: Instance
    screened: Screened
    subtasks: tuple[Subtask, ...]
    robots: tuple[str, ...]
    duration: tuple[int, ...]
    release: tuple[int, ...]
    risk: tuple[int, ...]
    budget: int
    predecessors: tuple[tuple[int, ...], ...]
    capable: tuple[tuple[int, ...], ...]  # subtask index -> robot indices
    available: tuple[int, ...]  # robot index -> first free tick
    travel_from_start: tuple[dict[int, int], ...]  # robot -> {subtask: ticks}
    travel: tuple[dict[tuple[int, int], int], ...]  # robot -> {(i, j): ticks}
    horizon: int
    positions: dict[str, int]
    end_weights: tuple[int, ...]  # subtask index -> `end_weight(priority)`

    def index(self, subtask_id: str) -> int:
        return self.positions[subtask_id]


def discretise(instance: Instance, screened: Screened | None = None) -> Discretised:
    """Screen the instance (unless given) and put the candidates on the tick grid."""
    screened = screened or screen(instance)
    subtasks = screened.candidates
    position = {s.id: i for i, s in enumerate(subtasks)}
    robots = instance.robots
    robot_index = {r.id: k for k, r in enumerate(robots)}
    capable = tuple(
        tuple(robot_index[r] for r in screened.capable[s.id]) for s in subtasks
    )
    by_robot: list[list[int]] = [[] for _ in robots]
    for i, robot_list in enumerate(capable):
        for k in robot_list:
            by_robot[k].append(i)
    start_travel: list[dict[int, int]] = []
    pair_travel: list[dict[tuple[int, int], int]] = []
    for k, robot in enumerate(robots):
        start_travel.append(
            {i: to_ticks(travel_seconds(robot, robot.position, subtasks[i].location))
             for i in by_robot[k]}
        )
        pair_travel.append(
            {(i, j): to_ticks(travel_seconds(robot, subtasks[i].location, subtasks[j].location))
             for i in by_robot[k] for j in by_robot[k] if i != j}
        )
    duration = tuple(to_ticks(s.duration) for s in subtasks)
    release = tuple(to_ticks(s.release - instance.time) for s in subtasks)
    available = tuple(to_ticks(r.available - instance.time) for r in robots)
    # Any predecessor-closed set of candidates fits sequentially before this horizon.
    trip_into = [0] * len(subtasks)
    for k in range(len(robots)):
        for i, ticks in start_travel[k].items():
            trip_into[i] = max(trip_into[i], ticks)
        for (_, j), ticks in pair_travel[k].items():
            trip_into[j] = max(trip_into[j], ticks)
    horizon = max([*release, *available, 0]) + sum(duration) + sum(trip_into) + 1
    return Discretised(
        instance=instance,
        screened=screened,
        subtasks=subtasks,
        robots=tuple(r.id for r in robots),
        duration=duration,
        release=release,
        risk=tuple(risk_units(s.success) for s in subtasks),
        budget=budget_units(instance.uncertainty_budget),
        predecessors=tuple(tuple(position[a] for a in s.after) for s in subtasks),
        capable=capable,
        available=available,
        travel_from_start=tuple(start_travel),
        travel=tuple(pair_travel),
        horizon=horizon,
        positions=position,
        end_weights=tuple(end_weight(s.priority) for s in subtasks),
    )


def plan_cost(data: Discretised, assignment: dict[int, tuple[int, ...]],
              start: dict[int, int]) -> tuple[int, int]:
    """(makespan, priority-weighted sum of ends) of a plan, in ticks: the second and third
    objective levels, compared lexicographically."""
    ends = {i: start[i] + data.duration[i] for i in assignment}
    return (max(ends.values(), default=0),
            sum(data.end_weights[i] * end for i, end in ends.items()))


def earliest_starts(data: Discretised, assignment: dict[int, tuple[int, ...]],
                    order_key: dict[int, int]) -> dict[int, int]:
    """Left-shift: the earliest tick each assigned subtask can start, given which robots do
    it and the order in which every robot does its subtasks (`order_key`, e.g. a solver's
    start ticks). Subtasks are placed in that order, each at the latest of its release, its
    predecessors' ends and every robot's arrival (synchronised start, eq. 9). Requires the
    order to respect `after`, which any feasible schedule's start order does."""
    start: dict[int, int] = {}
    robot_free: dict[int, tuple[int, int | None]] = {}  # robot -> (free tick, last subtask)
    for i in sorted(assignment, key=lambda i: (order_key[i], i)):
        earliest = data.release[i]
        for p in data.predecessors[i]:
            earliest = max(earliest, start[p] + data.duration[p])
        for k in assignment[i]:
            free, last = robot_free.get(k, (data.available[k], None))
            trip = data.travel_from_start[k][i] if last is None else data.travel[k][(last, i)]
            earliest = max(earliest, free + trip)
        start[i] = earliest
        for k in assignment[i]:
            robot_free[k] = (earliest + data.duration[i], i)
    return start


def build_result(data: Discretised, assignment: dict[int, tuple[int, ...]],
                 start: dict[int, int], *, status: str, proven: bool, seconds: float,
                 solver: str) -> Result:
    """Turn grid assignment and starts into a `Result` in seconds, with reasons."""
    now = data.instance.time
    schedule = []
    for i in sorted(assignment, key=lambda i: (start[i], data.subtasks[i].id)):
        s = data.subtasks[i]
        begin = now + from_ticks(start[i])
        schedule.append(ScheduledSubtask(
            s.id, tuple(sorted(data.robots[k] for k in assignment[i])), begin, begin + s.duration
        ))
    makespan = max((entry.end for entry in schedule), default=now)
    reasons = dict(data.screened.unassigned)
    reasons.update(_solver_reasons(data, set(assignment)))
    unassigned = tuple(
        Unassigned(s.id, reasons[s.id]) for s in data.instance.subtasks if s.id in reasons
    )
    return Result(status, makespan, tuple(schedule), unassigned, seconds, proven, solver)


def _solver_reasons(data: Discretised, dispatched: set[int]) -> dict[str, str]:
    """Why a candidate was left out by the first (dispatch) level of the objective."""
    used = sum(data.risk[i] for i in dispatched)
    chosen: dict[str, str] = {}
    for unit in data.screened.units:
        for scheme, members in unit.options:
            if scheme and any(data.index(m) in dispatched for m in members):
                chosen[unit.name] = scheme
    reasons: dict[str, str] = {}
    for unit in data.screened.units:
        for scheme, members in unit.options:
            left_out = [m for m in members if data.index(m) not in dispatched]
            if not left_out:
                continue
            outside = [data.subtasks[p].id for m in members
                       for p in data.predecessors[data.index(m)]
                       if p not in dispatched and data.subtasks[p].id not in members]
            if unit.name in chosen:
                text = (f"task '{unit.name[5:]}' is dispatched with scheme "
                        f"'{chosen[unit.name]}' instead of '{scheme}'")
            elif outside:
                text = f"depends on {outside[0]}, which is not dispatched in this plan"
            else:
                need = sum(data.risk[data.index(m)] for m in members)
                text = (f"uncertainty budget: dispatching it needs failure probability "
                        f"{need / BUDGET_SCALE:.4g} more, and {used / BUDGET_SCALE:.4g} of "
                        f"{data.instance.uncertainty_budget:.4g} is used by higher-value work")
            for m in left_out:
                reasons[m] = text
    return reasons
