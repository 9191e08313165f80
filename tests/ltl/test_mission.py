"""Mission automata: decomposition, S1 per conjunct, eq. S28 updates, distance, product."""

from __future__ import annotations

import math
import os
import random

import pytest

from ltlswarm.planners.ltl import (
    MissionAutomata,
    ProductTooLarge,
    TranslationTooLarge,
    decompose,
    holds_on_lasso,
    parse,
    translate,
)
from ltlswarm.planners.ltl.examples import paper_example
from ltlswarm.planners.ltl.random_formulas import random_formula, random_lasso
from ltlswarm.planners.ltl.syntax import conjunction

S1, S1_TASKS = paper_example().formula, paper_example().tasks


def test_decompose_splits_top_level_and_globally_conjunctions() -> None:
    """a & G(b & (c & G d)) & a -> [a, G b, G c, G d] (duplicates dropped)."""
    parts = decompose("a & G(b & (c & G d)) & a")
    assert [str(p) for p in parts] == ["a", "G b", "G c", "G d"]
    assert decompose("G(a | b)") == [parse("G(a | b)")]
    assert decompose("true") == [parse("true")]


def test_s1_decomposes_into_its_eight_conjuncts() -> None:
    """S1 becomes G F monitor plus the seven G(...) rules of the paper."""
    parts = decompose(S1)
    assert len(parts) == 8
    assert parts[0] == parse("G F monitor")
    assert parts[2] == parse("G((tp | poi) U (res & monitor))")
    assert parts[4] == parse("G(htlf -> (af U (insp & F(cover | cool) & F ext)))")


def test_s1_conjuncts_translate_into_small_automata() -> None:
    """Every S1 conjunct has 2-14 states, as ltl2ba's do (the issue's figure)."""
    mission = MissionAutomata.from_formula(S1)
    sizes = [len(a.states) for a in mission.automata]
    assert all(2 <= size <= 14 for size in sizes), sizes
    assert mission.propositions >= S1_TASKS


def test_mission_set_agrees_with_product_and_semantics() -> None:
    """For random 2-3 conjunct missions, the set, its explicit product and the semantics agree."""
    rng = random.Random(11)
    for _ in range(40):
        formula = conjunction([random_formula(rng, ["a", "b", "c"], rng.randint(1, 5))
                               for _ in range(rng.randint(2, 3))])
        mission = MissionAutomata.from_formula(formula)
        product = mission.product(5000)
        for _ in range(30):
            prefix, cycle = random_lasso(rng, ["a", "b", "c"])
            truth = holds_on_lasso(formula, prefix, cycle)
            assert mission.accepts_lasso(prefix, cycle) == truth, formula
            assert product.accepts_lasso(prefix, cycle) == truth, formula


def test_product_beyond_the_state_limit_raises_clearly() -> None:
    """S1's explicit product with a 300-state limit raises ProductTooLarge naming the limit."""
    mission = MissionAutomata.from_formula(S1)
    with pytest.raises(ProductTooLarge, match="300"):
        mission.product(state_limit=300)


def test_translation_limits_raise_instead_of_hanging() -> None:
    """A 40-proposition formula or a tiny tableau limit gives TranslationTooLarge."""
    wide = " & ".join(f"G(a{i} -> F b{i})" for i in range(20))
    with pytest.raises(TranslationTooLarge, match="propositions"):
        translate(wide)
    with pytest.raises(TranslationTooLarge, match="3 states"):
        translate("G(a -> F(b & F(c & F d)))", state_limit=3)
    assert len(MissionAutomata.from_formula(wide).automata) == 20
    eight = " & ".join(f"G(a{i} -> F b{i})" for i in range(8))
    with pytest.raises(TranslationTooLarge, match="tableau"):
        translate(eight)  # as one formula it explodes; bounded work, clear error
    assert len(MissionAutomata.from_formula(eight).automata) == 8


def test_s1_as_one_formula_hits_the_budget_with_a_clear_error() -> None:
    """Untranslatable in one piece (as for ltl2ba and lbt): TranslationTooLarge, not a hang."""
    with pytest.raises(TranslationTooLarge, match="tableau"):
        translate(S1)


def test_advance_is_eq_s28_and_distance_tracks_progress() -> None:
    """(a U b) & G F c: distances fall as b and c arrive; a letter with !a & !b violates."""
    mission = MissionAutomata.from_formula("(a U b) & G F c")
    start = mission.initial()
    assert mission.distance(start) > 0 and not mission.is_satisfied(start)
    after_a = mission.advance(start, "a")
    assert after_a == mission.advance(start, {"a"})
    done = mission.run(["a", {"b", "c"}])
    assert mission.is_satisfied(done) and mission.distance(done) == 0
    stuck = mission.advance(start, "c")
    assert mission.is_violated(stuck) and mission.distance(stuck) == math.inf


def test_distance_is_shortest_path_to_an_accepting_cycle() -> None:
    """X X X a needs three more transitions before its accepting sink."""
    automaton = translate("X X X a")
    assert automaton.min_distance(automaton.initial) == 4
    assert translate("false").min_distance(translate("false").initial) == math.inf


def test_co_safe_finite_traces() -> None:
    """F(a & F b) accepts the finite trace a;b but not b;a."""
    automaton = translate("F(a & F b)")
    assert automaton.accepts_finite([{"a"}, {"b"}])
    assert not automaton.accepts_finite([{"b"}, {"a"}])


def test_undefined_propositions_are_reported() -> None:
    """Propositions no task defines are named when the mission is loaded."""
    mission = MissionAutomata.from_formula(S1)
    known = set(S1_TASKS) | {"insp", "res", "monitor", "cut", "cool", "ext", "cover",
                             "ignite", "ads"}
    assert mission.undefined_propositions(known) == {"repair"}
    assert mission.undefined_propositions(mission.propositions) == set()


def test_undefined_propositions_are_logged_on_load() -> None:
    """from_formula(..., known=...) warns naming the undefined propositions."""
    from structlog.testing import capture_logs

    with capture_logs() as logs:
        MissionAutomata.from_formula("G(tp -> F rescue)", known={"tp"})
        MissionAutomata.from_formula("G(tp -> F tp)", known={"tp"})
    warnings = [e for e in logs if e["event"] == "ltl.undefined_propositions"]
    assert len(warnings) == 1 and warnings[0]["propositions"] == ["rescue"]


def test_lasso_needs_a_cycle() -> None:
    """An empty cycle is not a lasso word: ValueError, not a wrong answer."""
    with pytest.raises(ValueError, match="cycle"):
        translate("a").accepts_lasso([{"a"}], [])


PAPER = "/work/shared/seed/000_f041c44712e17247.txt"


@pytest.mark.skipif(not os.path.exists(PAPER), reason="paper text not present")
def test_s1_constant_is_the_papers_formula() -> None:
    """examples.S1 parses to the same tree as eq. (S1) converted from the paper's LaTeX."""
    import re
    from pathlib import Path

    text = Path(PAPER).read_text(encoding="utf-8")
    latex = text[text.index("\\phi = {}"):text.index("\\tag{S1}")]
    for old, new in [("\\phi = {}", ""), ("\\begin{aligned}", ""), ("\\end{aligned}", ""),
                     ("&", ""), ("\\square", "G "), ("\\Diamond", "F "), ("\\wedge", "&"),
                     ("\\vee", "|"), ("\\rightarrow", "->"), ("\\mathcal{U}", " U "),
                     ("\\Big(", "("), ("\\Big)", ")"), ("\\\\", " "), ("\\,", " ")]:
        latex = latex.replace(old, new)
    latex = re.sub(r"\\text\{([^}]*)\}", r"\1", latex)
    assert parse(latex) == parse(S1)
