"""GraphViz dot text for `Buchi` automata: accepting states double circles, guards as labels."""

from __future__ import annotations

import json

from ltlswarm.planners.ltl.buchi import Buchi


def to_dot(automaton: Buchi, name: str = "buchi") -> str:
    """The automaton as a dot digraph."""
    lines = [f"digraph {json.dumps(name)} {{", "  rankdir=LR;", '  node [shape=circle];']
    for state in automaton.states:
        shape = "doublecircle" if state in automaton.accepting else "circle"
        lines.append(f'  {state} [shape={shape}, label="{state}"];')
    for index, state in enumerate(sorted(automaton.initial)):
        lines.append(f'  init{index} [shape=point]; init{index} -> {state};')
    for edge in automaton.edges:
        label = json.dumps(edge.guard.to_text())
        lines.append(f"  {edge.source} -> {edge.target} [label={label}];")
    lines.append("}")
    return "\n".join(lines) + "\n"
