"""The assignment model in OR-Tools CP-SAT (ours; the paper's MILP is in milp_literal.py).

Per candidate subtask σ: a presence literal, one start variable S_σ (ticks after `time`),
and for every capable robot r a literal x_{r,σ} with an optional interval
[S_σ, S_σ + d_σ) — all robots of σ share S_σ, which is the synchronised start of eq. 9, and
sum_r x_{r,σ} = (robot count of table S3) · present_σ. Sequencing (the paper's S22/S24/S25)
is disjunctive: one order literal o_{σ,σ'} per pair, shared by all robots (robots sharing
two subtasks see them in the same order anyway, the starts being shared), and for each robot
r that may do both, x_{r,σ} ∧ x_{r,σ'} ∧ o_{σ,σ'} ⇒ S_σ' >= S_σ + d_σ + travel_r(σ, σ')
(and the mirror). Pairs suffice because rounded-up travel keeps the triangle inequality.
x_{r,σ} ⇒ S_σ >= available_r + travel_r(position_r, σ); a no-overlap over each robot's
optional intervals propagates. Precedence S21 and start >= time (S26) are plain bounds; the
budget S23 is linear in the presence literals. The objective is lexicographic
(dispatch_level.py says why): the dispatched value is fixed to its optimum, then the
makespan is minimised, then the priority-weighted sum of ends (discrete.py): one CP-SAT
objective `scale * makespan + sum_σ w_σ E_σ` with `scale` above any value of the sum, and
E_σ >= S_σ + d_σ when σ is present. (A per-robot circuit formulation, closer to the
paper's y, was 10-30x slower to prove optimality on the benchmark's 15-subtask case; see
docs/assignment.md.)
"""

from __future__ import annotations

import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import structlog
from ortools.sat.python import cp_model

from ltlswarm.planners.assignment.discrete import (
    Discretised,
    build_result,
    discretise,
    earliest_starts,
    plan_cost,
)
from ltlswarm.planners.assignment.dispatch_level import add_dispatch_variables, best_dispatch
from ltlswarm.planners.assignment.greedy import earliest_first_schedule, greedy_schedule
from ltlswarm.planners.assignment.instance import Instance, Result
from ltlswarm.planners.assignment.local_search import SearchLimits, improved_schedule

log = structlog.get_logger(__name__)


@dataclass(frozen=True)
class SolverOptions:
    """How `solve` builds and runs the model. The defaults were measured best on the
    rolling-horizon benchmark (docs/assignment.md); `BASELINE` is the earlier setup, kept
    so the benchmark can run both in one run. None leaves CP-SAT's own default."""

    shared_pairs: bool = True  # one sequencing constraint per pair and travel time
    # levels 2 and 3 swapped: the weighted sum of ends before the makespan (online dispatch
    # finishes important and long-waiting work first; the paper's S18 is makespan first)
    weighted_ends_first: bool = False
    search: SearchLimits | None = field(default_factory=SearchLimits)  # start-plan search
    presolve_iterations: int | None = 1  # CP-SAT max_presolve_iterations
    symmetry_level: int | None = 0
    probing_level: int | None = 0  # CP-SAT cp_model_probing_level

    def apply(self, parameters: object) -> None:
        for name, value in (("max_presolve_iterations", self.presolve_iterations),
                            ("symmetry_level", self.symmetry_level),
                            ("cp_model_probing_level", self.probing_level)):
            if value is not None:
                setattr(parameters, name, value)


BASELINE = SolverOptions(shared_pairs=False, search=None, presolve_iterations=None,
                         symmetry_level=None, probing_level=None)


def earliest_possible_start(data: Discretised, i: int) -> int:
    """A bound that helps the proof: a subtask needing k robots cannot start before its
    release nor before the k-th earliest robot arrival (a robot coming from another subtask
    arrives no earlier, by the triangle inequality of the rounded-up travel times)."""
    arrivals = sorted(data.available[k] + data.travel_from_start[k][i] for k in data.capable[i])
    return max(data.release[i], arrivals[data.subtasks[i].robots - 1])


class _Model:
    """The CP-SAT variables of one solve, kept together for hints and read-out."""

    def __init__(self, data: Discretised, min_value: int, bound: int | None = None,
                 shared_pairs: bool = True, weighted_ends_first: bool = False) -> None:
        """`bound`: the makespan of a known plan; no better plan ends later (makespan
        first only). `shared_pairs`: one sequencing constraint per pair and travel time (see
        `_shared_pairs`) instead of one per robot. `weighted_ends_first`: the objective's
        levels 2 and 3 swapped."""
        self.data = data
        model = self.model = cp_model.CpModel()
        horizon = data.horizon if bound is None else min(data.horizon, bound)
        self.present, value = add_dispatch_variables(model, data)
        model.add(value >= min_value)
        n = len(data.subtasks)
        self.earliest = [earliest_possible_start(data, i) for i in range(n)]
        self.start = [
            model.new_int_var(self.earliest[i], max(self.earliest[i], horizon),
                            f"start_{data.subtasks[i].id}")
            for i in range(n)
        ]
        self.makespan = model.new_int_var(0, horizon, "makespan")
        for i in range(n):
            end = self.start[i] + data.duration[i]
            model.add(self.makespan >= end).only_enforce_if(self.present[i])
            model.add(self.start[i] == self.earliest[i]).only_enforce_if(self.present[i].negated())
            for p in data.predecessors[i]:
                model.add(self.start[i] >= self.start[p] + data.duration[p]).only_enforce_if(
                    self.present[i]
                )
        # third level: E_i >= end of i when present (0 otherwise), weighted by priority
        self.end = []
        top = max([max(self.earliest[i], horizon) + data.duration[i] for i in range(n)] + [0])
        for i in range(n):
            end = model.new_int_var(0, top, f"end_{data.subtasks[i].id}")
            model.add(end >= self.start[i] + data.duration[i]).only_enforce_if(self.present[i])
            self.end.append(end)
        summed = sum(w * e for w, e in zip(data.end_weights, self.end, strict=True))
        # one objective: the leading level times `scale` (above any value of the other)
        self.scale = 1 + (top if weighted_ends_first else top * sum(data.end_weights))
        self.assigned: dict[tuple[int, int], cp_model.IntVar] = {}
        for i in range(n):
            literals = []
            for k in data.capable[i]:
                literal = model.new_bool_var(f"x_{data.robots[k]}_{data.subtasks[i].id}")
                self.assigned[(k, i)] = literal
                literals.append(literal)
            model.add(sum(literals) == data.subtasks[i].robots * self.present[i])
        self.order: dict[tuple[int, int], cp_model.IntVar] = {}
        self.shared: list[tuple[cp_model.IntVar, tuple[int, ...], int, int]] = []
        for k in range(len(data.robots)):
            self._robot_pairs(k, with_pairs=not shared_pairs)
        if shared_pairs:
            self._shared_pairs()
        if weighted_ends_first:
            model.minimize(self.scale * summed + self.makespan)
        else:
            model.minimize(self.scale * self.makespan + summed)

    def _shared_pairs(self) -> None:
        """Per pair (a, b), robots with the same travel times between a and b (same speed)
        share one literal `s`: x_{r,a} ∧ x_{r,b} ⇒ s (a clause per robot), and
        s ∧ o ⇒ S_b >= S_a + d_a + travel(a, b) (and the mirror): the same plans as one
        constraint per robot, with far fewer linear constraints for presolve."""
        data, model = self.data, self.model
        n = len(data.subtasks)
        for a in range(n):
            for b in range(a + 1, n):
                groups: dict[tuple[int, int], list[int]] = {}
                for k in data.capable[a]:
                    if (k, b) in self.assigned:
                        groups.setdefault((data.travel[k][(a, b)], data.travel[k][(b, a)]),
                                          []).append(k)
                if not groups:
                    continue
                before = self.order[(a, b)] = model.new_bool_var(f"order_{a}_{b}")
                for (forth, back), robots in groups.items():
                    if len(robots) == 1:
                        k = robots[0]
                        enforce = [self.assigned[(k, a)], self.assigned[(k, b)]]
                    else:
                        share = model.new_bool_var(f"share_{a}_{b}_{forth}_{back}")
                        for k in robots:
                            model.add_bool_or([self.assigned[(k, a)].negated(),
                                               self.assigned[(k, b)].negated(), share])
                        self.shared.append((share, tuple(robots), a, b))
                        enforce = [share]
                    model.add(self.start[b] >= self.start[a] + data.duration[a] + forth
                              ).only_enforce_if([*enforce, before])
                    model.add(self.start[a] >= self.start[b] + data.duration[b] + back
                              ).only_enforce_if([*enforce, before.negated()])

    def _robot_pairs(self, k: int, with_pairs: bool = True) -> None:
        """Disjunctive form: one order literal per pair of subtasks, shared by all robots."""
        data, model = self.data, self.model
        mine = [i for i in range(len(data.subtasks)) if (k, i) in self.assigned]
        intervals = []
        for i in mine:
            x = self.assigned[(k, i)]
            model.add(self.start[i] >= data.available[k] + data.travel_from_start[k][i]
                      ).only_enforce_if(x)
            intervals.append(model.new_optional_fixed_size_interval_var(
                self.start[i], data.duration[i], x, f"on_{data.robots[k]}_{i}"))
        model.add_no_overlap(intervals)
        if not with_pairs:
            return
        for a in mine:
            for b in mine:
                if a < b:
                    before = self.order.get((a, b))
                    if before is None:
                        before = self.order[(a, b)] = model.new_bool_var(f"order_{a}_{b}")
                    xa, xb = self.assigned[(k, a)], self.assigned[(k, b)]
                    model.add(self.start[b] >= self.start[a] + data.duration[a]
                              + data.travel[k][(a, b)]).only_enforce_if([xa, xb, before])
                    model.add(self.start[a] >= self.start[b] + data.duration[b]
                              + data.travel[k][(b, a)]).only_enforce_if([xa, xb, before.negated()])

    def hint(self, assignment: dict[int, tuple[int, ...]], start: dict[int, int]) -> None:
        """A complete hint from a feasible plan (pair orders from its start order)."""
        data, model = self.data, self.model
        for i in range(len(data.subtasks)):
            model.add_hint(self.present[i], i in assignment)
            model.add_hint(self.start[i], start.get(i, self.earliest[i]))
            model.add_hint(self.end[i], start[i] + data.duration[i] if i in assignment else 0)
            for k in data.capable[i]:
                model.add_hint(self.assigned[(k, i)], i in assignment and k in assignment[i])
        for (a, b), literal in self.order.items():
            model.add_hint(literal, (start.get(a, 0), a) <= (start.get(b, 0), b))
        for share, robots, a, b in self.shared:
            model.add_hint(share, any(a in assignment and b in assignment and k in assignment[a]
                                      and k in assignment[b] for k in robots))
        model.add_hint(self.makespan,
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


class _Progress(cp_model.CpSolverSolutionCallback):
    """Reports (seconds since the solve began, makespan ticks) for each improving solution."""

    def __init__(self, began: float, report: Callable[[float, int], None],
                 built: _Model) -> None:
        super().__init__()
        self.began, self.report, self.built = began, report, built

    def on_solution_callback(self) -> None:
        self.report(wallclock.monotonic() - self.began, self.value(self.built.makespan))


def solve(instance: Instance, *, seconds: float = 10.0, workers: int = 2, seed: int = 0,
          previous: Result | None = None,
          progress: Callable[[float, int], None] | None = None,
          options: SolverOptions = SolverOptions()) -> Result:
    """Solve within `seconds` (wall clock, both levels); the best plan found is returned.

    `previous` (e.g. the last rolling-horizon plan) warm-starts the solver through hints;
    `progress(seconds, makespan_ticks)` hears the start plan and every improving solution
    (benchmarks)."""
    began = wallclock.monotonic()
    data = discretise(instance)
    if not data.subtasks:
        empty = "infeasible" if instance.subtasks else "optimal"
        return build_result(data, {}, {}, status=empty, proven=True,
                            seconds=wallclock.monotonic() - began, solver="cp-sat")
    def cost(plan: dict[int, tuple[int, ...]], starts: dict[int, int]) -> tuple[int, int]:
        makespan, weighted = plan_cost(data, plan, starts)
        return (weighted, makespan) if options.weighted_ends_first else (makespan, weighted)

    choice = best_dispatch(data, seconds=seconds / 2, workers=workers, seed=seed)
    preferred, key = _previous_plan(data, previous)
    dispatched = set(choice.dispatched)
    if previous is not None:  # keep the previous scheme choices when the budget allows
        earlier = {data.index(e.subtask) for e in previous.schedule if e.subtask in data.positions}
        dispatched = _closed_choice(data, earlier) or dispatched
    assignment, start = greedy_schedule(data, dispatched, preferred, key)
    if previous is None:  # no plan to follow: take the better of two list schedules
        other = earliest_first_schedule(data, dispatched)
        if cost(*other) < cost(assignment, start):
            assignment, start = other
    if progress is not None and assignment:  # the plan in hand, returned if time runs out
        progress(wallclock.monotonic() - began, plan_cost(data, assignment, start)[0])
    if options.search is not None and assignment:
        # at most 60% of the bound: with a short bound CP-SAT rarely reports before it ends
        limits = replace(options.search, seconds=min(options.search.seconds, 0.6 * seconds))
        searched = improved_schedule(data, dispatched, seed=seed, limits=limits,
                                     start_from=(assignment, start))
        if cost(*searched) < cost(assignment, start):
            assignment, start = searched
            if progress is not None:
                progress(wallclock.monotonic() - began, plan_cost(data, *searched)[0])
    if _pair_count(data) > MAX_ROBOT_PAIRS:
        log.warning("assignment.cpsat.too_large", pairs=_pair_count(data), fallback="greedy",
                    subtasks=len(data.subtasks), robots=len(data.robots))
        return build_result(data, assignment, start, status="feasible", proven=False,
                            seconds=wallclock.monotonic() - began, solver="greedy")
    remaining = seconds - (wallclock.monotonic() - began)
    if remaining < BUILD_SECONDS_PER_PAIR * _pair_count(data) + 0.01:
        log.info("assignment.cpsat.no_time", remaining=round(remaining, 4), fallback="search")
        return build_result(data, assignment, start, status="feasible" if assignment
                            else "infeasible", proven=False,
                            seconds=wallclock.monotonic() - began, solver="local-search")
    first = options.weighted_ends_first
    built = _Model(data, choice.value,
                   bound=None if first else plan_cost(data, assignment, start)[0],
                   shared_pairs=options.shared_pairs, weighted_ends_first=first)
    built.hint(assignment, start)
    solver = cp_model.CpSolver()
    remaining = seconds - (wallclock.monotonic() - began)
    solver.parameters.max_time_in_seconds = max(0.01, remaining)
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed
    options.apply(solver.parameters)
    callback = _Progress(began, progress, built) if progress is not None else None
    status = solver.solve(built.model, callback)
    proven = status == cp_model.OPTIMAL and choice.proven
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        found = {
            i: tuple(k for k in data.capable[i] if solver.boolean_value(built.assigned[(k, i)]))
            for i in range(len(data.subtasks)) if solver.boolean_value(built.present[i])
        }
        order = {i: solver.value(built.start[i]) for i in found}
        found_start = earliest_starts(data, found, order)
        # the start plan stays if CP-SAT did not take the hint and stopped on a worse plan
        if status == cp_model.OPTIMAL or cost(found, found_start) <= cost(
                assignment, start) or not assignment:
            assignment, start = found, found_start
    else:
        log.warning("assignment.cpsat.no_solution", status=solver.status_name(status),
                    seconds=seconds, fallback="greedy")
    label = "infeasible" if not assignment else ("optimal" if proven else "feasible")
    result = build_result(data, assignment, start, status=label, proven=proven,
                          seconds=wallclock.monotonic() - began, solver="cp-sat")
    log.debug("assignment.cpsat.solved", status=label, makespan=result.makespan,
              subtasks=len(data.subtasks), robots=len(data.robots),
              seconds=round(result.solve_seconds, 4))
    return result


BUILD_SECONDS_PER_PAIR = 2e-5
"""About what building the model costs per (robot, subtask pair) (measured 16 us on these 2
cores): when less time is left than that (plus 10 ms), the start plan is the answer."""

MAX_ROBOT_PAIRS = 300_000
"""Above this many (robot, subtask pair) sequencing constraints, building the CP-SAT model
alone would exceed any sensible time bound (about 250 subtasks on 20 robots): the list
schedule is returned instead. The rolling dispatcher's horizon keeps instances far below."""


def _pair_count(data: Discretised) -> int:
    per_robot = [0] * len(data.robots)
    for robots in data.capable:
        for k in robots:
            per_robot[k] += 1
    return sum(n * (n - 1) // 2 for n in per_robot)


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

