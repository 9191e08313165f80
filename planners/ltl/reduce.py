"""Automaton reductions shared by the translator and the product.

The automata here are plain dictionaries `state -> [(guard mask, target, tag)]`, where
`tag` is the frozenset of acceptance-set indices of a transition (generalized, before
degeneralization) or `None` (state-based, after). Reductions keep the language:

- `prune_useless`: drop states from which no accepting cycle is reachable;
- `merge_bisimilar`: quotient by the coarsest bisimulation that respects state colour
  (accepting or not) and transition tags, with guards to the same class or-ed together;
- `degeneralize`: generalized transition-based acceptance to state-based Büchi, with
  one counter per strongly connected component restricted to the sets that matter there.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable
from typing import Any

from ltlswarm.planners.ltl.buchi import strongly_connected

Transitions = dict[Any, list[tuple[int, Any, Any]]]  # state -> [(mask, target, tag)]


def merge_parallel(transitions: Transitions) -> Transitions:
    """Or together the guards of transitions with the same source, target and tag."""
    result: Transitions = {}
    for source, items in transitions.items():
        combined: dict[tuple, int] = {}
        for mask, target, tag in items:
            combined[(target, tag)] = combined.get((target, tag), 0) | mask
        result[source] = [(mask, target, tag) for (target, tag), mask in combined.items() if mask]
    return result


def _components(transitions: Transitions) -> list[set]:
    graph = {s: [t for _, t, _ in items] for s, items in transitions.items()}
    return strongly_connected(graph)


def accepting_components(transitions: Transitions, set_count: int,
                         accepting: Callable[[Hashable], bool] | None = None) -> list[set]:
    """SCCs with an accepting cycle (generalized tags, or state colours if given)."""
    result = []
    for component in _components(transitions):
        internal = [
            tag for s in component for _, t, tag in transitions[s] if t in component
        ]
        if not internal:
            continue
        if accepting is not None:
            if any(accepting(s) for s in component):
                result.append(component)
            continue
        met: set[int] = set()
        for tag in internal:
            met |= tag
        if len(met) >= set_count:
            result.append(component)
    return result


def prune_useless(transitions: Transitions, initial: Hashable, set_count: int,
                  accepting: Callable[[Hashable], bool] | None = None) -> Transitions:
    """Keep only states reachable from `initial` that can reach an accepting cycle."""
    reachable = {initial}
    queue = deque([initial])
    while queue:
        node = queue.popleft()
        for _, target, _ in transitions[node]:
            if target not in reachable:
                reachable.add(target)
                queue.append(target)
    sub = {s: transitions[s] for s in reachable}
    live: set = set()
    for component in accepting_components(sub, set_count, accepting):
        live |= component
    reverse: dict = {s: [] for s in sub}
    for source, items in sub.items():
        for _, target, _ in items:
            reverse[target].append(source)
    queue = deque(live)
    while queue:
        node = queue.popleft()
        for source in reverse[node]:
            if source not in live:
                live.add(source)
                queue.append(source)
    return {s: [(m, t, g) for m, t, g in sub[s] if t in live] for s in sub if s in live}


def merge_bisimilar(transitions: Transitions, colour: Callable[[Hashable], Hashable]
                    ) -> dict[Hashable, Hashable]:
    """Map every state to a representative of its bisimulation class."""
    states = list(transitions)
    block = {s: colour(s) for s in states}
    block_count = len(set(block.values()))
    while True:
        signatures = {}
        for s in states:
            combined: dict[tuple, int] = {}
            for mask, target, tag in transitions[s]:
                key = (block[target], tag)
                combined[key] = combined.get(key, 0) | mask
            signatures[s] = (block[s], frozenset(combined.items()))
        numbering: dict = {}
        block = {s: numbering.setdefault(signatures[s], len(numbering)) for s in states}
        if len(numbering) == block_count:
            break
        block_count = len(numbering)
    representative: dict = {}
    chosen: dict = {}
    for s in states:
        representative[s] = chosen.setdefault(block[s], s)
    return representative


def quotient(transitions: Transitions, representative: dict) -> Transitions:
    """The automaton with every state replaced by its representative."""
    result: Transitions = {}
    for source, items in transitions.items():
        if representative[source] != source:
            continue
        result[source] = [(m, representative[t], g) for m, t, g in items]
    return merge_parallel(result)


def _full_transitions_suffice(transitions: Transitions, component: set,
                              relevant: list[int]) -> bool:
    """Whether every accepting cycle of `component` takes a transition meeting all sets.

    Then "a transition that postpones nothing" is an equivalent single acceptance set:
    removing those transitions must leave no cycle that still meets every set.
    """
    wanted = set(relevant)
    rest: Transitions = {
        s: [(m, t, g) for m, t, g in transitions[s] if t in component and not wanted <= g]
        for s in component
    }
    for sub in _components(rest):
        met: set[int] = set()
        for s in sub:
            for _, t, tag in rest[s]:
                if t in sub:
                    met |= tag
        if wanted <= met:
            return False
    return True


def degeneralize(transitions: Transitions, initial: Hashable, set_count: int
                 ) -> tuple[Transitions, Hashable, set]:
    """Generalized transition-based to state-based Büchi: (transitions, initial, accepting).

    Per SCC, only the acceptance sets that occur on some but not all internal
    transitions matter. If every accepting cycle of the SCC takes a transition meeting
    all of them, one bit suffices: the accepting copy is entered exactly by transitions
    that postpone nothing (so an accepting state means "no obligation left open", which
    is what monitoring wants). Otherwise a counter advances through consecutive sets met
    on a transition; the copy where it completes is accepting. The initial state starts
    in the accepting copy (it behaves like counter 0 and is visited once); a transition
    into another SCC enters the accepting copy only if it postpones nothing there.
    """
    component_of: dict = {}
    relevant: dict[int, list[int]] = {}
    single_bit: dict[int, bool] = {}
    accepting_component: dict[int, bool] = {}
    for number, component in enumerate(_components(transitions)):
        for s in component:
            component_of[s] = number
        tags = [tag for s in component for _, t, tag in transitions[s] if t in component]
        met: set[int] = set().union(*tags) if tags else set()
        accepting_component[number] = bool(tags) and len(met) >= set_count
        everywhere = set(range(set_count)).intersection(*tags) if tags else set()
        relevant[number] = sorted(met - everywhere)
        single_bit[number] = bool(relevant[number]) and accepting_component[number] and (
            _full_transitions_suffice(transitions, component, relevant[number]))

    def levels(state: Hashable) -> int:
        number = component_of[state]
        return 1 if single_bit[number] else len(relevant[number])

    def advance(state: Hashable, level: int, tag: frozenset) -> int:
        number = component_of[state]
        order = relevant[number]
        if set(order) <= tag:
            return levels(state)
        if single_bit[number]:
            return 0
        position = 0 if level == len(order) else level
        while position < len(order) and order[position] in tag:
            position += 1
        return position

    def is_accepting(node: tuple) -> bool:
        state, level = node
        return accepting_component[component_of[state]] and level == levels(state)

    start = (initial, levels(initial))
    result: Transitions = {}
    queue = deque([start])
    seen = {start}
    while queue:
        node = queue.popleft()
        state, level = node
        items: list[tuple[int, Any, Any]] = []
        for mask, target, tag in transitions[state]:
            if component_of[target] != component_of[state]:
                full = set(relevant[component_of[target]]) <= tag
                nxt = (target, levels(target) if full else 0)
            else:
                nxt = (target, advance(state, level, tag))
            items.append((mask, nxt, None))
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
        result[node] = items
    accepting = {node for node in result if is_accepting(node)}
    return merge_parallel(result), start, accepting
