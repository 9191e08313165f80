"""Multiple-automaton-guided tree search over robot groups (paper eqs. 2-3, S9-S17).

    allocator = Allocator(instance)           # compile missions, explain the impossible
    result = allocator.solve(budget=2.0)      # anytime: first plan at once, then better ones
    allocator.add_task(task); allocator.solve(1.0)   # continues from the current plans

Stages, as the Supplementary Methods describe them:

- **Selection (I).** Each round pops the H open nodes of lowest key. With
  `options.selection == "paper"` the key is chi(v) = max_m T_m + eta1 sum_m C_m + eta2
  sum_k min psi (S10). The default "bound" replaces max_m T_m by an admissible lower bound
  on the final makespan (it also counts the unallocated work), which makes best-first
  selection an A*-like search that can prove optimality on small instances.
- **Expansion (II).** A child appends one unallocated task to one capable group (S11:
  the skills match) such that the letter it completes keeps every mission satisfiable
  (stronger than "some transition is enabled": a letter that makes a mission violated is
  never a candidate), and the remaining tasks can still satisfy every mission in some order
  (`CompletionOracle`). Reachable sets advance as in S12. Times come from the scheduling
  model of `timing` (the LP of `schedule_lp`, solved incrementally); the returned plan is
  scheduled by the OR-Tools LP itself.
- **Bounding (III).** Pareto dominance of profiles, see `frontier` (nodes compared only when
  they allocated the same tasks and reached the same reachable-state tuple), plus the
  incumbent bound: a node whose lower bound is not below the best complete plan is pruned.
- **Termination (IV).** On the time budget, the expansion budget, or when no open
  non-dominated node is left (then the incumbent is optimal under the model). The
  incumbent is the complete node (every task allocated, every mission satisfied, S16) of
  least makespan (the objective of eq. S2), ties broken by least chi (S17); the bound
  prunes a node when its makespan bound exceeds the incumbent's, or equals it and its chi
  bound does not beat the incumbent's chi.

Anytime: before the first round a greedy dive (earliest completion first, guided by the
completion oracle so it never dead-ends) gives a feasible plan; after each round a
randomised dive from the round's best child and depth/2 from random nodes on the
incumbent's path (large-neighbourhood probes) may improve it, and every new incumbent is
polished by `improve` (re-allocating or shifting steps of the latest-finishing group, at
most IMPROVE_SHARE of the remaining time).
Memory: the frontier keeps at most `Frontier.max_open` nodes; trimming it voids the
optimality claim (status stays "feasible"). The paper expands the H nodes in parallel;
here they are expanded one after another (planners stay pure; the cloud may run several
allocators in processes if it needs to).

Semantics the paper leaves open (tested in tests/allocation): a completed task is one letter
`{proposition}` (see `missions`); several instances of one task type are separate tasks,
each completion is its own letter and each must be allocated; a task whose proposition no
mission mentions is allocated too (it costs time and reads as the empty letter).

Incremental use (`incremental`): `add_mission`, `remove_mission`, `add_task`, `remove_task`,
`add_group`, `remove_group` rebuild the tree around the current incumbent and the best open nodes
(re-seeded by replaying their traces minus whatever was removed), so the next `solve`
continues from them. Not thread-safe: call from one thread (the cloud calls it off its
event loop).
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable

import structlog

from ltlswarm.planners.allocation import explain, report
from ltlswarm.planners.allocation.feasibility import CompletionOracle
from ltlswarm.planners.allocation.frontier import Frontier, Node
from ltlswarm.planners.allocation.improve import improve_incumbent
from ltlswarm.planners.allocation.incremental import IncrementalMixin
from ltlswarm.planners.allocation.instance import (
    Group,
    Instance,
    Mission,
    Task,
)
from ltlswarm.planners.allocation.missions import (
    MissionAutomatonSet,
    MissionBank,
    MissionError,
    MissionFactory,
    SyncConstraints,
    compile_missions,
    poset_constraints,
)
from ltlswarm.planners.allocation.result import AllocationResult, Explanation, SearchStats
from ltlswarm.planners.allocation.timing import (
    SyncIndex,
    append_step,
    earliest_start,
    initial_timing,
)

log = structlog.get_logger(__name__)

DIVE_NOISE = 0.15
"""Relative random perturbation of completion times in the improvement dives."""

TRAVEL_PENALTY = 0.5
"""Dive score: completion time plus this times the travel time (travel is lost capacity)."""

ANCESTOR_DIVES_PER_STEP = 0.5
"""Dives per round from random nodes on the incumbent's path (large-neighbourhood probes),
per step of the incumbent's trace (at least one)."""

TIE = 1e-9
"""Makespans (and objectives) closer than this are equal."""

IMPROVE_SHARE = 0.3
"""Largest share of the remaining time budget one local-improvement call may take."""


class Allocator(IncrementalMixin):
    """The incremental, anytime allocation search over one instance."""

    def __init__(
        self,
        instance: Instance,
        *,
        mission_factory: MissionFactory | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.options = instance.options
        self._factory = mission_factory
        self._clock = clock
        self.missions: list[Mission] = list(instance.missions)
        self.tasks: list[Task] = list(instance.tasks)
        self.groups: list[Group] = list(instance.groups)
        self._compiled: dict[str, MissionAutomatonSet] = {}
        self._errors: dict[str, MissionError] = {}
        self._posets: dict[str, SyncConstraints] = {}
        for mission in self.missions:
            self._compile(mission)
        self.stats = SearchStats()
        self._rng = random.Random(self.options.seed)
        self._rebuild([])

    def best(self) -> AllocationResult:
        """The current answer (incumbent plan, or the explanation of infeasibility)."""
        return report.build(self, self.stats)

    # ------------------------------------------------------------------------ search
    def solve(
        self, budget: float | None = None, max_expansions: int | None = None
    ) -> AllocationResult:
        """Search until the budget (seconds, expansions) ends or the frontier is exhausted."""
        started = self._clock()
        deadline = math.inf if budget is None else started + budget
        limit = math.inf if max_expansions is None else max_expansions
        self.stats = stats = SearchStats()
        self._started = started
        if self.explanations:
            stats.exhausted = True
            return self.best()
        if self.incumbent is None:
            self._dive(self._deepest_seed(), deadline)
        polished: Node | None = None
        while stats.expansions < limit and self._clock() < deadline:
            if self.incumbent is not None and self.incumbent is not polished:
                now = self._clock()
                stop = now + IMPROVE_SHARE * (deadline - now) if budget is not None else math.inf
                improve_incumbent(self, lambda: self._clock() > stop)  # noqa: B023
                polished = self.incumbent
            batch = []
            for _ in range(self.options.H):
                node = self.frontier.pop(self.hopeless)
                if node is None:
                    break
                batch.append(node)
            if not batch:
                self._exhausted = not self.frontier.trimmed
                break
            best_child: Node | None = None
            for node in batch:
                for child in self._expand(node):
                    if best_child is None or child.key < best_child.key:
                        best_child = child
            if best_child is not None:
                self._dive(best_child, deadline, noise=DIVE_NOISE)
            probes = 0 if self.incumbent is None else max(
                1, int(self.incumbent.depth * ANCESTOR_DIVES_PER_STEP))
            for _ in range(probes):
                if self.incumbent is not None and self.incumbent.depth > 2:
                    self._dive(self._incumbent_ancestor(), deadline, noise=DIVE_NOISE)
        stats.exhausted = self._exhausted
        stats.open_nodes = len(self.frontier)
        stats.dominated = self.frontier.dominated
        stats.elapsed_s = self._clock() - started
        log.debug("allocation.solved", expansions=stats.expansions, nodes=stats.nodes,
                  objective=self.incumbent_objective, exhausted=stats.exhausted)
        return self.best()

    @property
    def incumbent_objective(self) -> float:
        """chi of the incumbent (inf when there is none)."""
        return math.inf if self.incumbent is None else self.objective(self.incumbent)

    # --------------------------------------------------------------------- internals
    def _compile(self, mission: Mission) -> None:
        try:
            (_, automata), = compile_missions([(mission.id, mission.formula)], self._factory)
            self._compiled[mission.id] = automata
        except MissionError as error:
            self._errors[mission.id] = error

    def _sync(self) -> SyncConstraints:
        if not self.options.poset_sync:
            return SyncConstraints()
        precedence: set[tuple[str, str]] = set()
        exclusion: set[tuple[str, str]] = set()
        for mission in self.missions:
            if mission.id in self._errors:
                continue
            if mission.id not in self._posets:
                self._posets[mission.id] = poset_constraints([self._compiled[mission.id]])
            poset = self._posets[mission.id]
            precedence |= poset.precedence
            exclusion |= poset.exclusion
        return SyncConstraints(frozenset(precedence), frozenset(exclusion))

    def _rebuild(self, seeds: list[list[tuple[str, str]]]) -> None:
        live = [m for m in self.missions if m.id not in self._errors]
        self.bank = MissionBank((m.id, self._compiled[m.id]) for m in live)
        self.sync = self._sync()
        self._sync_index = SyncIndex(self.sync)
        self.propositions = sorted({t.proposition for t in self.tasks})
        self._slot = {p: i for i, p in enumerate(self.propositions)}
        self._capable = [[g for g, group in enumerate(self.groups) if group.can_do(t)]
                         for t in self.tasks]
        self._twin = self._twins()
        self._by_duration = sorted(range(len(self.tasks)), key=lambda t: -self.tasks[t].duration)
        self._full = (1 << len(self.tasks)) - 1
        self.oracle = CompletionOracle(self.bank, self.propositions)
        self.frontier = Frontier(self.groups)
        self.incumbent: Node | None = None
        self._exhausted = False
        self._seed_nodes: list[Node] = []
        self._started = self._clock()
        self.stats = SearchStats()
        self.explanations: list[Explanation] = self._explain(live)
        counts = tuple(sum(1 for t in self.tasks if t.proposition == p) for p in self.propositions)
        states = self.bank.initial()
        self.root = Node(None, -1, -1, 0, states, counts,
                         initial_timing(self.groups, self._sync_index),
                         self.bank.distance(states))
        self.root.work_left = sum(t.duration for t in self.tasks)
        self._evaluate(self.root)
        if self.explanations:
            return
        self._admit(self.root)
        for seed in seeds:
            self._replay(seed)

    def _explain(self, live: list[Mission]) -> list[Explanation]:
        found = explain.formula_explanations(list(self._errors.values()))
        found += explain.capability_explanations(self.tasks, self.groups)
        found += explain.mission_explanations(
            self.bank, [m.formula for m in live], self.tasks, self._factory)
        return found

    def _twins(self) -> list[int]:
        seen: dict[tuple[object, ...], int] = {}
        twins = []
        for index, t in enumerate(self.tasks):
            signature = (t.proposition, t.site, t.duration, t.skills)
            twins.append(seen.get(signature, -1))
            seen[signature] = index
        return twins

    def _admit(self, node: Node) -> bool:
        """Offer a node: incumbent if complete, else the frontier unless bounded."""
        self.stats.nodes += 1
        if node.mask == self._full:
            if self.bank.satisfied(node.states):
                self._offer_incumbent(node)
            return False
        if self.hopeless(node):
            self.stats.bounded += 1
            return False
        return self.frontier.offer(node)

    def better_than_incumbent(self, node: Node) -> bool:
        """A shorter makespan (eq. S2) than the incumbent's, or an equal one (within TIE)
        and a lower chi (eq. S17 among the makespan-optimal plans)."""
        if self.incumbent is None:
            return True
        makespan, best = node.timing.makespan, self.incumbent.timing.makespan
        if makespan < best - TIE:
            return True
        return makespan <= best + TIE and self.objective(node) < self.incumbent_objective - TIE

    def hopeless(self, node: Node) -> bool:
        """No completion of `node` can be better than the incumbent (the bound of stage III)."""
        if self.incumbent is None:
            return False
        best = self.incumbent.timing.makespan
        if node.lower_makespan > best + TIE:
            return True
        return node.lower_makespan > best - TIE and node.lower >= self.incumbent_objective - TIE

    def objective(self, node: Node) -> float:
        """chi of a complete node: makespan + eta1 * summed cost."""
        return node.timing.makespan + self.options.eta1 * sum(node.timing.cost)

    def _offer_incumbent(self, node: Node) -> None:
        if self.better_than_incumbent(node):
            self.incumbent = node
            elapsed = self._clock() - self._started
            self.stats.improvements += 1
            self.stats.best_found_s = elapsed
            if self.stats.first_feasible_s is None:
                self.stats.first_feasible_s = elapsed

    def _letter_ok(self, node: Node, t: int) -> tuple[int, tuple[int, ...]] | None:
        """(next states, next counts) if task t may complete next, else None."""
        if node.mask >> t & 1:
            return None
        twin = self._twin[t]
        if twin >= 0 and not node.mask >> twin & 1:
            return None
        proposition = self.tasks[t].proposition
        states = self.bank.step(node.states, proposition)
        if self.bank.violated(states):
            return None
        slot = self._slot[proposition]
        counts = (*node.counts[:slot], node.counts[slot] - 1, *node.counts[slot + 1:])
        if not self.oracle.can_finish(states, counts):
            return None
        return states, counts

    def capable(self, t: int) -> list[int]:
        """Indices of the groups that can do task t."""
        return self._capable[t]

    def offer_complete(self, node: Node) -> None:
        """Offer a complete node built outside expansion (improve.py)."""
        self._admit(node)

    def child(self, node: Node, t: int, g: int, ok: tuple | None = None) -> Node | None:
        """The child appending task t to group g, or None if its letter is not allowed."""
        ok = ok or self._letter_ok(node, t)
        if ok is None:
            return None
        states, counts = ok
        task = self.tasks[t]
        timing, _, _, _ = append_step(node.timing, task, g, self.groups[g], self._sync_index)
        child = Node(node, t, g, node.mask | 1 << t, states, counts, timing,
                     self.bank.distance(states))
        child.work_left = max(0.0, node.work_left - task.duration)
        self._evaluate(child)
        return child

    def _evaluate(self, node: Node) -> None:
        timing, mask = node.timing, node.mask
        work_left = node.work_left
        lower = max(timing.makespan, timing.last_end,
                    (sum(timing.ready) + work_left) / max(1, len(self.groups)))
        for t in self._by_duration:
            if not mask >> t & 1:
                task = self.tasks[t]
                lower = max(lower, min(
                    (max(timing.ready[g] + self.groups[g].travel_time(timing.where[g], task.site),
                         self.groups[g].ready_for(task))
                     for g in self._capable[t]), default=0.0) + task.duration)
                break
        eta1, eta2 = self.options.eta1, self.options.eta2
        node.lower_makespan = lower
        node.lower = lower + eta1 * (sum(timing.cost) + work_left)
        if self.options.selection == "paper":
            node.key = timing.makespan + eta1 * sum(timing.cost) + eta2 * node.distance
        else:
            node.key = node.lower + eta2 * node.distance

    def _expand(self, node: Node) -> list[Node]:
        node.expanded = True
        self.stats.expansions += 1
        children = []
        for t in range(len(self.tasks)):
            ok = self._letter_ok(node, t)
            if ok is None:
                continue
            for g in self._capable[t]:
                child = self.child(node, t, g, ok)
                if child is not None and self._admit(child):
                    children.append(child)
        return children

    def _incumbent_ancestor(self) -> Node:
        """A random node on the incumbent's path, in the second half of its depth."""
        node = self.incumbent
        assert node is not None
        depth = self._rng.randint(node.depth // 2, node.depth - 1)
        while node.depth > depth and node.parent is not None:
            node = node.parent
        return node

    def _dive(self, node: Node, deadline: float, noise: float = 0.0) -> None:
        """Greedy completion: append the (task, group) that completes earliest, repeatedly.

        With `noise` > 0 each completion time is scaled by a random factor in
        [1, 1 + noise] (seeded), so successive dives probe different branches."""
        self.stats.dives += 1
        rng = self._rng
        while node.mask != self._full:
            if self._clock() > deadline or self.hopeless(node):
                return
            candidates: list[tuple[float, float, int, int]] = []
            for t in range(len(self.tasks)):
                if node.mask >> t & 1:
                    continue
                twin = self._twin[t]
                if twin >= 0 and not node.mask >> twin & 1:
                    continue
                following = self.bank.step(node.states, self.tasks[t].proposition)
                if self.bank.violated(following):
                    continue
                distance = self.bank.distance(following)
                for g in self._capable[t]:
                    start, travel = earliest_start(node.timing, self.tasks[t], g,
                                                   self.groups[g], self._sync_index)
                    end = start + self.tasks[t].duration + TRAVEL_PENALTY * travel
                    if noise:
                        end *= 1.0 + noise * rng.random()
                    candidates.append((end, distance, t, g))
            candidates.sort()
            child = None
            for _, _, t, g in candidates:  # the completion oracle only as far as needed
                child = self.child(node, t, g)
                if child is not None:
                    break
            if child is None:
                return
            node = child
        self._admit(node)
