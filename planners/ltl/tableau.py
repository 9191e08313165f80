"""On-the-fly tableau: LTL (in NNF) to a transition-based generalized Büchi automaton.

This is the Couvreur/LTL2AUT style construction: a state is a set of obligations
(formulas that must hold from now on); expanding a state gives its *terms*, each a
propositional condition (a guard truth table) for the current letter, the obligations
for the next position, and the eventualities (`U`/`F` subformulas) that the term
postpones. A transition is in the acceptance set of eventuality `u` unless it postpones
`u`; a run is accepting when it meets every set infinitely often. Terms that another
term makes redundant (weaker guard, more obligations, more postponed eventualities)
are dropped during expansion, which is what keeps the automata small.
"""

from __future__ import annotations

from dataclasses import dataclass

from ltlswarm.planners.ltl.guard import full_mask, variable_mask
from ltlswarm.planners.ltl.implication import implies, without_implied
from ltlswarm.planners.ltl.syntax import And as AndNode
from ltlswarm.planners.ltl.syntax import (
    Constant,
    Finally,
    Formula,
    Globally,
    Next,
    Not,
    Or,
    Prop,
    Release,
    Until,
)

Obligations = frozenset[Formula]


@dataclass(frozen=True, slots=True)
class Term:
    """One way to satisfy a set of obligations at the current position."""

    mask: int
    next: Obligations
    postponed: Obligations


@dataclass
class Tgba:
    """Transition-based generalized Büchi automaton built by the tableau."""

    variables: tuple[str, ...]
    initial: int
    # state -> list of (guard mask, target, acceptance-set indices)
    transitions: dict[int, list[tuple[int, int, frozenset[int]]]]
    acceptance_count: int
    labels: dict[int, Obligations]


WORK_PER_STATE = 200  # term combinations allowed per permitted state (bounds the time)
EDGES_PER_STATE = 64  # transitions allowed per permitted state
MASK_BIT_BUDGET = 1 << 31  # total truth-table bits of all transitions (bounds the memory)
PRUNE_LIMIT = 1000  # term lists longer than this skip the (quadratic) subsumption pass


class TableauLimit(RuntimeError):
    """The tableau grew beyond its state limit."""


class _Expander:
    def __init__(self, variables: tuple[str, ...], work_limit: int) -> None:
        self.work = 0
        self.work_limit = work_limit
        self.variables = variables
        self.count = len(variables)
        self.everything = full_mask(self.count)
        self.memo: dict[Formula, list[Term]] = {}

    def literal(self, name: str, positive: bool) -> int:
        mask = variable_mask(self.variables.index(name), self.count)
        return mask if positive else self.everything ^ mask

    def terms(self, f: Formula) -> list[Term]:
        cached = self.memo.get(f)
        if cached is None:
            cached = _prune(self._terms(f))
            self.memo[f] = cached
        return cached

    def _terms(self, f: Formula) -> list[Term]:
        empty: Obligations = frozenset()
        if isinstance(f, Constant):
            return [Term(self.everything, empty, empty)] if f.value else []
        if isinstance(f, Prop):
            return [Term(self.literal(f.name, True), empty, empty)]
        if isinstance(f, Not):
            assert isinstance(f.operand, Prop), "tableau needs negation normal form"
            return [Term(self.literal(f.operand.name, False), empty, empty)]
        if isinstance(f, AndNode):
            return self.product(self.terms(f.left), self.terms(f.right))
        if isinstance(f, Or):
            return self.terms(f.left) + self.terms(f.right)
        if isinstance(f, Next):
            return [Term(self.everything, frozenset([f.operand]), empty)]
        if isinstance(f, Finally):
            postpone = Term(self.everything, frozenset([f]), frozenset([f]))
            return [*self.terms(f.operand), postpone]
        if isinstance(f, Globally):
            again = [Term(self.everything, frozenset([f]), empty)]
            return self.product(self.terms(f.operand), again)
        if isinstance(f, Until):
            waiting = [Term(self.everything, frozenset([f]), frozenset([f]))]
            return self.terms(f.right) + self.product(self.terms(f.left), waiting)
        if isinstance(f, Release):
            again = [Term(self.everything, frozenset([f]), empty)]
            both = self.product(self.terms(f.left), self.terms(f.right))
            return both + self.product(self.terms(f.right), again)
        raise TypeError(f"tableau needs negation normal form, got {type(f).__name__}")

    def product(self, left: list[Term], right: list[Term]) -> list[Term]:
        self.work += len(left) * len(right)
        if self.work > self.work_limit:
            raise TableauLimit(f"tableau work exceeds {self.work_limit} term combinations")
        result = []
        for a in left:
            for b in right:
                mask = a.mask & b.mask
                if mask:
                    result.append(Term(mask, a.next | b.next, a.postponed | b.postponed))
        return _prune(result)

    def state_terms(self, obligations: Obligations) -> list[Term]:
        terms = [Term(self.everything, frozenset(), frozenset())]
        for formula in sorted(obligations, key=str):
            terms = self.product(terms, self.terms(formula))
            if not terms:
                break
        reduced = [Term(t.mask, without_implied(t.next), t.postponed) for t in terms]
        return _prune(reduced, by_implication=True)


def _prune(terms: list[Term], by_implication: bool = False) -> list[Term]:
    """Merge terms with equal obligations and drop terms another term subsumes."""
    merged: dict[tuple[Obligations, Obligations], int] = {}
    for term in terms:
        key = (term.next, term.postponed)
        merged[key] = merged.get(key, 0) | term.mask
    items = [Term(mask, nxt, post) for (nxt, post), mask in merged.items()]
    if len(items) > PRUNE_LIMIT:  # subsumption is an optimisation; skip it when quadratic
        return items
    items.sort(key=lambda t: (len(t.next), len(t.postponed)))
    kept: list[Term] = []
    for term in items:
        if not any(_subsumes(other, term, by_implication) for other in kept):
            kept.append(term)
    return kept


def _subsumes(strong: Term, weak: Term, by_implication: bool = False) -> bool:
    # cheap set tests before the truth-table test (tables can be 2^20 bits)
    if not strong.postponed <= weak.postponed:
        return False
    if strong.next <= weak.next:
        return strong.mask & weak.mask == weak.mask
    if not by_implication or strong.mask & weak.mask != weak.mask:
        return False
    return all(any(implies(w, s) for w in weak.next) for s in strong.next)


def build_tgba(formula: Formula, variables: tuple[str, ...], state_limit: int) -> Tgba:
    """The TGBA of an NNF `formula` over `variables`; raise TableauLimit past the limit."""
    table_bits = 1 << len(variables)
    expander = _Expander(variables, work_limit=min(WORK_PER_STATE * state_limit,
                                                   MASK_BIT_BUDGET // table_bits))
    edge_limit = min(EDGES_PER_STATE * state_limit, MASK_BIT_BUDGET // table_bits)
    edge_count = 0
    ids: dict[Obligations, int] = {}
    labels: dict[int, Obligations] = {}
    eventualities: dict[Formula, int] = {}
    start: Obligations = frozenset([formula])
    ids[start] = 0
    labels[0] = start
    frontier = [start]
    raw: dict[int, list[tuple[int, Obligations, Obligations]]] = {}
    while frontier:
        state = frontier.pop()
        source = ids[state]
        raw[source] = []
        terms = expander.state_terms(state)
        edge_count += len(terms)
        if edge_count > edge_limit:
            raise TableauLimit(f"tableau exceeds {edge_limit} transitions")
        for term in terms:
            if term.next not in ids:
                if len(ids) >= state_limit:
                    raise TableauLimit(f"tableau exceeds {state_limit} states")
                ids[term.next] = len(ids)
                labels[ids[term.next]] = term.next
                frontier.append(term.next)
            raw[source].append((term.mask, term.next, term.postponed))
            for event in term.postponed:
                eventualities.setdefault(event, len(eventualities))
    # Number the eventualities outermost first: a degeneralization counter then waits
    # for inner promises (made when outer ones are fulfilled) last, so its accepting
    # copy is seldom reached while an obligation is still open.
    ordered = sorted(eventualities, key=lambda e: (-e.size(), str(e)))
    eventualities = {e: i for i, e in enumerate(ordered)}
    count = len(eventualities)
    everything_sets = frozenset(range(count))
    transitions: dict[int, list[tuple[int, int, frozenset[int]]]] = {}
    for source, items in raw.items():
        transitions[source] = [
            (mask, ids[nxt], everything_sets - {eventualities[e] for e in postponed})
            for mask, nxt, postponed in items
        ]
    return Tgba(variables, 0, transitions, count, labels)
