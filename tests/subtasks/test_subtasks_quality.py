"""Authors'-data importer (quirks reported) and the plan-similarity measure (with oracle)."""

from __future__ import annotations

import itertools
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.drivers.llm.embedding import model_vocabulary
from ltlswarm.planners.subtasks import build_domain
from ltlswarm.planners.subtasks.dexter_import import import_dexter
from ltlswarm.planners.subtasks.domain_model import ExpertScheme, ExpertStep
from ltlswarm.planners.subtasks.similarity import (
    PlainStep,
    matched_weight,
    pair_weight,
    scheme_similarity,
    set_quality,
)

from helpers.reference_data import REFERENCE, needs_reference

ENGLISH = model_vocabulary()  # the importer's English word list, as the CLI gives it

MINI_CONFIG = {
    "skills": {"inspect": {}, "operate": {}, "liquid_spray": {}, "monitor": {}, "lay": {}},
    "agent_types": {"dog": {"skills": ["local_explore", "inspect", "operate", "monitor",
                                       "rescue", "build", "ignite", "fix", "clean_up"],
                            "max_vel": 2}},
    "feature_types": {
        "high-voltage_electrical_flame": {
            "type": "task", "context_analysis": "The 'hv_fire' feature ...",
            "basic_required_skills": ["inspect", "liquid_spray", "monitor", "operate", "lay"],
            "schemes": {"scheme_1": {
                "1": {"required_skill": "operate", "resource": "", "target": "switch",
                      "dependency": []},
                "2": {"required_skill": "lay", "resource": "mental_net", "target": "this",
                      "dependency": [1]}}}},
        "switch": {"type": "resource"}},
    "feature_instances": {"hv.001": {"type": "high-voltage_electrical_flame",
                                     "position": [1.0, 2.0, 0.5], "discovered_time": 3}},
}


def test_importer_reports_quirks_of_a_small_config(domain, tmp_path):
    """Name differences, misspelt resources and targets-as-resources are all reported."""
    config = tmp_path / "config.json"
    config.write_text(json.dumps(MINI_CONFIG))
    kb = tmp_path / "kb.json"
    kb.write_text(json.dumps(["For electrical flames inspect, then lay a mental net and "
                              "carefully rescure people."]))
    result = import_dexter(config, domain, kb, english_words=ENGLISH)
    text = "\n".join(str(q) for q in result.quirks)
    assert "skill 'inspect' is table S2's 'inspection'" in text
    assert "uses skills missing from the skill list: ['local_explore'" in text
    assert "resource 'mental_net' is not a resource; closest is 'metal_net'" in text
    assert "resource 'switch' given as the target" in text
    assert "context_analysis calls it 'hv_fire'" in text
    assert "'mental net' looks like 'metal net'" in text
    assert "word 'rescure' looks like 'rescue'" in text
    steps = result.expert_schemes["high-voltage_electrical_flame"][0]["steps"]
    assert [(s["skill"], s["resource"]) for s in steps] == [("operation", "switch"),
                                                            ("laying", "metal_net")]
    assert "metal net" in result.plans[0]["text"] and "rescue" in result.plans[0]["text"]
    assert result.instances == [{"id": "hv.001", "type": "high-voltage_electrical_flame",
                                 "position": [1.0, 2.0], "discovered_time": 3.0,
                                 "visibility": ""}]


def test_importer_leaves_inflections_alone(domain, tmp_path):
    """'rescued', 'sprays', 'power' are words, not misspellings."""
    config = tmp_path / "c.json"
    config.write_text(json.dumps({"skills": {}, "agent_types": {}, "feature_types": {}}))
    kb = tmp_path / "kb.json"
    kb.write_text(json.dumps(["Monitor until rescued; solid sprays; cut the power supply."]))
    result = import_dexter(config, domain, kb, english_words=ENGLISH)
    assert not [q for q in result.quirks if q.where.startswith("knowledge_base")]


@needs_reference
def test_authors_data_imports_and_loads(domain):
    """The authors' config imports with its known quirks and makes a loadable domain."""
    result = import_dexter(REFERENCE / "config.json", domain, REFERENCE / "knowledge_base.json",
                           english_words=ENGLISH)
    text = "\n".join(str(q) for q in result.quirks)
    for expected in ("'mental_net'", "'inspect' is table S2's 'inspection'", "global_explore",
                     "'high_temperature_liquid_flame'", "lacking ['ignition']", "'rescure'"):
        assert expected in text, expected
    assert set(result.expert_schemes) == set(domain.task_types())
    imported = build_domain(result.domain_data(domain), source="dexter")
    assert len(imported.plans) == 7 and imported.expert_schemes.keys() == set(
        domain.task_types())
    assert "ignition" not in imported.robot_types["tugv"].skills


@needs_reference
def test_shipped_expert_schemes_match_a_fresh_import(domain):
    """configs/.../expert_schemes.json is what the importer produces (when data is here)."""
    fresh = import_dexter(REFERENCE / "config.json", domain).expert_schemes
    shipped = {t: [{"name": s.name, "steps": [{"id": x.id, "skill": x.skill,
                                               "resource": x.resource,
                                               "depends_on": list(x.depends_on)}
                                              for x in s.steps]} for s in schemes]
               for t, schemes in domain.expert_schemes.items()}
    assert shipped == fresh


def _expert(*steps):
    return ExpertScheme("t", "e", tuple(ExpertStep(*s) for s in steps))


def test_similarity_identity_and_disjoint():
    """Identical schemes score 1, schemes with no skill in common score 0."""
    a = _expert(("1", "inspection", None, ()), ("2", "liquid_spray", "water", ("1",)))
    b = _expert(("1", "rescue", None, ()), ("2", "fixing", None, ("1",)))
    assert scheme_similarity(a, a) == 1.0
    assert scheme_similarity(a, b) == 0.0
    c = _expert(("x", "liquid_spray", "foam", ()), ("y", "inspection", None, ("x",)))
    assert 0.0 < scheme_similarity(a, c) < 1.0  # resource and order differ


def test_set_quality_against_expert_schemes(domain, alpha):
    """The offline reasoner scores well but not perfectly against the authors' schemes."""
    from ltlswarm.planners.subtasks.generator import SchemeGenerator
    from ltlswarm.planners.subtasks.models import PerceptionContext, ResourceSighting, TaskRequest

    context = PerceptionContext(resources=tuple(ResourceSighting(r) for r in domain.resources))
    task = TaskRequest("t", "gas flame", "alkane_gas_flame", (0.0, 0.0))
    schemes = SchemeGenerator(domain).generate(task, alpha, context).schemes
    quality = set_quality(schemes, domain.expert_schemes["alkane_gas_flame"])
    assert 0.8 <= quality.score < 1.0 and quality.length_gap == 0
    assert set_quality([], domain.expert_schemes["alkane_gas_flame"]).score == 0.0


_steps = st.lists(st.tuples(st.sampled_from(["inspection", "rescue", "liquid_spray"]),
                            st.sampled_from([None, "water", "foam"])), min_size=1, max_size=5)


@settings(max_examples=200, deadline=None)
@given(_steps, _steps)
def test_matching_equals_brute_force(left, right):
    """The matching weight equals the best over all injective pairings (exhaustive)."""
    a = [PlainStep(str(i), s, r, ()) for i, (s, r) in enumerate(left)]
    b = [PlainStep(str(i), s, r, ()) for i, (s, r) in enumerate(right)]
    small, large = (a, b) if len(a) <= len(b) else (b, a)
    best = max(sum(pair_weight(x, large[j]) for x, j in zip(small, perm, strict=True))
               for perm in itertools.permutations(range(len(large)), len(small)))
    assert matched_weight(a, b) == pytest.approx(best)
    assert 0.0 <= scheme_similarity(_wrap(a), _wrap(b)) <= 1.0
    assert scheme_similarity(_wrap(a), _wrap(b)) == pytest.approx(
        scheme_similarity(_wrap(b), _wrap(a)))


def _wrap(steps):
    return ExpertScheme("t", "w", tuple(ExpertStep(s.id, s.skill, s.resource, s.depends_on)
                                        for s in steps))
