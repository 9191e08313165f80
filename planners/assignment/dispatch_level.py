"""The first, lexicographically dominant objective level: what gets dispatched.

The paper's S19 (`sum_r x_{r,σ} <= 1`) lets a subtask go unassigned, and minimising the
makespan S18 alone would then assign nothing (an empty schedule has makespan 0). So we first
maximise the priority-weighted number of dispatch units (a task with one of its schemes in
full, or a lone subtask) subject to the uncertainty budget S23 and to `after` (a subtask
goes only with its predecessors); only then the makespan. Any predecessor-closed set of
subtasks can be scheduled (there is no deadline), so this level needs no time variables:
it is a small knapsack with choice and closure, solved exactly by CP-SAT.
"""

from __future__ import annotations

from dataclasses import dataclass

from ortools.sat.python import cp_model

from ltlswarm.planners.assignment.discrete import Discretised

WEIGHT_SCALE = 1000


def unit_weight(weight: float) -> int:
    """Integer weight of a unit (at least 1, so a zero priority still beats nothing)."""
    return max(1, round(weight * WEIGHT_SCALE))


@dataclass(frozen=True)
class DispatchChoice:
    """The chosen option per unit and the resulting dispatched candidate indices."""

    dispatched: frozenset[int]
    value: int  # summed integer unit weights
    proven: bool


def add_dispatch_variables(model: cp_model.CpModel, data: Discretised
                           ) -> tuple[list[cp_model.IntVar], cp_model.LinearExprT]:
    """Presence literal per candidate plus unit choice, closure and budget constraints.

    Returns the presence literals (by candidate index) and the integer value expression."""
    present = [model.new_bool_var(f"present_{s.id}") for s in data.subtasks]
    terms: list[cp_model.LinearExprT] = []
    for unit in data.screened.units:
        option_literals = []
        for scheme, members in unit.options:
            chosen = model.new_bool_var(f"choose_{unit.name}_{scheme}")
            option_literals.append(chosen)
            for member in members:
                model.add(present[data.index(member)] == chosen)
        model.add_at_most_one(option_literals)
        terms.extend(unit_weight(unit.weight) * literal for literal in option_literals)
    for j, before in enumerate(data.predecessors):
        for i in before:
            model.add_implication(present[j], present[i])
    model.add(sum(data.risk[i] * present[i] for i in range(len(present))) <= data.budget)
    return present, sum(terms)


def everything_at_once(data: Discretised) -> set[int] | None:
    """Every unit with its first option, if that set is closed under `after` and within the
    budget: then nothing better exists and no solver is needed."""
    chosen: set[int] = set()
    for unit in data.screened.units:
        chosen.update(data.index(m) for m in unit.options[0][1])
    closed = all(p in chosen for i in chosen for p in data.predecessors[i])
    if closed and sum(data.risk[i] for i in chosen) <= data.budget:
        return chosen
    return None


def best_dispatch(data: Discretised, *, seconds: float, workers: int, seed: int
                  ) -> DispatchChoice:
    """Maximise the dispatched value (exact when the solver proves it in time)."""
    full_value = sum(unit_weight(u.weight) for u in data.screened.units)
    chosen = everything_at_once(data)
    if chosen is not None:
        return DispatchChoice(frozenset(chosen), full_value, True)
    model = cp_model.CpModel()
    present, value = add_dispatch_variables(model, data)
    model.maximize(value)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.01, seconds)
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed
    status = solver.solve(model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return DispatchChoice(frozenset(), 0, False)
    dispatched = frozenset(i for i, p in enumerate(present) if solver.boolean_value(p))
    return DispatchChoice(dispatched, int(solver.objective_value), status == cp_model.OPTIMAL)
