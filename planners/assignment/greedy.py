"""Greedy list scheduling on the tick grid: the warm start and the fallback answer.

Among the subtasks whose predecessors are placed, take the one with the smallest key
(a previous plan's start, else topological position) and give it the robots that can be
there first (a previous plan's robots when they are still capable). Always feasible, never
optimal by construction; CP-SAT starts from it and the dispatcher falls back on it if the
time bound hits before CP-SAT finds anything. `alternatives` lists the dispatch sets of
the same value with another scheme of one task (the local search constructs them all).
"""

from __future__ import annotations

from ltlswarm.planners.assignment.discrete import Discretised


def greedy_schedule(
    data: Discretised,
    dispatched: set[int],
    preferred: dict[int, tuple[int, ...]] | None = None,
    key: dict[int, float] | None = None,
) -> tuple[dict[int, tuple[int, ...]], dict[int, int]]:
    """Assignment (subtask -> robot indices) and start ticks for the `dispatched` set."""
    preferred = preferred or {}
    key = key or {}
    free = {k: data.available[k] for k in range(len(data.robots))}
    last: dict[int, int | None] = dict.fromkeys(free)
    assignment: dict[int, tuple[int, ...]] = {}
    start: dict[int, int] = {}
    remaining = set(dispatched)
    while remaining:
        ready = [i for i in remaining if all(p in start for p in data.predecessors[i])]
        if not ready:  # a predecessor outside the set: callers pass closed sets only
            raise ValueError("greedy_schedule: the dispatched set is not closed under 'after'")
        i = min(ready, key=lambda i: (key.get(i, float("inf")), i))
        remaining.discard(i)

        def arrival(k: int, i: int = i) -> int:
            previous = last[k]
            trip = (data.travel_from_start[k][i] if previous is None
                    else data.travel[k][(previous, i)])
            return free[k] + trip

        wanted = data.subtasks[i].robots
        keep = [k for k in preferred.get(i, ()) if k in data.capable[i]]
        chosen = keep if len(keep) == wanted else sorted(data.capable[i], key=arrival)[:wanted]
        begin = max([data.release[i], *(arrival(k) for k in chosen)]
                    + [start[p] + data.duration[p] for p in data.predecessors[i]])
        assignment[i] = tuple(sorted(chosen))
        start[i] = begin
        for k in chosen:
            free[k] = begin + data.duration[i]
            last[k] = i
    return assignment, start


def earliest_first_schedule(data: Discretised, dispatched: set[int]
                            ) -> tuple[dict[int, tuple[int, ...]], dict[int, int]]:
    """Serial schedule generation, earliest-start-first: repeatedly place the ready subtask
    that can start soonest (ties: the longer one) on the robots that get there first."""
    free = {k: data.available[k] for k in range(len(data.robots))}
    last: dict[int, int | None] = dict.fromkeys(free)
    assignment: dict[int, tuple[int, ...]] = {}
    start: dict[int, int] = {}
    remaining = set(dispatched)

    def arrival(k: int, i: int) -> int:
        previous = last[k]
        trip = (data.travel_from_start[k][i] if previous is None
                else data.travel[k][(previous, i)])
        return free[k] + trip

    while remaining:
        best: tuple[int, int, int, list[int]] | None = None
        for i in remaining:
            if not all(p in start for p in data.predecessors[i]):
                continue
            by_arrival = sorted(data.capable[i], key=lambda k, i=i: arrival(k, i))  # type: ignore[misc]
            chosen = by_arrival[: data.subtasks[i].robots]
            begin = max([data.release[i], *(arrival(k, i) for k in chosen)]
                        + [start[p] + data.duration[p] for p in data.predecessors[i]])
            candidate = (begin, -data.duration[i], i, chosen)
            if best is None or candidate[:3] < best[:3]:
                best = candidate
        if best is None:
            raise ValueError("earliest_first_schedule: the set is not closed under 'after'")
        begin, _, i, chosen = best
        remaining.discard(i)
        assignment[i], start[i] = tuple(sorted(chosen)), begin
        for k in chosen:
            free[k], last[k] = begin + data.duration[i], i
    return assignment, start


def alternatives(data: Discretised, dispatched: set[int]) -> list[set[int]]:
    """`dispatched` and the sets of the same value that differ in one task's scheme
    (closed under `after` and within the budget)."""
    found = [set(dispatched)]
    for unit in data.screened.units:
        options = [{data.index(m) for m in members} for _, members in unit.options]
        current = next((o for o in options if o <= dispatched), None)
        if current is None or len(options) < 2:
            continue
        for option in options:
            if option is current:
                continue
            other = (dispatched - current) | option
            closed = all(p in other for i in other for p in data.predecessors[i])
            if closed and sum(data.risk[i] for i in other) <= data.budget:
                found.append(other)
    return found
