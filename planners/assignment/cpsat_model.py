"""The assignment model in OR-Tools CP-SAT (ours; the paper's MILP is in milp_literal.py).

Per candidate subtask σ: a presence literal, one start variable S_σ (ticks after `time`),
and for every capable robot r a literal x_{r,σ} with an optional interval
[S_σ, S_σ + d_σ) — all robots of σ share S_σ, which is the synchronised start of eq. 9, and
sum_r x_{r,σ} = (robot count of table S3) · present_σ. Per robot, a circuit over a depot and
its candidate subtasks orders its work (the paper's y of S22/S24/S25); an arc i→j enforces
S_j >= S_i + d_i + travel_r(i, j), the depot arc 0→i enforces S_i >= available_r +
travel_r(start, i), and a skipped node (self-loop) is a subtask the robot does not do. A
no-overlap over the robot's optional intervals is added as a redundant propagator.
Precedence S21 and start >= time (S26) are plain bounds; the budget S23 is linear in the
presence literals. The objective is lexicographic (dispatch_level.py explains why): the
dispatched value is fixed to its optimum, then the makespan is minimised.
"""

from __future__ import annotations

import itertools
import time as wallclock

import structlog
from ortools.sat.python import cp_model

from planners.assignment.discrete import Discretised, build_result, discretise, earliest_starts
from planners.assignment.dispatch_level import add_dispatch_variables, best_dispatch
from planners.assignment.greedy import greedy_schedule
from planners.assignment.instance import Instance, Result

log = structlog.get_logger(__name__)


class _Model:
    """The CP-SAT variables of one solve, kept together for hints and read-out."""

    def __init__(self, data: Discretised, min_value: int) -> None:
        self.data = data
        model = self.model = cp_model.CpModel()
        horizon = data.horizon
        self.present, value = add_dispatch_variables(model, data)
        model.Add(value >= min_value)
        n = len(data.subtasks)
        self.start = [
            model.NewIntVar(data.release[i], horizon, f"start_{data.subtasks[i].id}")
            for i in range(n)
        ]
        self.makespan = model.NewIntVar(0, horizon, "makespan")
        for i in range(n):
            end = self.start[i] + data.duration[i]
            model.Add(self.makespan >= end).OnlyEnforceIf(self.present[i])
            model.Add(self.start[i] == data.release[i]).OnlyEnforceIf(self.present[i].Not())
            for p in data.predecessors[i]:
                model.Add(self.start[i] >= self.start[p] + data.duration[p]).OnlyEnforceIf(
                    self.present[i]
                )
        self.assigned: dict[tuple[int, int], cp_model.IntVar] = {}
        for i in range(n):
            literals = []
            for k in data.capable[i]:
                literal = model.NewBoolVar(f"x_{data.robots[k]}_{data.subtasks[i].id}")
                self.assigned[(k, i)] = literal
                literals.append(literal)
            model.Add(sum(literals) == data.subtasks[i].robots * self.present[i])
        self.arcs: dict[tuple[int, int, int], cp_model.IntVar] = {}
        for k in range(len(data.robots)):
            self._robot_sequence(k)
        model.Minimize(self.makespan)

    def _robot_sequence(self, k: int) -> None:
        data, model = self.data, self.model
        mine = [i for i in range(len(data.subtasks)) if (k, i) in self.assigned]
        if not mine:
            return
        idle = model.NewBoolVar(f"idle_{data.robots[k]}")
        arcs: list[tuple[int, int, cp_model.IntVar]] = [(0, 0, idle)]
        intervals = []
        for i in mine:
            x = self.assigned[(k, i)]
            model.AddImplication(x, idle.Not())
            arcs.append((i + 1, i + 1, x.Not()))
            first = self._arc(k, -1, i)
            model.Add(self.start[i] >= data.available[k] + data.travel_from_start[k][i]
                      ).OnlyEnforceIf(first)
            arcs.append((0, i + 1, first))
            arcs.append((i + 1, 0, self._arc(k, i, -1)))
            intervals.append(model.NewOptionalFixedSizeIntervalVar(
                self.start[i], data.duration[i], x, f"on_{data.robots[k]}_{i}"))
            for j in mine:
                if i != j:
                    arc = self._arc(k, i, j)
                    model.Add(self.start[j] >= self.start[i] + data.duration[i]
                              + data.travel[k][(i, j)]).OnlyEnforceIf(arc)
                    arcs.append((i + 1, j + 1, arc))
        model.AddCircuit(arcs)
        model.AddNoOverlap(intervals)

    def _arc(self, k: int, i: int, j: int) -> cp_model.IntVar:
        literal = self.model.NewBoolVar(f"arc_{k}_{i}_{j}")
        self.arcs[(k, i, j)] = literal
        return literal

    def hint(self, assignment: dict[int, tuple[int, ...]], start: dict[int, int]) -> None:
        """A complete hint from a feasible plan (arcs from each robot's start order)."""
        data, model = self.data, self.model
        for i in range(len(data.subtasks)):
            model.AddHint(self.present[i], i in assignment)
            model.AddHint(self.start[i], start.get(i, data.release[i]))
            for k in data.capable[i]:
                model.AddHint(self.assigned[(k, i)], i in assignment and k in assignment[i])
        sequences: dict[int, list[int]] = {}
        for i in sorted(assignment, key=lambda i: (start[i], i)):
            for k in assignment[i]:
                sequences.setdefault(k, []).append(i)
        used = set()
        for k, sequence in sequences.items():
            chain = [-1, *sequence, -1]
            used.update((k, a, b) for a, b in itertools.pairwise(chain))
        for key, literal in self.arcs.items():
            model.AddHint(literal, key in used)
        model.AddHint(self.makespan,
                      max((start[i] + data.duration[i] for i in assignment), default=0))


def _previous_plan(data: Discretised, previous: Result | None
                   ) -> tuple[dict[int, tuple[int, ...]], dict[int, float]]:
    """Robots and start order of a previous result, mapped onto this instance."""
    if previous is None:
        return {}, {}
    robot_index = {r: k for k, r in enumerate(data.robots)}
    preferred, key = {}, {}
    for entry in previous.schedule:
        if entry.subtask in data.positions:
            i = data.index(entry.subtask)
            preferred[i] = tuple(robot_index[r] for r in entry.robots if r in robot_index)
            key[i] = entry.start
    return preferred, key


def solve(instance: Instance, *, seconds: float = 10.0, workers: int = 2, seed: int = 0,
          previous: Result | None = None) -> Result:
    """Solve within `seconds` (wall clock, both levels); the best plan found is returned.

    `previous` (e.g. the last rolling-horizon plan) warm-starts the solver through hints."""
    began = wallclock.monotonic()
    data = discretise(instance)
    if not data.subtasks:
        status = "infeasible" if instance.subtasks else "optimal"
        return build_result(data, {}, {}, status=status, proven=True,
                            seconds=wallclock.monotonic() - began, solver="cp-sat")
    choice = best_dispatch(data, seconds=seconds / 2, workers=workers, seed=seed)
    preferred, key = _previous_plan(data, previous)
    dispatched = set(choice.dispatched)
    if previous is not None:  # keep the previous scheme choices when the budget allows
        earlier = {data.index(e.subtask) for e in previous.schedule if e.subtask in data.positions}
        dispatched = _closed_choice(data, earlier) or dispatched
    assignment, start = greedy_schedule(data, dispatched, preferred, key)
    built = _Model(data, choice.value)
    built.hint(assignment, start)
    solver = cp_model.CpSolver()
    remaining = seconds - (wallclock.monotonic() - began)
    solver.parameters.max_time_in_seconds = max(0.01, remaining)
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed
    status = solver.Solve(built.model)
    proven = status == cp_model.OPTIMAL and choice.proven
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        assignment = {
            i: tuple(k for k in data.capable[i] if solver.BooleanValue(built.assigned[(k, i)]))
            for i in range(len(data.subtasks)) if solver.BooleanValue(built.present[i])
        }
        order = {i: solver.Value(built.start[i]) for i in assignment}
        start = earliest_starts(data, assignment, order)
    else:
        log.warning("assignment.cpsat.no_solution", status=solver.StatusName(status),
                    seconds=seconds, fallback="greedy")
    label = "infeasible" if not assignment else ("optimal" if proven else "feasible")
    result = build_result(data, assignment, start, status=label, proven=proven,
                          seconds=wallclock.monotonic() - began, solver="cp-sat")
    log.debug("assignment.cpsat.solved", status=label, makespan=result.makespan,
              subtasks=len(data.subtasks), robots=len(data.robots),
              seconds=round(result.solve_seconds, 4))
    return result


def _closed_choice(data: Discretised, earlier: set[int]) -> set[int] | None:
    """The units' options touched by a previous plan, if that choice fits the budget."""
    chosen: set[int] = set()
    for unit in data.screened.units:
        options = [[data.index(m) for m in members] for _, members in unit.options]
        pick = next((o for o in options if any(i in earlier for i in o)), options[0])
        chosen.update(pick)
    closed = all(p in chosen for i in chosen for p in data.predecessors[i])
    if closed and sum(data.risk[i] for i in chosen) <= data.budget:
        return chosen
    return None

