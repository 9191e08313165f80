"""Translator oracle test: our automata vs Debian's lbt vs direct lasso semantics.

300 seeded random formulas over 3–4 propositions plus the 55 Dwyer specification
patterns, each checked on 60 seeded random lasso words. For every word the direct
semantics (planners.ltl.semantics, independent of the translator) is the reference;
our automaton must agree on every word, and so must lbt's generalized Büchi automaton
whenever lbt produced one. An lbt crash, timeout or blow-up means that formula has one
oracle fewer — it is counted and reported, never counted as a pass for lbt.
"""

from __future__ import annotations

import random
import shutil

import pytest

from ltlswarm.planners.ltl import holds_on_lasso, parse, translate
from ltlswarm.planners.ltl.patterns import DAC_PATTERNS
from ltlswarm.planners.ltl.random_formulas import random_formulas, random_lasso
from ltlswarm.planners.ltl.syntax import Formula
from ltlswarm.tools.lbt_oracle import LbtFailure, run_lbt

WORDS_PER_FORMULA = 60
BATCHES = 8
LBT_FAILURES: list[str] = []

needs_lbt = pytest.mark.skipif(shutil.which("lbt") is None,
                               reason="Debian's lbt is not installed (tools/bootstrap.sh)")


def _formulas() -> list[Formula]:
    return random_formulas(300, seed=2026) + [parse(text) for text in DAC_PATTERNS]


def _check(formula: Formula, seed: int) -> tuple[int, str | None]:
    """Compare on random lassos; return (lbt comparisons made, lbt failure or None)."""
    ours = translate(formula)
    try:
        theirs = run_lbt(formula, timeout=10.0, state_cap=5000)
        failure = None
    except LbtFailure as error:
        theirs, failure = None, f"{formula}: {error}"
    rng = random.Random(seed)
    alphabet = sorted(formula.propositions() | {"a"})
    compared = 0
    for _ in range(WORDS_PER_FORMULA):
        prefix, cycle = random_lasso(rng, alphabet)
        truth = holds_on_lasso(formula, prefix, cycle)
        assert ours.accepts_lasso(prefix, cycle) == truth, (
            f"our automaton disagrees with the semantics on {formula} "
            f"prefix={prefix} cycle={cycle} (truth {truth})")
        if theirs is not None:
            assert theirs.accepts_lasso(prefix, cycle) == truth, (
                f"lbt disagrees with the semantics on {formula} prefix={prefix} cycle={cycle}")
            compared += 1
    return compared, failure


@needs_lbt
@pytest.mark.parametrize("batch", range(BATCHES))
def test_three_way_agreement_on_random_lassos(batch: int) -> None:
    """Our automaton, lbt's automaton and the direct semantics agree on every lasso word."""
    formulas = _formulas()
    chunk = formulas[batch::BATCHES]
    compared = 0
    for index, formula in enumerate(chunk):
        count, failure = _check(formula, seed=batch * 10_000 + index)
        compared += count
        if failure:
            LBT_FAILURES.append(failure)
    # lbt crashes on roughly one formula in 150; far more would mean a broken adapter
    assert compared >= WORDS_PER_FORMULA * (len(chunk) - 3)


def test_formula_set_is_large_enough() -> None:
    """At least 300 random formulas, each over 3-4 propositions, plus all 55 patterns."""
    formulas = _formulas()
    assert len(formulas) >= 355
    sizes = [len(f.propositions()) for f in formulas[:300]]
    assert set(sizes) == {3, 4} and sizes.count(4) >= 40


def test_semantics_oracle_on_hand_checked_words() -> None:
    """The direct semantics itself gives textbook answers on small lassos."""
    a, b, empty = frozenset("a"), frozenset("b"), frozenset[str]()
    assert holds_on_lasso(parse("G F a"), [], [a, empty])
    assert not holds_on_lasso(parse("F G a"), [], [a, empty])
    assert holds_on_lasso(parse("F G a"), [empty, empty], [a])
    assert holds_on_lasso(parse("a U b"), [a, a], [b])
    assert not holds_on_lasso(parse("a U b"), [a], [a])
    assert holds_on_lasso(parse("a W b"), [a], [a])
    assert holds_on_lasso(parse("a R b"), [], [b])
    assert not holds_on_lasso(parse("a M b"), [], [b])
    assert holds_on_lasso(parse("X b"), [a], [b])
    assert holds_on_lasso(parse("G(a -> X b)"), [a, b], [empty])
    assert not holds_on_lasso(parse("G(a -> X b)"), [a], [empty])


def test_lbt_adapter_parses_a_known_automaton() -> None:
    """The lbt output reader handles lbt's documented format (no lbt needed)."""
    from ltlswarm.tools.lbt_oracle import parse_lbt_output

    text = "2 1\n0 1 -1\n1 p0\n-1\n1 0 0 -1\n1 t\n-1\n"  # F p0
    automaton = parse_lbt_output(text, {"a": "p0"}, state_cap=10)
    assert automaton.accepts_lasso([], [frozenset("a")])
    assert not automaton.accepts_lasso([], [frozenset()])
    with pytest.raises(LbtFailure):
        parse_lbt_output("2 1\n0 1 -1\n", {"a": "p0"}, state_cap=10)
    with pytest.raises(LbtFailure, match="cap"):
        parse_lbt_output(text, {"a": "p0"}, state_cap=1)


@needs_lbt
def test_lbt_failures_are_reported_and_rare(capsys: pytest.CaptureFixture[str]) -> None:
    """Report the formulas that lost the lbt oracle (after the batches); at most 5%."""
    with capsys.disabled():
        print(f"\nlbt failed on {len(LBT_FAILURES)} of {len(_formulas())} formula(s)")
        for failure in LBT_FAILURES:
            print("  ", failure)
    assert len(LBT_FAILURES) <= 0.05 * len(_formulas())


def test_lbt_crash_and_hang_are_failures_not_passes(tmp_path) -> None:
    """A segfaulting or hanging lbt raises LbtFailure (one oracle fewer), never an automaton."""
    crashing = tmp_path / "lbt-crash"
    crashing.write_text("#!/bin/sh\nkill -SEGV $$\n")
    crashing.chmod(0o755)
    with pytest.raises(LbtFailure, match="signal 11"):
        run_lbt(parse("G a"), binary=str(crashing))
    hanging = tmp_path / "lbt-hang"
    hanging.write_text("#!/bin/sh\nexec sleep 30\n")
    hanging.chmod(0o755)
    with pytest.raises(LbtFailure, match="timed out"):
        run_lbt(parse("G a"), timeout=0.5, binary=str(hanging))
    garbage = tmp_path / "lbt-garbage"
    garbage.write_text("#!/bin/sh\necho 'not an automaton'\n")
    garbage.chmod(0o755)
    with pytest.raises(LbtFailure, match="unreadable"):
        run_lbt(parse("G a"), binary=str(garbage))
