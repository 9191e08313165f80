"""The typed Büchi automaton and the operations the planners need on it.

`Buchi` is a *state-based* Büchi automaton (one acceptance set, `accepting`), the kind
the paper uses (NBA with final states Q_F). Its edges carry propositional `Guard`s over
the automaton's `propositions`. A run is accepting when it visits `accepting` infinitely
often. Operations: `successors` (one step on a letter), `distance` (ψ of eq. 3 / S10:
fewest transitions to an accepting state that lies on a cycle), `accepts_lasso` (a word
`prefix · cycle^ω`), and `accepts_finite` (co-safe reading: some run reaches a state of
distance 0 — an accepting state on a cycle — after the word).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from ltlswarm.planners.ltl.guard import Guard, letter_index

Letter = frozenset[str]


@dataclass(frozen=True, slots=True)
class Edge:
    """One transition: from `source` to `target` when `guard` holds."""

    source: int
    guard: Guard
    target: int


@dataclass(frozen=True)
class Buchi:
    """A state-based Büchi automaton with propositional guards on its edges."""

    states: tuple[int, ...]
    initial: frozenset[int]
    accepting: frozenset[int]
    edges: tuple[Edge, ...]
    propositions: tuple[str, ...]
    _out: dict[int, tuple[Edge, ...]] = field(init=False, repr=False, compare=False)
    _moves: dict[int, tuple[tuple[int, int], ...]] = field(init=False, repr=False,
                                                           compare=False)
    _successor_cache: dict[tuple[int, int], frozenset[int]] = field(
        init=False, repr=False, compare=False)
    _distance: dict[int, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        out: dict[int, list[Edge]] = {state: [] for state in self.states}
        for edge in self.edges:
            out[edge.source].append(edge)
        object.__setattr__(self, "_out", {s: tuple(e) for s, e in out.items()})
        object.__setattr__(self, "_successor_cache", {})
        object.__setattr__(self, "_moves", {
            s: tuple((e.guard.mask, e.target) for e in edges) for s, edges in out.items()})
        object.__setattr__(self, "_distance", _distances(self))

    def outgoing(self, state: int) -> tuple[Edge, ...]:
        """The edges leaving `state`."""
        return self._out[state]

    def successors(self, state: int, letter: Iterable[str]) -> frozenset[int]:
        """States reached from `state` in one step on `letter` (the true propositions)."""
        return self._successors_at(state, letter_index(self.propositions, letter))

    def _successors_at(self, state: int, index: int) -> frozenset[int]:
        key = (state, index)
        cached = self._successor_cache.get(key)
        if cached is None:
            cached = frozenset(t for mask, t in self._moves[state] if (mask >> index) & 1)
            self._successor_cache[key] = cached
        return cached

    def step(self, states: Iterable[int], letter: Iterable[str]) -> frozenset[int]:
        """Eq. S28: all states reached from any of `states` on `letter`."""
        index = letter_index(self.propositions, letter)
        result: frozenset[int] = frozenset()
        for state in states:
            result = result | self._successors_at(state, index)
        return result

    def distance(self, state: int) -> float:
        """ψ: fewest transitions to an accepting state lying on a cycle (inf if none)."""
        return self._distance[state]

    def min_distance(self, states: Iterable[int]) -> float:
        """The least ψ over `states` (inf for an empty set)."""
        return min((self._distance[s] for s in states), default=math.inf)

    def accepts_finite(self, word: Sequence[Iterable[str]]) -> bool:
        """Co-safe acceptance of a finite word: some run ends at distance 0."""
        reached: frozenset[int] = self.initial
        for letter in word:
            reached = self.step(reached, letter)
        return self.min_distance(reached) == 0

    def accepts_lasso(self, prefix: Sequence[Iterable[str]],
                      cycle: Sequence[Iterable[str]]) -> bool:
        """Whether the infinite word prefix · cycle^ω is accepted."""
        if not cycle:
            raise ValueError("the cycle of a lasso word must contain at least one letter")
        letters = [frozenset(x) for x in prefix] + [frozenset(x) for x in cycle]
        return lasso_accepts(
            self.initial, lambda s, i: self.successors(s, letters[i]),
            lambda s: s in self.accepting, len(prefix), len(cycle),
        )


def lasso_accepts(initial, successors, is_accepting, prefix_length: int, cycle_length: int,
                  acceptance_sets: int = 1, membership=None) -> bool:
    """Generic lasso-word acceptance for (generalized) state-based Büchi automata.

    Nodes of the product are (state, position); position p reads letter p and moves to
    p+1, wrapping from the last cycle position to `prefix_length`. With
    `acceptance_sets` > 1, `membership(state)` gives the set of acceptance-set indices a
    state belongs to, and an accepting SCC must meet every set.
    """
    total = prefix_length + cycle_length

    def following(position: int) -> int:
        return position + 1 if position + 1 < total else prefix_length

    graph: dict[tuple, list[tuple]] = {}
    frontier = [(state, 0) for state in initial]
    seen = set(frontier)
    while frontier:
        node = frontier.pop()
        state, position = node
        nxt = following(position)
        targets = [(target, nxt) for target in successors(state, position)]
        graph[node] = targets
        for target in targets:
            if target not in seen:
                seen.add(target)
                frontier.append(target)
    for component in strongly_connected(graph):
        node = next(iter(component))
        if len(component) == 1 and node not in graph[node]:
            continue
        if acceptance_sets <= 1 and membership is None:
            if any(is_accepting(state) for state, _ in component):
                return True
            continue
        met: set[int] = set()
        for state, _ in component:
            met |= set(membership(state))
        if len(met) >= acceptance_sets:
            return True
    return False


def strongly_connected(graph: dict) -> list[set]:
    """Tarjan's SCCs, iterative; `graph` maps node -> iterable of successor nodes."""
    index: dict = {}
    low: dict = {}
    on_stack: set = set()
    stack: list = []
    components: list[set] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(graph.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                components.append(component)
    return components


def _distances(automaton: Buchi) -> dict[int, float]:
    graph = {s: [e.target for e in automaton.outgoing(s)] for s in automaton.states}
    on_cycle: set[int] = set()
    for component in strongly_connected(graph):
        node = next(iter(component))
        if len(component) > 1 or node in graph[node]:
            on_cycle |= component
    goals = [s for s in automaton.states if s in automaton.accepting and s in on_cycle]
    reverse: dict[int, list[int]] = {s: [] for s in automaton.states}
    for source, targets in graph.items():
        for target in targets:
            reverse[target].append(source)
    distance: dict[int, float] = {s: math.inf for s in automaton.states}
    queue = deque(goals)
    for goal in goals:
        distance[goal] = 0.0
    while queue:
        node = queue.popleft()
        for source in reverse[node]:
            if distance[source] == math.inf:
                distance[source] = distance[node] + 1.0
                queue.append(source)
    return distance
