"""Property tests (hypothesis): translation, negation and rewriting against the semantics."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.planners.ltl import holds_on_lasso, parse, translate
from ltlswarm.planners.ltl.rewrite import normalize, to_nnf
from ltlswarm.planners.ltl.syntax import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
    Formula,
    Globally,
    Implies,
    Next,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
)

PROPS = ["a", "b", "c"]

leaves = st.one_of(st.sampled_from([Prop(p) for p in PROPS]), st.sampled_from([TRUE, FALSE]))
formulas: st.SearchStrategy[Formula] = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.builds(lambda k, f: k(f), st.sampled_from([Not, Next, Finally, Globally]), inner),
        st.builds(lambda k, f, g: k(f, g),
                  st.sampled_from([And, Or, Implies, Equiv, Until, Release, WeakUntil,
                                   StrongRelease]), inner, inner),
    ),
    max_leaves=10,
)
letters = st.frozensets(st.sampled_from(PROPS))
lassos = st.tuples(st.lists(letters, max_size=4), st.lists(letters, min_size=1, max_size=4))


@settings(max_examples=150, deadline=None)
@given(formulas, st.lists(lassos, min_size=5, max_size=5))
def test_translation_matches_semantics(formula: Formula, words: list) -> None:
    """translate(f) accepts exactly the lassos on which f holds."""
    automaton = translate(formula)
    for prefix, cycle in words:
        assert automaton.accepts_lasso(prefix, cycle) == holds_on_lasso(formula, prefix, cycle)


@settings(max_examples=100, deadline=None)
@given(formulas, lassos)
def test_formula_and_negation_split_every_word(formula: Formula, word: tuple) -> None:
    """Exactly one of translate(f), translate(!f) accepts each lasso."""
    prefix, cycle = word
    assert translate(formula).accepts_lasso(prefix, cycle) != translate(
        Not(formula)).accepts_lasso(prefix, cycle)


@settings(max_examples=200, deadline=None)
@given(formulas, st.lists(lassos, min_size=5, max_size=5))
def test_rewriting_preserves_semantics(formula: Formula, words: list) -> None:
    """NNF and simplification are equivalences (checked by the direct semantics)."""
    for rewritten in (to_nnf(formula), normalize(formula)):
        for prefix, cycle in words:
            assert holds_on_lasso(rewritten, prefix, cycle) == holds_on_lasso(
                formula, prefix, cycle)


@settings(max_examples=200, deadline=None)
@given(formulas)
def test_printing_round_trips(formula: Formula) -> None:
    """parse(str(f)) == f for generated formulas."""
    assert parse(str(formula)) == formula


@settings(max_examples=150, deadline=None)
@given(formulas, st.lists(letters, max_size=4), st.lists(lassos, min_size=8, max_size=8))
def test_violated_means_no_continuation_satisfies(formula: Formula, prefix: list,
                                                  continuations: list) -> None:
    """If the monitor says violated after a prefix, no continuation of it satisfies f."""
    from ltlswarm.planners.ltl import MissionAutomata

    mission = MissionAutomata.from_formula(formula)
    if not mission.is_violated(mission.run(prefix)):
        return
    for more, cycle in continuations:
        assert not holds_on_lasso(formula, list(prefix) + list(more), cycle)


@settings(max_examples=100, deadline=None)
@given(st.lists(formulas, min_size=1, max_size=3))
def test_rposet_relations_stay_within_the_tasks(parts: list) -> None:
    """rposet never fails and relates only tasks, never a task to itself."""
    from ltlswarm.planners.ltl import MissionAutomata, rposet
    from ltlswarm.planners.ltl.syntax import conjunction

    mission = MissionAutomata.from_formula(conjunction(parts))
    poset = rposet(mission)
    for a, b in poset.precedence | poset.exclusion:
        assert a in poset.tasks and b in poset.tasks and a != b


co_safe: st.SearchStrategy[Formula] = st.recursive(
    st.one_of(st.sampled_from([Prop(p) for p in PROPS]),
              st.sampled_from([Not(Prop(p)) for p in PROPS])),
    lambda inner: st.one_of(
        st.builds(lambda k, f: k(f), st.sampled_from([Next, Finally]), inner),
        st.builds(lambda k, f, g: k(f, g), st.sampled_from([And, Or, Until]), inner, inner),
    ),
    max_leaves=8,
)


@settings(max_examples=150, deadline=None)
@given(co_safe, st.lists(letters, max_size=5), st.lists(lassos, min_size=6, max_size=6))
def test_finite_acceptance_of_co_safe_formulas_is_a_good_prefix(
        formula: Formula, word: list, continuations: list) -> None:
    """For co-safe f, accepts_finite(w) means every continuation of w satisfies f."""
    if not translate(formula).accepts_finite(word):
        return
    for more, cycle in continuations:
        assert holds_on_lasso(formula, list(word) + list(more), cycle)
