"""HOA v1 and dot outputs: read back independently and checked against the semantics."""

from __future__ import annotations

import random
import re

from ltlswarm.planners.ltl import holds_on_lasso, parse, translate
from ltlswarm.planners.ltl.buchi import lasso_accepts
from ltlswarm.planners.ltl.dot import to_dot
from ltlswarm.planners.ltl.hoa import to_hoa
from ltlswarm.planners.ltl.random_formulas import random_formulas, random_lasso


def _read_hoa(text: str) -> tuple[list[str], list[int], set[int], dict[int, list[tuple[str, int]]]]:
    """A small HOA reader for explicit labels and state-based Büchi acceptance."""
    header, body = text.split("--BODY--")
    assert header.startswith("HOA: v1")
    assert "Acceptance: 1 Inf(0)" in header and "acc-name: Buchi" in header
    ap_line = re.search(r"^AP: (\d+)(.*)$", header, re.M)
    assert ap_line is not None
    aps = re.findall(r'"([^"]*)"', ap_line.group(2))
    assert len(aps) == int(ap_line.group(1))
    starts = [int(s) for s in re.findall(r"^Start: (\d+)$", header, re.M)]  # one line each
    assert starts, "no Start: line"
    declared = re.search(r"^States: (\d+)$", header, re.M)
    assert declared is not None
    accepting: set[int] = set()
    edges: dict[int, list[tuple[str, int]]] = {}
    current = -1
    for line in body.replace("--END--", "").strip().splitlines():
        state = re.match(r"State: (\d+)( \{0\})?", line)
        if state:
            current = int(state.group(1))
            edges[current] = []
            if state.group(2):
                accepting.add(current)
            continue
        label, target = re.match(r"\[(.*)\] (\d+)", line).groups()  # type: ignore[union-attr]
        edges[current].append((label, int(target)))
    assert len(edges) == int(declared.group(1)) and set(starts) <= set(edges)
    return aps, starts, accepting, edges


def _label_holds(label: str, aps: list[str], letter: frozenset[str]) -> bool:
    if label == "t":
        return True
    for cube in label.split(" | "):
        literals = [x.strip() for x in cube.split("&")]
        if all((aps[int(x[1:])] not in letter) if x.startswith("!") else
               (aps[int(x)] in letter) for x in literals):
            return True
    return False


def test_hoa_read_back_accepts_what_the_semantics_accepts() -> None:
    """HOA text of 60 random formulas, read by an independent parser, agrees on lassos."""
    rng = random.Random(5)
    for formula in random_formulas(60, seed=99):
        aps, starts, accepting, edges = _read_hoa(to_hoa(translate(formula), str(formula)))
        for _ in range(20):
            prefix, cycle = random_lasso(rng, ["a", "b", "c", "d"])
            letters = prefix + cycle

            def successors(state: int, position: int, letters=letters, edges=edges,
                           aps=aps) -> list[int]:
                return [t for label, t in edges[state]
                        if _label_holds(label, aps, letters[position])]

            got = lasso_accepts(starts, successors, accepting.__contains__,
                                len(prefix), len(cycle))
            assert got == holds_on_lasso(formula, prefix, cycle), formula


def test_hoa_header_for_a_known_automaton() -> None:
    """a U b: two states, APs a and b, the accepting sink marked {0}."""
    text = to_hoa(translate("a U b"), "a U b")
    assert 'AP: 2 "a" "b"' in text and "States: 2" in text
    assert "State: 1 {0}" in text and "[t] 1" in text
    assert "properties: trans-labels explicit-labels state-acc" in text
    assert text.rstrip().endswith("--END--")


def test_hoa_without_propositions() -> None:
    """true and false translate to valid HOA with AP: 0."""
    assert "AP: 0\n" in to_hoa(translate(parse("true")))
    assert "States: 1" in to_hoa(translate(parse("false")))


def test_dot_marks_accepting_states_and_labels_edges() -> None:
    """dot output: doublecircle for accepting states, one line per edge with its guard."""
    automaton = translate("G(a -> F b)")
    text = to_dot(automaton)
    assert text.startswith("digraph")
    assert text.count("doublecircle") == len(automaton.accepting)
    assert text.count(" -> ") == len(automaton.edges) + len(automaton.initial)
    assert 'label="b"' in text
