"""A strong start plan for CP-SAT: multi-start list scheduling, then local search.

CP-SAT proves optimality; this module hands it a good plan quickly (hint and horizon
bound), and that plan is the answer when the bound is too short for CP-SAT.

1. Construction (serial schedule generation): among the subtasks whose predecessors are
   placed, take the one minimising `earliest start - alpha * tail` (tail: the longest
   duration path from it to the end); its crew comes from the capable robots that can be
   there by that start (synchronised start of eq. 9: the k-th arrival), by earliest
   arrival, best fit (the latest arrival that does not delay it) or least scarce skills.
   Sets of the same value with another scheme of one task (closed, within the budget)
   are constructed too.
2. Local search with fixed crews and one global start order, decoded by left-shifting;
   objective: makespan, then priority-weighted summed ends (`discrete.plan_cost`). Descent on
   the critical chain (replace the robot that bound a critical subtask, re-place the
   subtask, swap route heads or tails of two robots), a full descent (any crew
   replacement, any order move), then random perturbations until the budget is spent.

Deterministic for a seed and an evaluation budget; a wall-clock cap bounds it under load.
"""

from __future__ import annotations

import random
import time as wallclock
from collections.abc import Iterator
from dataclasses import dataclass

from ltlswarm.planners.assignment.discrete import Discretised
from ltlswarm.planners.assignment.greedy import alternatives

Plan = tuple[dict[int, tuple[int, ...]], dict[int, int]]  # assignment, start ticks


@dataclass(frozen=True)
class SearchLimits:
    """How much work the heuristic may do (evaluations of a plan, and a wall-clock cap)."""

    evaluations: int = 5000
    seconds: float = 0.06


class _Tables:
    """The instance as flat lists, for fast decoding (travel[k][a][b], from_start[k][i])."""

    def __init__(self, data: Discretised) -> None:
        n, robots = len(data.subtasks), len(data.robots)
        self.n, self.robots = n, robots
        self.duration, self.release = data.duration, data.release
        self.weight = data.end_weights
        self.available = data.available
        self.predecessors = data.predecessors
        successors: list[list[int]] = [[] for _ in range(n)]
        for j, before in enumerate(data.predecessors):
            for i in before:
                successors[i].append(j)
        self.successors = tuple(tuple(s) for s in successors)
        self.capable = data.capable
        self.from_start = [[0] * n for _ in range(robots)]
        self.travel = [[[0] * n for _ in range(n)] for _ in range(robots)]
        for k in range(robots):
            for i, ticks in data.travel_from_start[k].items():
                self.from_start[k][i] = ticks
            for (a, b), ticks in data.travel[k].items():
                self.travel[k][a][b] = ticks
        self.tail = [0] * n  # indices are a topological order: successors come later
        for i in reversed(range(n)):
            self.tail[i] = data.duration[i] + max((self.tail[j] for j in successors[i]),
                                                  default=0)
        # scarcity of a robot: the subtasks it could serve, each weighed by 1 / its crew pool
        self.scarcity = [0.0] * robots
        for robots_of in data.capable:
            for k in robots_of:
                self.scarcity[k] += 1.0 / len(robots_of)

    def critical(self, order: list[int], crew: dict[int, tuple[int, ...]]
                 ) -> list[tuple[int, int, int]]:
        """The chain that sets the makespan, last first: (subtask, robot whose arrival
        bound its start or -1, that robot's previous subtask or -1)."""
        free = list(self.available)
        last = [-1] * self.robots
        end: dict[int, int] = {}
        why: dict[int, tuple[int, int, int]] = {}  # subtask -> (pred, robot, previous)
        for i in order:
            t, reason = self.release[i], (-1, -1, -1)
            for p in self.predecessors[i]:
                if end[p] > t:
                    t, reason = end[p], (p, -1, -1)
            for k in crew[i]:
                previous = last[k]
                arrive = free[k] + (self.from_start[k][i] if previous < 0
                                    else self.travel[k][previous][i])
                if arrive > t:
                    t, reason = arrive, (previous, k, previous)
            end[i] = t + self.duration[i]
            for k in crew[i]:
                free[k], last[k] = end[i], i
            why[i] = reason
        chain: list[tuple[int, int, int]] = []
        if not end:
            return chain
        i = max(end, key=lambda j: end[j])
        while i >= 0 and len(chain) <= self.n:
            pred, robot, previous = why[i]
            chain.append((i, robot, previous))
            i = pred
        return chain

    def decode(self, order: list[int], crew: dict[int, tuple[int, ...]],
               limit: int | None = None) -> tuple[int, int, dict[int, int]]:
        """Left-shifted starts for a start order and fixed crews: (makespan, weighted sum of
        ends, starts). The order must list predecessors first. With `limit`, a plan is abandoned
        (partial starts, total 0) as soon as a subtask ends after it."""
        free = list(self.available)
        last = [-1] * self.robots
        end: dict[int, int] = {}
        start: dict[int, int] = {}
        makespan = total = 0
        duration, release, preds = self.duration, self.release, self.predecessors
        travel, from_start, weight = self.travel, self.from_start, self.weight
        for i in order:
            t = release[i]
            for p in preds[i]:
                if end[p] > t:
                    t = end[p]
            for k in crew[i]:
                previous = last[k]
                arrive = free[k] + (from_start[k][i] if previous < 0 else travel[k][previous][i])
                if arrive > t:
                    t = arrive
            finish = t + duration[i]
            start[i], end[i] = t, finish
            for k in crew[i]:
                free[k], last[k] = finish, i
            total += weight[i] * finish
            if finish > makespan:
                makespan = finish
                if limit is not None and finish > limit:
                    return makespan, 0, start
        return makespan, total, start


def _construct(tables: _Tables, chosen: set[int], counts: dict[int, int], alpha: float,
               rule: str) -> tuple[list[int], dict[int, tuple[int, ...]]]:
    """One serial schedule generation pass (see the module docstring)."""
    free = list(tables.available)
    last = [-1] * tables.robots
    end: dict[int, int] = {}
    order: list[int] = []
    crew: dict[int, tuple[int, ...]] = {}
    waiting = {i: sum(1 for p in tables.predecessors[i] if p in chosen) for i in chosen}
    ready = [i for i, w in waiting.items() if w == 0]
    while ready:
        best = None
        for i in ready:
            t0 = tables.release[i]
            for p in tables.predecessors[i]:
                t0 = max(t0, end[p])
            arrivals = []
            for k in tables.capable[i]:
                previous = last[k]
                trip = (tables.from_start[k][i] if previous < 0
                        else tables.travel[k][previous][i])
                arrivals.append((free[k] + trip, k))
            arrivals.sort()
            need = counts[i]
            t = max(t0, arrivals[need - 1][0])
            score = t - alpha * tables.tail[i]
            if best is None or (score, i) < (best[0], best[1]):
                best = (score, i, t, arrivals)
        assert best is not None
        _, i, t, arrivals = best
        need = counts[i]
        if rule == "early":
            team = [k for _, k in arrivals[:need]]
        else:
            fits = [(a, k) for a, k in arrivals if a <= t]
            if rule == "fit":
                fits.sort(key=lambda ak: (-ak[0], tables.scarcity[ak[1]]))
            else:  # "scarce"
                fits.sort(key=lambda ak: (tables.scarcity[ak[1]], -ak[0]))
            team = [k for _, k in fits[:need]]
        finish = t + tables.duration[i]
        end[i] = finish
        for k in team:
            free[k], last[k] = finish, i
        order.append(i)
        crew[i] = tuple(sorted(team))
        ready.remove(i)
        for j in tables.successors[i]:
            if j in waiting:
                waiting[j] -= 1
                if waiting[j] == 0:
                    ready.append(j)
    return order, crew


class _Search:
    def __init__(self, tables: _Tables, limits: SearchLimits, seed: int) -> None:
        self.tables, self.limits = tables, limits
        self.rng = random.Random(seed)
        self.evaluations = 0
        self.deadline = wallclock.monotonic() + limits.seconds

    def spent(self) -> bool:
        return self.evaluations >= self.limits.evaluations or wallclock.monotonic() > self.deadline

    def evaluate(self, order: list[int], crew: dict[int, tuple[int, ...]],
                 limit: int | None = None) -> tuple[int, int]:
        """(makespan, sum of ends); above `limit` only the makespan is meaningful."""
        self.evaluations += 1
        makespan, total, _ = self.tables.decode(order, crew, limit)
        return makespan, total

    def descend_critical(self, order: list[int], crew: dict[int, tuple[int, ...]],
                         value: tuple[int, int]) -> tuple[list[int], dict[int, tuple[int, ...]],
                                                          tuple[int, int]]:
        """Descent over moves that can shorten the critical chain: replace the robot whose
        arrival bound a critical subtask (also placing the subtask right after each of the
        new robot's subtasks), or put the subtask before the one that robot did first."""
        tables = self.tables
        improved = True
        while improved and not self.spent():
            improved = False
            for i, robot, previous in tables.critical(order, crew):
                if robot < 0:
                    continue
                for cand_order, cand_crew in self._critical_moves(order, crew, i, robot,
                                                                  previous):
                    candidate = self.evaluate(cand_order, cand_crew, value[0])
                    if candidate < value:
                        order, crew, value, improved = cand_order, cand_crew, candidate, True
                        break
                if improved or self.spent():
                    break
        return order, crew, value

    def _critical_moves(self, order: list[int], crew: dict[int, tuple[int, ...]], i: int,
                        robot: int, previous: int
                        ) -> Iterator[tuple[list[int], dict[int, tuple[int, ...]]]]:
        """The moves of `descend_critical` for subtask i bound by `robot`, lazily."""
        tables = self.tables
        if previous >= 0 and previous not in tables.predecessors[i]:
            moved = [j for j in order if j != i]
            place = moved.index(previous)
            low = max((moved.index(p) for p in tables.predecessors[i]), default=-1)
            if place > low:
                yield [*moved[:place], i, *moved[place:]], crew
        for other in tables.capable[i]:
            if other in crew[i]:
                continue
            changed = dict(crew)
            changed[i] = tuple(sorted(other if k == robot else k for k in crew[i]))
            yield order, changed
            yield from self._placements(order, changed, i, other)
        position = order.index(i)
        for other in range(tables.robots):
            if other != robot:
                for part in (order[:position + 1], order[position:]):
                    swapped = self._swap_routes(crew, part, robot, other)
                    if swapped is not None:
                        yield order, swapped

    def _swap_routes(self, crew: dict[int, tuple[int, ...]], part: list[int], a: int,
                     b: int) -> dict[int, tuple[int, ...]] | None:
        """Robots a and b exchange their subtasks within `part` of the order (a head or a
        tail of both routes), if each can do the other's; None if nothing changes."""
        capable = self.tables.capable
        changed = dict(crew)
        touched = False
        for j in part:
            team = crew[j]
            has_a, has_b = a in team, b in team
            if has_a == has_b:
                continue
            if (has_a and b not in capable[j]) or (has_b and a not in capable[j]):
                return None
            changed[j] = tuple(sorted(b if k == a else a if k == b else k for k in team))
            touched = True
        return changed if touched else None

    def _placements(self, order: list[int], crew: dict[int, tuple[int, ...]], i: int,
                    robot: int) -> list[tuple[list[int], dict[int, tuple[int, ...]]]]:
        """`order` with i moved right after each subtask of `robot` (precedence kept)."""
        tables = self.tables
        rest = [j for j in order if j != i]
        low = max((rest.index(p) for p in tables.predecessors[i]), default=-1) + 1
        high = min((rest.index(s) for s in tables.successors[i] if s in crew),
                   default=len(rest))
        found = []
        for place, j in enumerate(rest):
            if robot in crew[j] and low <= place + 1 <= high and place + 1 != order.index(i):
                found.append(([*rest[:place + 1], i, *rest[place + 1:]], crew))
        if low <= high and low != order.index(i):
            found.append(([*rest[:low], i, *rest[low:]], crew))
        return found

    def descend(self, order: list[int], crew: dict[int, tuple[int, ...]],
                value: tuple[int, int]) -> tuple[list[int], dict[int, tuple[int, ...]],
                                                 tuple[int, int]]:
        """First-improvement descent over crew replacements and order moves."""
        tables = self.tables
        improved = True
        while improved and not self.spent():
            improved = False
            subjects = list(order)
            self.rng.shuffle(subjects)
            for i in subjects:
                if self.spent():
                    break
                team = crew[i]
                for slot in range(len(team)):
                    for other in tables.capable[i]:
                        if other in team:
                            continue
                        changed = dict(crew)
                        changed[i] = tuple(sorted((*team[:slot], other, *team[slot + 1:])))
                        candidate = self.evaluate(order, changed, value[0])
                        if candidate < value:
                            crew, value, improved = changed, candidate, True
                            break
                    if improved:
                        break
                if improved:
                    continue
                position = order.index(i)
                low = max((order.index(p) for p in tables.predecessors[i] if p in crew),
                          default=-1) + 1
                high = min((order.index(s) for s in tables.successors[i] if s in crew),
                           default=len(order))
                rest = order[:position] + order[position + 1:]
                # in `rest` (i removed), i may go anywhere from `low` to `high - 1`
                for place in range(low, high):
                    if place == position:
                        continue
                    moved = [*rest[:place], i, *rest[place:]]
                    candidate = self.evaluate(moved, crew, value[0])
                    if candidate < value:
                        order, value, improved = moved, candidate, True
                        break
        return order, crew, value

    def perturb(self, order: list[int], crew: dict[int, tuple[int, ...]]
                ) -> tuple[list[int], dict[int, tuple[int, ...]]]:
        """A few random crew replacements and adjacent swaps (precedence kept)."""
        tables = self.tables
        order, crew = list(order), dict(crew)
        for _ in range(3):
            i = self.rng.choice(order)
            spare = [k for k in tables.capable[i] if k not in crew[i]]
            if spare and self.rng.random() < 0.5:
                team = list(crew[i])
                team[self.rng.randrange(len(team))] = self.rng.choice(spare)
                crew[i] = tuple(sorted(team))
            else:
                p = order.index(i)
                if p + 1 < len(order) and order[p + 1] not in tables.successors[i]:
                    order[p], order[p + 1] = order[p + 1], order[p]
        return order, crew


def improved_schedule(data: Discretised, dispatched: set[int], *,
                      seed: int = 0, limits: SearchLimits | None = None,
                      start_from: Plan | None = None) -> Plan:
    """A plan of the dispatched value of `dispatched` (maybe with other schemes); `start_from`
    (e.g. the list schedule following a previous plan) joins the starting points."""
    if not dispatched:
        return {}, {}
    tables = _Tables(data)
    search = _Search(tables, limits or SearchLimits(), seed)
    counts = {i: data.subtasks[i].robots for i in range(tables.n)}
    pool: list[tuple[tuple[int, int], list[int], dict[int, tuple[int, ...]]]] = []
    if start_from is not None and start_from[0]:
        assignment, start = start_from
        order = sorted(assignment, key=lambda i: (start[i], i))
        pool.append((search.evaluate(order, dict(assignment)), order, dict(assignment)))
    sets = alternatives(data, dispatched)
    for chosen in sets:
        for alpha in (0.0, 0.5, 1.0):
            for rule in ("early", "fit", "scarce"):
                if pool and search.spent():  # big instances: keep what was built in time
                    break
                order, crew = _construct(tables, chosen, counts, alpha, rule)
                pool.append((search.evaluate(order, crew), order, crew))
    pool.sort(key=lambda entry: entry[0])
    best_value, best_order, best_crew = pool[0]
    for value, order, crew in pool[:3]:
        if search.spent():
            break
        order, crew, value = search.descend_critical(order, crew, value)
        order, crew, value = search.descend(order, crew, value)
        if value < best_value:
            best_value, best_order, best_crew = value, order, crew
    while not search.spent():  # iterated local search from the best plan
        order, crew = search.perturb(best_order, best_crew)
        order, crew, value = search.descend_critical(order, crew, search.evaluate(order, crew))
        if value < best_value:
            best_value, best_order, best_crew = value, order, crew
    _, _, start = tables.decode(best_order, best_crew)
    return dict(best_crew), start
