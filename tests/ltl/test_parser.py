"""Parser: operator syntax, precedence, round trips and errors with column and expectation."""

from __future__ import annotations

import random

import pytest

from ltlswarm.planners.ltl import LtlSyntaxError, parse
from ltlswarm.planners.ltl.parser import is_proposition_name
from ltlswarm.planners.ltl.patterns import DAC_PATTERNS
from ltlswarm.planners.ltl.random_formulas import random_formula
from ltlswarm.planners.ltl.syntax import (
    And,
    Equiv,
    Finally,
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

a, b, c = Prop("a"), Prop("b"), Prop("c")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a & b | c", Or(And(a, b), c)),
        ("a | b & c", Or(a, And(b, c))),
        ("a -> b -> c", Implies(a, Implies(b, c))),
        ("a <-> b -> c", Equiv(a, Implies(b, c))),
        ("a U b U c", Until(a, Until(b, c))),
        ("a & b U c", And(a, Until(b, c))),
        ("!a U b", Until(Not(a), b)),
        ("G F a", Globally(Finally(a))),
        ("GFa", Globally(Finally(a))),
        ("[]<>a", Globally(Finally(a))),
        ("X X a", Next(Next(a))),
        ("a V b", Release(a, b)),
        ("a R b", Release(a, b)),
        ("a W b", WeakUntil(a, b)),
        ("a M b", StrongRelease(a, b)),
        ("~a && b || c", Or(And(Not(a), b), c)),
        ("a => b <=> c", Equiv(Implies(a, b), c)),
        ("a /\\ b \\/ c", Or(And(a, b), c)),
        ("(a)", a),
    ],
)
def test_operators_and_precedence(text: str, expected: object) -> None:
    """Each operator spelling parses to the intended tree, binding as in Spot."""
    assert parse(text) == expected


def test_propositions_with_digits_and_underscores() -> None:
    """Names like h2s, insp_1 and htlf are propositions; true/false/1/0 are constants."""
    formula = parse("h2s & insp_1 -> F htlf | true & !0")
    assert formula.propositions() == {"h2s", "insp_1", "htlf"}


def test_uppercase_identifiers_other_than_operators_are_propositions() -> None:
    """`Tank` is a proposition; `GF` is G F."""
    assert parse("G Tank") == Globally(Prop("Tank"))


def test_str_reparses_to_the_same_tree_for_random_formulas() -> None:
    """str(formula) is re-parseable: 500 random formulas round-trip exactly."""
    rng = random.Random(7)
    for _ in range(500):
        formula = random_formula(rng, ["a", "b", "c", "h2s"], rng.randint(0, 12))
        assert parse(str(formula)) == formula


def test_pattern_formulas_round_trip() -> None:
    """Every Dwyer pattern formula survives parse(str(parse(text)))."""
    for text in DAC_PATTERNS:
        formula = parse(text)
        assert parse(str(formula)) == formula


@pytest.mark.parametrize(
    ("text", "column", "expected_fragment"),
    [
        ("a U (b", 7, "')'"),
        ("a &", 4, "a proposition"),
        ("", 1, "a formula"),
        ("a b", 3, "binary operator"),
        ("F (a | ) ", 8, "a proposition"),
        ("a # b", 3, "a proposition, operator"),
        ("()", 2, "a formula inside"),
        ("a & )", 5, "a proposition"),
        ("G F", 4, "a proposition"),
    ],
)
def test_errors_name_column_and_expectation(text: str, column: int,
                                            expected_fragment: str) -> None:
    """Unparsable input raises LtlSyntaxError with the 1-based column and what fits there."""
    with pytest.raises(LtlSyntaxError) as info:
        parse(text)
    assert info.value.column == column
    assert expected_fragment in info.value.expected
    assert f"column {column}" in str(info.value)


def test_syntax_error_is_a_value_error() -> None:
    """Callers catching ValueError also catch syntax errors."""
    with pytest.raises(ValueError):
        parse("a U")


def test_hostile_nesting_is_rejected_not_a_crash() -> None:
    """Thousands of nested parentheses or a 3000-term chain give a clear error."""
    with pytest.raises(LtlSyntaxError, match="nested"):
        parse("(" * 5000 + "a" + ")" * 5000)
    with pytest.raises(LtlSyntaxError, match="deep"):
        parse("a" + " & a" * 3000)


def test_non_string_input_is_a_type_error() -> None:
    """parse() refuses bytes and None with a TypeError naming the type."""
    with pytest.raises(TypeError, match="bytes"):
        parse(b"a")  # type: ignore[arg-type]


def _parses_as_itself(name: str) -> bool:
    try:
        return parse(name) == Prop(name)
    except LtlSyntaxError:
        return False


def test_proposition_names_are_exactly_what_the_parser_reads_as_one() -> None:
    """is_proposition_name(n) iff parse(n) is Prop(n): glued operators, keywords, junk."""
    fixed = ["tp", "h2s", "insp_1", "Tank", "_x", "Fire", "Gas", "Xray", "G", "V", "U", "M",
             "true", "false", "1", "0", "a b", "3x", "", "FG", "Fa", "F_a", "x1", "h-2", "a&b"]
    rng = random.Random(11)
    alphabet = "aFGXUVtrue_19 -&"
    drawn = ["".join(rng.choice(alphabet) for _ in range(rng.randint(1, 5))) for _ in range(800)]
    for name in fixed + drawn:
        assert is_proposition_name(name) == _parses_as_itself(name), name
    assert is_proposition_name("Tank") and not is_proposition_name("Fire")
