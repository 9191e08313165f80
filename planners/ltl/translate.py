"""LTL to state-based Büchi automaton: the pipeline behind `translate`.

1. rewrite: negation normal form and simplification (`ltlswarm.planners.ltl.rewrite`);
2. on-the-fly tableau to a transition-based generalized Büchi automaton with term
   subsumption (`ltlswarm.planners.ltl.tableau`);
3. generalized reductions: drop states that cannot reach an accepting cycle, merge
   bisimilar states;
4. degeneralize per SCC to a state-based Büchi automaton (`ltlswarm.planners.ltl.reduce`);
5. state-based reductions again, then renumber states 0..n-1 breadth first.

The result is a `Buchi` (state-based, one acceptance set). A formula whose automaton has
no accepting run translates to a one-state automaton with no edges and no accepting state.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable

from ltlswarm.planners.ltl.buchi import Buchi, Edge, strongly_connected
from ltlswarm.planners.ltl.guard import MAX_VARIABLES, Guard
from ltlswarm.planners.ltl.parser import parse
from ltlswarm.planners.ltl.reduce import (
    Transitions,
    degeneralize,
    merge_bisimilar,
    merge_parallel,
    prune_useless,
    quotient,
)
from ltlswarm.planners.ltl.rewrite import normalize
from ltlswarm.planners.ltl.simulation import reduce_by_simulation
from ltlswarm.planners.ltl.syntax import Formula
from ltlswarm.planners.ltl.tableau import TableauLimit, build_tgba

DEFAULT_STATE_LIMIT = 20000
SIMULATION_LIMIT = 400  # direct simulation is quadratic; skip it on larger automata


class TranslationTooLarge(RuntimeError):
    """The automaton of a formula would exceed the state limit."""


def translate(formula: Formula | str, state_limit: int = DEFAULT_STATE_LIMIT) -> Buchi:
    """Translate an LTL formula (AST or text) into a state-based Büchi automaton."""
    if isinstance(formula, str):
        formula = parse(formula)
    variables = tuple(sorted(formula.propositions()))
    if len(variables) > MAX_VARIABLES:
        raise TranslationTooLarge(
            f"{len(variables)} propositions in one automaton (at most {MAX_VARIABLES}); "
            "decompose the formula into conjuncts")
    nnf = normalize(formula)
    try:
        tgba = build_tgba(nnf, variables, state_limit)
    except TableauLimit as error:
        raise TranslationTooLarge(f"{error} while translating {formula}") from None
    transitions: Transitions = merge_parallel(dict(tgba.transitions))
    count = tgba.acceptance_count
    transitions = prune_useless(transitions, tgba.initial, count)
    if tgba.initial not in transitions:
        return _empty(variables)
    representative = merge_bisimilar(transitions, lambda s: 0)
    transitions = quotient(transitions, representative)
    initial: Hashable = representative[tgba.initial]
    if len(transitions) <= SIMULATION_LIMIT:
        transitions, initial = reduce_by_simulation(transitions, initial, lambda q, r: True)
        transitions = prune_useless(transitions, initial, count)
    ba, initial, accepting = degeneralize(transitions, initial, count)
    return reduce_state_based(ba, initial, accepting, variables)


def reduce_state_based(transitions: Transitions, initial: Hashable, accepting: set,
                       variables: tuple[str, ...]) -> Buchi:
    """Prune and merge a state-based automaton, then renumber it into a `Buchi`."""
    transitions = prune_useless(transitions, initial, 1, lambda s: s in accepting)
    if initial not in transitions:
        return _empty(variables)
    # A state on no cycle is visited at most once: its acceptance is irrelevant, and
    # clearing it lets it merge with its non-accepting twins.
    accepting = accepting & on_some_cycle(transitions)
    representative = merge_bisimilar(transitions, lambda s: s in accepting)
    transitions = quotient(transitions, representative)
    initial = representative[initial]
    accepting = {representative[s] for s in accepting if s in representative}
    if len(transitions) <= SIMULATION_LIMIT:
        transitions, initial = reduce_by_simulation(
            transitions, initial, lambda q, r: q not in accepting or r in accepting)
        transitions = prune_useless(transitions, initial, 1, lambda s: s in accepting)
    return renumber(transitions, initial, accepting, variables)


def on_some_cycle(transitions: Transitions) -> set:
    """States that lie on a cycle (a non-trivial SCC or a self-loop)."""
    graph = {s: [t for _, t, _ in items] for s, items in transitions.items()}
    result: set = set()
    for component in strongly_connected(graph):
        node = next(iter(component))
        if len(component) > 1 or node in graph[node]:
            result |= component
    return result


def renumber(transitions: Transitions, initial: Hashable, accepting: set,
             variables: tuple[str, ...]) -> Buchi:
    """Number states breadth first from the initial state; build the `Buchi`."""
    number = {initial: 0}
    queue = deque([initial])
    order = [initial]
    while queue:
        node = queue.popleft()
        for _, target, _ in sorted(transitions[node], key=lambda item: -item[0]):
            if target not in number:
                number[target] = len(number)
                order.append(target)
                queue.append(target)
    edges = []
    for node in order:
        for mask, target, _ in sorted(transitions[node], key=lambda i: (number[i[1]], i[0])):
            edges.append(Edge(number[node], Guard(variables, mask), number[target]))
    return Buchi(
        states=tuple(range(len(order))),
        initial=frozenset([0]),
        accepting=frozenset(number[s] for s in order if s in accepting),
        edges=tuple(edges),
        propositions=variables,
    )


def clear_caches() -> None:
    """Forget memoized rewriting and implication results (for cold-start timings)."""
    from ltlswarm.planners.ltl.implication import has_eventuality, implies
    from ltlswarm.planners.ltl.rewrite import simplify, to_nnf

    for cached in (to_nnf, simplify, implies, has_eventuality):
        cached.cache_clear()


def _empty(variables: tuple[str, ...]) -> Buchi:
    return Buchi((0,), frozenset([0]), frozenset(), (), variables)
