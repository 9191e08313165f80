"""Fixtures of the subtask-generation tests: domain, groups, an independent scheme checker."""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx
import pytest
import structlog

from ltlswarm.planners.subtasks import Domain, load_domain
from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    Scheme,
)


@pytest.fixture(autouse=True)
def _restore_structlog():
    """The commands configure structlog process-wide; later tests get the defaults back."""
    yield
    structlog.reset_defaults()


@pytest.fixture(scope="session")
def domain() -> Domain:
    return load_domain()


@pytest.fixture(scope="session")
def alpha(domain: Domain) -> GroupProfile:
    return GroupProfile.from_spec(domain.groups["alpha"])


@pytest.fixture()
def seen_water() -> PerceptionContext:
    return PerceptionContext(resources=(ResourceSighting("water", (3.0, 4.0)),),
                             candidate_locations={"*": ((10.0, 10.0),)})


@pytest.fixture(scope="session")
def embedding_model():
    """The packaged embedding model, loaded once for the whole test session."""
    from ltlswarm.drivers.llm.embedding import load_model

    return load_model()


def _check_sound(scheme: Scheme, domain: Domain, group: GroupProfile,
                 context: PerceptionContext) -> None:
    """Independent re-check of everything the validator promises (networkx for the DAG)."""
    graph = nx.DiGraph()
    ids = {s.id for s in scheme.steps}
    assert len(ids) == len(scheme.steps), "duplicate step ids"
    for step in scheme.steps:
        graph.add_node(step.id)
        assert step.skill in domain.skills, step.skill
        capable = [r for r in group.robots if step.skill in r.skills]
        assert 1 <= step.robots <= len(capable), (step.id, step.robots, len(capable))
        assert step.duration > 0 and 0 < step.success <= 1
        for dep in step.depends_on:
            assert dep in ids, dep
            graph.add_edge(dep, step.id)
        if step.resource is not None:
            assert step.resource in domain.resources
            if step.kind == "action":
                assert step.skill in domain.resources[step.resource].used_by
    assert nx.is_directed_acyclic_graph(graph)
    for step in scheme.steps:
        depth = max((nx.shortest_path_length(graph, a, step.id) for a in nx.ancestors(
            graph, step.id)), default=0)
        assert step.layer >= depth
        if step.kind == "action" and step.resource and step.resource not in context.available():
            explorers = [s for s in scheme.steps if s.kind == "exploration"
                         and s.resource == step.resource]
            assert explorers, f"{step.resource} missing and not explored"
            assert any(nx.has_path(graph, e.id, step.id) for e in explorers)


@pytest.fixture(scope="session")
def assert_sound() -> Callable[..., None]:
    return _check_sound
