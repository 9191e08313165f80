"""R-poset derivation from automata: Fig. S2 for S1, and small patterns with known answers."""

from __future__ import annotations

import json

import networkx as nx

from ltlswarm.planners.ltl import MissionAutomata, holds_on_lasso, parse, rposet
from ltlswarm.planners.ltl.examples import paper_example

EXAMPLE = paper_example()
S1, S1_TASKS = EXAMPLE.formula, EXAMPLE.tasks
S1_RESCUE_TASKS, S1_HAZARD_TASKS = EXAMPLE.first, EXAMPLE.rest


def test_s1_gives_fig_s2() -> None:
    """tp, poi precede every task of H; af precedes htlf; tp, poi exclusive with H; no more."""
    poset = rposet(MissionAutomata.from_formula(S1), S1_TASKS)
    expected_precedence = {(r, h) for r in S1_RESCUE_TASKS for h in S1_HAZARD_TASKS}
    expected_precedence.add(("af", "htlf"))
    expected_exclusion = {(r, h) for r in S1_RESCUE_TASKS for h in S1_HAZARD_TASKS}
    assert set(poset.tasks) == S1_TASKS
    assert poset.precedence == expected_precedence
    assert poset.exclusion == expected_exclusion


def test_s1_dag_and_json_export() -> None:
    """The S1 R-poset is a DAG with 11 precedence edges; JSON has the contract's keys."""
    poset = rposet(MissionAutomata.from_formula(S1), S1_TASKS)
    graph = poset.to_networkx()
    assert nx.is_directed_acyclic_graph(graph) and poset.is_acyclic()
    assert graph.number_of_edges() == 11
    assert graph.edges["tp", "tank"]["exclusive"] is True
    assert graph.edges["af", "htlf"]["exclusive"] is False
    data = json.loads(poset.to_json())
    assert set(data) == {"tasks", "precedence", "exclusion"}
    assert ["af", "htlf"] in data["precedence"]


def test_s1_taken_literally_does_not_force_the_rescue_first() -> None:
    """The documented gap: a run doing af with no rescue at all satisfies S1."""
    mission = MissionAutomata.from_formula(S1)
    letter = {"af", "insp", "cut", "ext", "res", "monitor"}
    assert mission.accepts_lasso([], [letter])
    assert holds_on_lasso(parse(S1), [], [frozenset(letter)])


def test_dwyer_precedence_pattern() -> None:
    """!b W a (a precedes b): a before b, no exclusion."""
    poset = rposet(MissionAutomata.from_formula("!b W a"))
    assert poset.precedence == {("a", "b")}
    assert poset.exclusion == set()


def test_requirement_to_be_active_gives_precedence() -> None:
    """G(b -> a): b may only start while a is active, so a precedes b."""
    poset = rposet(MissionAutomata.from_formula("G(b -> a) & G F b"))
    assert poset.precedence == {("a", "b")}


def test_mutual_exclusion_pattern() -> None:
    """G !(a & b): never together, no order."""
    poset = rposet(MissionAutomata.from_formula("G !(a & b) & G F a & G F b"))
    assert poset.precedence == set()
    assert poset.exclusion == {("a", "b")}


def test_independent_tasks_have_no_relation() -> None:
    """F a & F b: nothing constrains their order."""
    poset = rposet(MissionAutomata.from_formula("F a & F b"))
    assert poset.precedence == set() and poset.exclusion == set()
    assert poset.tasks == ("a", "b")
