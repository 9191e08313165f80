"""Context analysis and scheme-to-subtask conversion of the edge (pure parts)."""

from __future__ import annotations

import math

import pytest

from ltlswarm.planners.edge.context import ContextAnalyzer, proposition_for
from ltlswarm.planners.edge.schemes import (
    generation_context,
    rank_schemes,
    safe_chunk,
    scheme_subtasks,
    search_pattern,
    subtask_message,
)
from ltlswarm.planners.subtasks import GroupProfile, SchemeGenerator, TaskRequest
from ltlswarm.planners.subtasks.retrieval import KeywordRetriever
from ltlswarm.protocols.keys import check_chunk
from ltlswarm.protocols.messages import Position
from ltlswarm.protocols.telemetry import Observation

from helpers.world_helpers import domain


def obs(
    fid: str | None, ftype: str, x: float, y: float, confidence: float = 0.9, robot: str = "g1_uav1"
) -> Observation:
    kind = domain().feature_types[ftype].kind if ftype in domain().feature_types else "task"
    return Observation(
        observation_id=f"{robot}:{fid}:{x}",
        robot_id=robot,
        feature_type=ftype,
        kind=kind,
        position=Position(x=x, y=y),
        time=1.0,
        confidence=confidence,
        attributes={"feature_id": fid} if fid else {},
    )


def test_repeated_sightings_of_one_feature_are_one_task() -> None:
    """The second sighting of a feature id, by any robot, is a duplicate."""
    analyzer = ContextAnalyzer(domain())
    assert analyzer.analyse(obs("f001", "alkane_gas_flame", 10, 10)).kind == "task"
    again = analyzer.analyse(obs("f001", "alkane_gas_flame", 11, 10, robot="g1_uav2"))
    assert again.kind == "duplicate"


def test_sightings_without_feature_id_merge_by_proximity() -> None:
    """Without a feature id, the same type within the merge radius is the same feature."""
    analyzer = ContextAnalyzer(domain(), merge_radius_m=8.0)
    first = analyzer.analyse(obs(None, "trapped_person", 100, 100))
    assert first.kind == "task"
    assert analyzer.analyse(obs(None, "trapped_person", 104, 103)).kind == "duplicate"
    assert analyzer.analyse(obs(None, "trapped_person", 140, 100)).kind == "task"


def test_resources_first_of_type_then_instances() -> None:
    """The first water is a new resource type, the second a new instance, a repeat nothing."""
    analyzer = ContextAnalyzer(domain())
    assert analyzer.analyse(obs("r1", "water", 0, 0)).kind == "new_resource_type"
    assert analyzer.analyse(obs("r2", "water", 50, 0)).kind == "new_resource_instance"
    assert analyzer.analyse(obs("r2", "water", 50, 0)).kind == "duplicate"
    assert analyzer.nearest_resource("water", (45.0, 0.0))[0] == "r2"


def test_low_confidence_is_asked_and_resolved_by_the_answer() -> None:
    """Below the threshold the operator decides: reclassify turns a 'water' into a fire task."""
    analyzer = ContextAnalyzer(domain(), threshold=0.7)
    asked = analyzer.analyse(obs("f9", "water", 5, 5, confidence=0.4))
    assert asked.kind == "ask"
    assert analyzer.analyse(obs("f9", "water", 5, 5, confidence=0.5)).kind == "duplicate"
    resolved = analyzer.resolve("f9", "reclassify", "alkane_gas_flame")
    assert resolved.kind == "task" and resolved.feature_type == "alkane_gas_flame"
    with pytest.raises(KeyError):
        analyzer.resolve("f9", "confirm")


def test_a_confident_sighting_settles_a_pending_question() -> None:
    """Another robot sees the feature clearly: it is classified without the operator, and
    the operator's later answer is moot."""
    analyzer = ContextAnalyzer(domain(), threshold=0.7)
    assert analyzer.analyse(obs("f8", "water", 5, 5, confidence=0.4)).kind == "ask"
    settled = analyzer.analyse(obs("f8", "trapped_person", 5, 5, 0.95, robot="g1_uav2"))
    assert settled.kind == "task" and settled.feature_type == "trapped_person"
    with pytest.raises(KeyError):
        analyzer.resolve("f8", "confirm")


def test_rejected_and_unknown_types_are_not_tasks() -> None:
    """A rejected detection stays dropped; an unknown feature type is ignored with a reason."""
    analyzer = ContextAnalyzer(domain())
    analyzer.analyse(obs("f1", "trapped_person", 0, 0, confidence=0.3))
    assert analyzer.resolve("f1", "reject").kind == "duplicate"
    assert analyzer.analyse(obs("f1", "trapped_person", 0, 0)).kind == "duplicate"
    unknown = analyzer.analyse(obs("f2", "dragon", 0, 0))
    assert unknown.kind == "ignored" and "unknown" in unknown.detail


def test_proposition_names_type_and_number() -> None:
    """Propositions are <abbreviation>_<n> from the feature id."""
    assert proposition_for(domain(), "alkane_gas_flame", "f017") == "af_17"
    assert proposition_for(domain(), "trapped_person", "f200") == "tp_200"


def test_search_pattern_is_centre_and_ring() -> None:
    """Exploration visits the centre and four points at the search radius."""
    points = search_pattern((100.0, 50.0), radius=70.0)
    assert points[0] == (100.0, 50.0) and len(points) == 5
    assert all(math.isclose(math.dist(p, (100.0, 50.0)), 70.0, abs_tol=0.01) for p in points[1:])


def test_fixed_resources_count_only_within_the_control_radius() -> None:
    """A far valve is not usable; far water is (portable)."""
    resources = {"valve": {"v": (500.0, 0.0)}, "water": {"w": (600.0, 0.0)}}
    context = generation_context(resources, (0.0, 0.0), domain(), 150.0)
    assert context.available() == frozenset({"water"})
    near = generation_context({"valve": {"v": (100.0, 0.0)}}, (0.0, 0.0), domain(), 150.0)
    assert "valve" in near.available()


def test_scheme_subtasks_are_valid_ids_with_mapped_dependencies() -> None:
    """Every subtask id is a key chunk, `after` names ids of the same scheme, messages build."""
    generator = SchemeGenerator(domain(), KeywordRetriever(domain().plans), None)
    group = GroupProfile.from_types("g1", {"uav": 2, "dog": 2, "tugv": 2, "ugv": 2}, domain())
    for task_type in domain().task_types():
        context = generation_context({}, (10.0, 10.0), domain(), 150.0)
        request = TaskRequest(
            "f001", task_type.replace("_", " "), task_type=task_type, location=(10.0, 10.0)
        )
        result = generator.generate(request, group, context)
        assert result.schemes, task_type
        ranked = rank_schemes(result.schemes)
        for scheme in ranked:
            subtasks = scheme_subtasks(scheme, "f001", (10.0, 10.0))
            ids = {s["id"] for s in subtasks}
            for spec in subtasks:
                check_chunk(spec["id"])
                assert set(spec["after"]) <= ids
                message = subtask_message(spec)
                assert message.task_id == "f001" and message.location.x == 10.0


def test_ranking_prefers_schemes_without_exploration() -> None:
    """With water known and no valve near, the water scheme of a gas flame ranks first."""
    generator = SchemeGenerator(domain(), KeywordRetriever(domain().plans), None)
    group = GroupProfile.from_types("g1", {"uav": 2, "dog": 2, "tugv": 2, "ugv": 2}, domain())
    context = generation_context({"water": {"w": (50.0, 0.0)}}, (0.0, 0.0), domain(), 150.0)
    request = TaskRequest(
        "f1", "alkane gas flame", task_type="alkane_gas_flame", location=(0.0, 0.0)
    )
    ranked = rank_schemes(generator.generate(request, group, context).schemes)
    assert not any(step.kind == "exploration" for step in ranked[0].steps)
    assert any(step.resource == "water" for step in ranked[0].steps)


def test_safe_chunk_replaces_what_keys_cannot_carry() -> None:
    """Slashes and spaces become underscores."""
    assert safe_chunk("a/b c") == "a_b_c"


def test_reserved_types_are_offered_only_their_own_skills() -> None:
    """Dogs keep rescue, fixing and operation; other types keep everything."""
    from ltlswarm.planners.edge.schemes import offered_skills

    reserved = {"dog": ("rescue", "fixing", "operation")}
    dog = sorted(domain().robot_types["dog"].skills)
    assert offered_skills("dog", dog, reserved) == ["fixing", "operation", "rescue"]
    ugv = sorted(domain().robot_types["ugv"].skills)
    assert offered_skills("ugv", ugv, reserved) == ugv
    assert offered_skills("dog", dog, {}) == dog


def test_portable_resources_beyond_reach_are_searched_for() -> None:
    """Water 600 m away is not at hand with a 250 m reach: the context offers candidates."""
    resources = {"water": {"w": (600.0, 0.0)}}
    far = generation_context(resources, (0.0, 0.0), domain(), 150.0, reach_m=250.0)
    assert "water" not in far.available() and far.candidates_for("water")
    assert "water" in generation_context(resources, (0.0, 0.0), domain(), 150.0).available()
