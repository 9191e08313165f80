"""Bad input gets an explanation naming the task or constraint, never a timeout."""

from __future__ import annotations

from ltlswarm.planners.allocation.instance import Instance
from ltlswarm.planners.allocation.result import Explanation
from ltlswarm.planners.allocation.search import Allocator

from helpers.alloc_helpers import group, instance, task


def _explain(inst: Instance) -> tuple[Explanation, ...]:
    result = Allocator(inst).solve(budget=30.0)
    assert result.status == "infeasible"
    # answered by proof before any search, not by running out the budget (no clock asserted)
    assert result.stats.expansions == 0 and result.stats.exhausted
    return result.explanations


def test_task_no_group_can_do() -> None:
    """A task whose skills no group has is named, with what the closest group lacks."""
    (why,) = _explain(instance([("m", "F a")],
                               [task("a1", "a", skills=["fly", "swim"])],
                               [group("g1", ["fly"]), group("g2", [])]))
    assert why.kind == "no_capable_group" and why.subject == "a1"
    assert "swim" in why.message and "g1" in why.message


def test_mission_needs_a_proposition_no_task_provides() -> None:
    """F z with no task of z names the mission and the missing proposition."""
    (why,) = _explain(instance([("ok", "F a"), ("needs_z", "F a & F z")],
                               [task("a1", "a")], [group("g1")]))
    assert why.kind == "missing_propositions" and why.subject == "needs_z"
    assert "'z'" in why.message


def test_contradictory_conjuncts_are_named() -> None:
    """F a & G !a in one mission: the conflicting conjuncts are named, the others not."""
    (why,) = _explain(instance([("m", "F b & F a & G !a")],
                               [task("a1", "a"), task("b1", "b")], [group("g1")]))
    assert why.kind == "unsatisfiable_mission" and why.subject == "m"
    assert "F a" in why.message and "G" in why.message and "F b" not in why.message


def test_contradictory_missions_are_named() -> None:
    """Two satisfiable missions that contradict each other: both named, a third not."""
    (why,) = _explain(instance([("m1", "!b U a"), ("m2", "!a U b"), ("m3", "F c")],
                               [task("a1", "a"), task("b1", "b"), task("c1", "c")],
                               [group("g1")]))
    assert why.kind == "contradictory_missions"
    assert set(why.subject.split(",")) == {"m1", "m2"}


def test_minimal_conflicting_conjuncts_exclude_innocent_ones() -> None:
    """No a after b, yet some a after b: exactly those two conjuncts are named."""
    (why,) = _explain(instance([("m", "G(b -> G !a) & G(a -> F b) & F(b & F a)")],
                               [task("a1", "a"), task("b1", "b")], [group("g1")]))
    assert why.kind == "unsatisfiable_mission" and why.subject == "m"
    assert "G (b -> G !a)" in why.message.replace("G(", "G (")
    assert "a -> F b" not in why.message.split("conflicting part:")[1]


def test_unparsable_formula_is_named() -> None:
    """A formula that does not parse is reported with the mission id and the parser's text."""
    (why,) = _explain(instance([("broken", "F (a &")], [task("a1", "a")], [group("g1")]))
    assert why.kind == "bad_formula" and why.subject == "broken"


def test_only_an_order_problem_with_counts() -> None:
    """Each a needs a later b, and b at most once: with two b's the counts are at fault."""
    (why,) = _explain(instance([("m", "G(a -> F b) & G(b -> X G !b)")],
                               [task("a1", "a"), task("a2", "a"), task("b1", "b"),
                                task("b2", "b")], [group("g1")]))
    assert why.kind == "no_order" and why.subject == "m"


def test_formula_too_large_to_translate_is_named() -> None:
    """An automaton that exceeds the translator's limit is a bad_formula, not a crash."""
    from ltlswarm.planners.allocation.missions import MissionAutomatonSet, ltl_mission
    from ltlswarm.planners.allocation.search import Allocator as _Allocator

    def limited(formula: str) -> MissionAutomatonSet:
        if "huge" in formula:
            raise RuntimeError("translation exceeds 10000 states")
        return ltl_mission(formula)

    inst = instance([("ok", "F a"), ("big", "F huge")], [task("a1", "a")], [group("g1")])
    result = _Allocator(inst, mission_factory=limited).solve(budget=1.0)
    assert result.status == "infeasible"
    (why,) = result.explanations
    assert why.kind == "bad_formula" and why.subject == "big" and "10000" in why.message


def test_deeply_nested_formula_does_not_crash() -> None:
    """A pathologically nested formula is either allocated or explained, never a crash."""
    formula = "F(" * 300 + "a" + ")" * 300
    result = Allocator(instance([("deep", formula)], [task("a1", "a")], [group("g1")])).solve(
        budget=2.0)
    assert result.status in {"optimal", "infeasible"}
