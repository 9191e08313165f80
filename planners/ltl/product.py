"""The explicit synchronous product of several state-based Büchi automata, bounded.

The product runs all automata in lock step over the union of their propositions. Its
acceptance is generalized (automaton i's accepting states form set i); it is then
degeneralized and reduced like a translated formula. Exceeding `state_limit` (product
states, or product edges beyond 64 per allowed state or beyond a memory budget for
their truth tables) raises `ProductTooLarge` at once.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from ltlswarm.planners.ltl.buchi import Buchi
from ltlswarm.planners.ltl.guard import MAX_VARIABLES, Guard, full_mask, variable_mask
from ltlswarm.planners.ltl.reduce import Transitions, degeneralize, merge_parallel, prune_useless
from ltlswarm.planners.ltl.tableau import EDGES_PER_STATE, MASK_BIT_BUDGET
from ltlswarm.planners.ltl.translate import reduce_state_based


class ProductTooLarge(RuntimeError):
    """The explicit product would exceed its state limit."""


def lift(guard: Guard, variables: tuple[str, ...]) -> int:
    """The truth table of `guard` over the larger variable tuple `variables`."""
    count = len(variables)
    everything = full_mask(count)
    if guard.is_true():
        return everything
    result = 0
    for cube in guard.cubes():
        mask = everything
        for name, positive in cube:
            literal = variable_mask(variables.index(name), count)
            mask &= literal if positive else everything ^ literal
        result |= mask
    return result


def product_of(automata: Sequence[Buchi], state_limit: int) -> Buchi:
    """The product automaton of `automata`; raise ProductTooLarge past `state_limit`."""
    variables = tuple(sorted({p for a in automata for p in a.propositions}))
    if len(variables) > MAX_VARIABLES:
        raise ProductTooLarge(f"{len(variables)} propositions (at most {MAX_VARIABLES})")
    lifted = [
        {s: [(lift(e.guard, variables), e.target) for e in a.outgoing(s)] for s in a.states}
        for a in automata
    ]
    edge_budget = min(EDGES_PER_STATE * state_limit, MASK_BIT_BUDGET >> len(variables))
    starts = _initial_tuples(automata)
    seen = set(starts)
    if len(seen) > state_limit:
        raise ProductTooLarge(f"product exceeds {state_limit} states (initial states alone)")
    transitions: Transitions = {}
    queue = deque(starts)
    edge_count = 0
    while queue:
        node = queue.popleft()
        tag = frozenset(i for i, a in enumerate(automata) if node[i] in a.accepting)
        combined: list[tuple[int, tuple[int, ...]]] = [(full_mask(len(variables)), ())]
        for i, table in enumerate(lifted):
            combined = [
                (mask & m, (*targets, t))
                for mask, targets in combined
                for m, t in table[node[i]]
                if mask & m
            ]
        edge_count += len(combined)
        if edge_count > edge_budget:
            raise ProductTooLarge(
                f"product exceeds {edge_budget} edges (state limit {state_limit})")
        transitions[node] = [(mask, targets, tag) for mask, targets in combined]
        for _, targets in combined:
            if targets not in seen:
                if len(seen) >= state_limit:
                    raise ProductTooLarge(f"product exceeds {state_limit} states")
                seen.add(targets)
                queue.append(targets)
    root: tuple = starts[0]
    if len(starts) > 1:  # one fresh initial state with the edges of every initial tuple
        root = ("initial",)
        transitions[root] = [(m, t, frozenset()) for s in starts for m, t, _ in transitions[s]]
    return _finish(transitions, root, len(automata), variables, state_limit)


def _initial_tuples(automata: Sequence[Buchi]) -> list[tuple[int, ...]]:
    tuples: list[tuple[int, ...]] = [()]
    for a in automata:
        tuples = [(*t, s) for t in tuples for s in sorted(a.initial)]
    return tuples


def _finish(transitions: Transitions, root, set_count: int, variables: tuple[str, ...],
            state_limit: int) -> Buchi:
    transitions = merge_parallel(transitions)
    transitions = prune_useless(transitions, root, set_count)
    if root not in transitions:
        return Buchi((0,), frozenset([0]), frozenset(), (), variables)
    ba, initial, accepting = degeneralize(transitions, root, set_count)
    if len(ba) > state_limit:
        raise ProductTooLarge(f"degeneralized product exceeds {state_limit} states")
    return reduce_state_based(ba, initial, accepting, variables)
