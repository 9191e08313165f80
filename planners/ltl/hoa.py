"""Hanoi Omega-Automata (HOA v1) text for `Buchi` automata, with explicit labels.

A state-based Büchi automaton is written with `acc-name: Buchi`, `Acceptance: 1 Inf(0)`,
accepting states marked `{0}`, and every edge labelled by its guard as a disjunction of
cubes over AP indices (`[0 & !1 | 2]`, `[t]` for true). Spot's `autfilt` reads it.
Several automata are simply concatenated, as the format allows.
"""

from __future__ import annotations

import json

from ltlswarm.planners.ltl.buchi import Buchi
from ltlswarm.planners.ltl.guard import Guard


def _label(guard: Guard) -> str:
    if guard.is_true():
        return "t"
    if guard.is_false():
        return "f"
    index = {name: str(i) for i, name in enumerate(guard.variables)}
    cubes = []
    for cube in guard.cubes():
        literals = [("" if positive else "!") + index[name] for name, positive in cube]
        cubes.append(" & ".join(literals) if literals else "t")
    return " | ".join(cubes)


def to_hoa(automaton: Buchi, name: str = "") -> str:
    """The automaton in HOA v1 format."""
    lines = ["HOA: v1"]
    if name:
        lines.append(f"name: {json.dumps(name)}")
    lines.append(f"States: {len(automaton.states)}")
    lines.extend(f"Start: {state}" for state in sorted(automaton.initial))
    aps = " ".join(json.dumps(p) for p in automaton.propositions)
    lines.append(f"AP: {len(automaton.propositions)}" + (f" {aps}" if aps else ""))
    lines += ["acc-name: Buchi", "Acceptance: 1 Inf(0)",
              "properties: trans-labels explicit-labels state-acc", "--BODY--"]
    for state in automaton.states:
        mark = " {0}" if state in automaton.accepting else ""
        lines.append(f"State: {state}{mark}")
        for edge in automaton.outgoing(state):
            lines.append(f"[{_label(edge.guard)}] {edge.target}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"
