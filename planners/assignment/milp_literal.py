"""The paper's MILP (S18-S27) written out literally, solved by SCIP through OR-Tools.

The reference formulation the benchmark compares CP-SAT against. Variables as in the paper:
x_{r,σ} (robot r does σ), y_{r,σ,σ'} (r does σ immediately before σ'), continuous start
times S_σ, big-M sequencing. Constraints S20-S26 appear one for one. Where the paper's text
leaves the model incomplete, the minimum is added and marked "added" below:
- robot counts of table S3 and the lexicographic dispatch level: sum_r x_{r,σ} = k_σ·p_σ
  with a presence binary p_σ (the paper's S19 is the case k_σ = 1, p_σ free);
- a start and an end dummy node per robot so S24 (one successor) can hold for the last
  subtask, and the in-degree twin of S24 (one predecessor), without which two subtasks of
  a robot could both precede a third and overlap in time;
- travel time in S22 and from the robot's position to its first subtask;
- `after` only among dispatched subtasks (p_σ' <= p_σ), and budget S23 on p_σ.
Durations and travel are on the same tick grid as CP-SAT (discrete.py), so both optima are
directly comparable. The objective is lexicographic as in CP-SAT: a first small MIP (only
the presence, choice, closure and budget rows) finds the best dispatched value, then S18 is
minimised with that value required, at a relative gap of 0. (Folding both levels into one
weighted objective puts magnitudes of 1e8 beside makespan differences of one tick, and the
default 1e-4 relative gap then ignores the makespan.)
"""

from __future__ import annotations

import time as wallclock
from typing import Any

import structlog
from ortools.linear_solver import pywraplp

from ltlswarm.planners.assignment.discrete import (
    Discretised,
    build_result,
    discretise,
    earliest_starts,
)
from ltlswarm.planners.assignment.dispatch_level import unit_weight
from ltlswarm.planners.assignment.instance import Instance, Result

log = structlog.get_logger(__name__)


class MilpUnavailable(RuntimeError):
    """The requested MIP solver is not linked into this OR-Tools build."""


def solve_literal(instance: Instance, *, seconds: float = 60.0, backend: str = "SCIP"
                  ) -> Result:
    """Solve the literal MILP within `seconds`; returns the best plan found."""
    began = wallclock.monotonic()
    data = discretise(instance)
    solver = pywraplp.Solver.CreateSolver(backend)
    if solver is None:
        raise MilpUnavailable(f"OR-Tools has no MIP backend {backend!r} here")
    n, robots = len(data.subtasks), range(len(data.robots))
    if n == 0:
        status = "infeasible" if instance.subtasks else "optimal"
        return build_result(data, {}, {}, status=status, proven=True,
                            seconds=wallclock.monotonic() - began, solver=f"milp-{backend}")
    big_m = float(data.horizon)
    start = [solver.NumVar(data.release[i], big_m, f"S_{i}") for i in range(n)]  # S26
    present = [solver.BoolVar(f"p_{i}") for i in range(n)]
    x = {(r, i): solver.BoolVar(f"x_{r}_{i}") for r in robots for i in range(n)}
    for r in robots:  # S20: no assignment outside the capability matrix
        for i in range(n):
            if r not in data.capable[i]:
                solver.Add(x[(r, i)] == 0)
    for i in range(n):  # S19 generalised to k robots (added)
        solver.Add(sum(x[(r, i)] for r in robots) == data.subtasks[i].robots * present[i])
    for j in range(n):  # S21 precedence, and `after` within the dispatched set (added)
        for i in data.predecessors[j]:
            solver.Add(start[j] >= start[i] + data.duration[i])
            solver.Add(present[j] <= present[i])
    solver.Add(sum(data.risk[i] * present[i] for i in range(n)) <= data.budget)  # S23
    for r in robots:
        _sequencing(solver, data, r, x, start, big_m)
    makespan = solver.NumVar(0.0, big_m, "C")
    for i in range(n):  # S18 as C >= end of every dispatched subtask
        solver.Add(makespan >= start[i] + data.duration[i] - big_m * (1 - present[i]))
    value = _dispatch_value(solver, data, present)
    best_value = _best_value(data, backend, seconds)
    solver.Add(value >= best_value - 0.5)
    solver.Minimize(makespan)
    solver.SetTimeLimit(max(1, int(1000 * (seconds - (wallclock.monotonic() - began)))))
    parameters = pywraplp.MPSolverParameters()
    parameters.SetDoubleParam(pywraplp.MPSolverParameters.RELATIVE_MIP_GAP, 0.0)
    status = solver.Solve(parameters)
    proven = status == pywraplp.Solver.OPTIMAL
    assignment: dict[int, tuple[int, ...]] = {}
    starts: dict[int, int] = {}
    if status in (pywraplp.Solver.OPTIMAL, pywraplp.Solver.FEASIBLE):
        assignment = {
            i: tuple(r for r in robots if x[(r, i)].solution_value() > 0.5)
            for i in range(n) if present[i].solution_value() > 0.5
        }
        order = {i: round(start[i].solution_value() * 1000) for i in assignment}
        starts = earliest_starts(data, assignment, order)
    label = "infeasible" if not assignment else ("optimal" if proven else "feasible")
    result = build_result(data, assignment, starts, status=label, proven=proven,
                          seconds=wallclock.monotonic() - began, solver=f"milp-{backend}")
    log.debug("assignment.milp.solved", status=label, makespan=result.makespan,
              seconds=round(result.solve_seconds, 3), variables=solver.NumVariables())
    return result


def _sequencing(solver: pywraplp.Solver, data: Discretised, r: int, x: dict, start: list,
                big_m: float) -> None:
    """S22, S24, S25 for robot r, with its start/end dummy nodes (added)."""
    mine = [i for i in range(len(data.subtasks)) if r in data.capable[i]]
    first = {i: solver.BoolVar(f"y_{r}_start_{i}") for i in mine}
    last = {i: solver.BoolVar(f"y_{r}_{i}_end") for i in mine}
    y = {(i, j): solver.BoolVar(f"y_{r}_{i}_{j}") for i in mine for j in mine if i != j}
    solver.Add(sum(first.values()) <= 1)
    for i in mine:
        out = [y[(i, j)] for j in mine if j != i]
        into = [y[(j, i)] for j in mine if j != i]
        solver.Add(sum(out) + last[i] == x[(r, i)])  # S24
        solver.Add(sum(into) + first[i] == x[(r, i)])  # in-degree twin (added)
        solver.Add(start[i] >= data.available[r] + data.travel_from_start[r][i]
                   - big_m * (1 - first[i]))
        for j in mine:
            if i < j:
                solver.Add(y[(i, j)] + y[(j, i)] <= 1)  # S25
            if i != j:  # S22 with travel time
                solver.Add(start[j] >= start[i] + data.duration[i] + data.travel[r][(i, j)]
                           - big_m * (1 - y[(i, j)]))


def _best_value(data: Discretised, backend: str, seconds: float) -> float:
    """The first level alone: the largest dispatched value (no time variables needed)."""
    solver = pywraplp.Solver.CreateSolver(backend)
    n = len(data.subtasks)
    present = [solver.BoolVar(f"p_{i}") for i in range(n)]
    for j in range(n):
        for i in data.predecessors[j]:
            solver.Add(present[j] <= present[i])
    solver.Add(sum(data.risk[i] * present[i] for i in range(n)) <= data.budget)
    solver.Maximize(_dispatch_value(solver, data, present))
    solver.SetTimeLimit(max(1, int(1000 * seconds / 4)))
    parameters = pywraplp.MPSolverParameters()
    parameters.SetDoubleParam(pywraplp.MPSolverParameters.RELATIVE_MIP_GAP, 0.0)
    solver.Solve(parameters)
    return solver.Objective().Value()


def _dispatch_value(solver: pywraplp.Solver, data: Discretised, present: list) -> Any:
    """Unit choice (at most one scheme per task, all of it) and the weighted value."""
    terms: list[Any] = []
    for unit in data.screened.units:
        chosen = []
        for scheme, members in unit.options:
            literal = solver.BoolVar(f"choose_{unit.name}_{scheme}")
            chosen.append(literal)
            for member in members:
                solver.Add(present[data.index(member)] == literal)
        solver.Add(sum(chosen) <= 1)
        terms.extend(unit_weight(unit.weight) * literal for literal in chosen)
    return sum(terms)
