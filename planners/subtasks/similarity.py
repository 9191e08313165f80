"""How close a generated scheme is to a hand-written expert scheme (plan quality).

Two parts, each an F1 score in [0, 1]:

- steps: a maximum-weight matching between the generated action steps and the expert's
  steps; a pair weighs 1 if skill and resource agree, 0.5 if only the skill agrees.
  precision = matched weight / generated steps, recall = matched weight / expert steps.
- order: the precedence pairs (a before b, transitively) of both DAGs as (skill, resource)
  label pairs; F1 of the two pair sets (1 if neither has any ordering).

`scheme_similarity` is their mean. For a set of generated schemes against a task's expert
schemes, `set_quality` reports precision (each generated scheme's best match, averaged),
coverage (each expert scheme's best match, averaged) and their harmonic mean; ×10 is
comparable in spirit to the paper's 0–10 planning quality. Exploration steps are left
out (expert schemes assume the resources are at hand).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx

Label = tuple[str, str | None]


@dataclass(frozen=True)
class PlainStep:
    """A step reduced to what the comparison needs."""

    id: str
    skill: str
    resource: str | None
    depends_on: tuple[str, ...]


def plain_steps(scheme: Any) -> list[PlainStep]:
    """`Scheme` or `ExpertScheme` steps as PlainSteps (exploration steps dropped)."""
    steps = [s for s in scheme.steps if getattr(s, "kind", "action") == "action"]
    kept = {s.id for s in steps}
    return [PlainStep(s.id, s.skill, s.resource, tuple(d for d in s.depends_on if d in kept))
            for s in steps]


def pair_weight(a: PlainStep, b: PlainStep) -> float:
    """1 for the same skill and resource, 0.5 for the same skill only, else 0."""
    if a.skill != b.skill:
        return 0.0
    return 1.0 if a.resource == b.resource else 0.5


def matched_weight(generated: Sequence[PlainStep], expert: Sequence[PlainStep]) -> float:
    """Weight of a maximum-weight matching between the two step lists."""
    graph = nx.Graph()
    for i, a in enumerate(generated):
        for j, b in enumerate(expert):
            weight = pair_weight(a, b)
            if weight:
                graph.add_edge(("g", i), ("e", j), weight=weight)
    matching = nx.max_weight_matching(graph)
    return sum(graph.edges[u, v]["weight"] for u, v in matching)


def precedence_labels(steps: Sequence[PlainStep]) -> set[tuple[Label, Label]]:
    """(label before, label after) for every transitive precedence of the DAG."""
    graph = nx.DiGraph()
    labels = {s.id: (s.skill, s.resource) for s in steps}
    graph.add_nodes_from(labels)
    graph.add_edges_from((d, s.id) for s in steps for d in s.depends_on if d in labels)
    closure = nx.transitive_closure_dag(graph) if nx.is_directed_acyclic_graph(graph) else graph
    return {(labels[a], labels[b]) for a, b in closure.edges if labels[a] != labels[b]}


def _f1(precision: float, recall: float) -> float:
    return 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)


def scheme_similarity(generated: Any, expert: Any) -> float:
    """Similarity in [0, 1] of a generated scheme to an expert scheme (1 = same DAG)."""
    gen, exp = plain_steps(generated), plain_steps(expert)
    if not gen or not exp:
        return 1.0 if not gen and not exp else 0.0
    weight = matched_weight(gen, exp)
    steps_f1 = _f1(weight / len(gen), weight / len(exp))
    gen_order, exp_order = precedence_labels(gen), precedence_labels(exp)
    if not gen_order and not exp_order:
        order_f1 = 1.0
    else:
        common = len(gen_order & exp_order)
        order_f1 = _f1(common / len(gen_order) if gen_order else 0.0,
                       common / len(exp_order) if exp_order else 0.0)
    return (steps_f1 + order_f1) / 2


@dataclass(frozen=True)
class SetQuality:
    """Quality of a task's generated schemes against its expert schemes."""

    precision: float  # mean over generated schemes of the best expert match
    coverage: float  # mean over expert schemes of the best generated match
    score: float  # harmonic mean of the two
    length_gap: float  # mean |steps - best expert's steps| over generated schemes


def set_quality(generated: Sequence[Any], experts: Sequence[Any]) -> SetQuality:
    """Compare generated schemes with the expert schemes of the same task."""
    if not generated or not experts:
        return SetQuality(0.0, 0.0, 0.0, float("nan"))
    table = [[scheme_similarity(g, e) for e in experts] for g in generated]
    precision = sum(max(row) for row in table) / len(generated)
    coverage = sum(max(table[i][j] for i in range(len(generated)))
                   for j in range(len(experts))) / len(experts)
    gaps = []
    for i, g in enumerate(generated):
        row = table[i]
        best = max(range(len(experts)), key=row.__getitem__)
        gaps.append(abs(len(plain_steps(g)) - len(plain_steps(experts[best]))))
    return SetQuality(precision, coverage, _f1(precision, coverage), sum(gaps) / len(gaps))
