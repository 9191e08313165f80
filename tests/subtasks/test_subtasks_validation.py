"""The validator: every bad answer is rejected with its reason, repairs are recorded."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    TaskRequest,
)
from ltlswarm.planners.subtasks.validation import Origin, validate_answer

TASK = TaskRequest("fire1", "alkane gas flame", "alkane_gas_flame", (0.0, 0.0))
ORIGIN = Origin("test", True)


def _step(i, skill, resource="", dependency=(), **extra):
    return {"id": f"step_{i}", "required_skill": skill, "resource": resource,
            "dependency": list(dependency), **extra}


def _check(answer, domain, group, context=None):
    return validate_answer(answer, TASK, group, context or PerceptionContext(), domain, ORIGIN)


def test_valid_answer_passes(domain, alpha, seen_water, assert_sound):
    """A well-formed scheme with known skills and a seen resource comes out unchanged."""
    answer = {"schemes": [{"steps": [_step(1, "inspection"),
                                     _step(2, "liquid_spray", "water", ["step_1"]),
                                     _step(3, "monitoring", "", ["step_1"])]}]}
    check = _check(answer, domain, alpha, seen_water)
    assert check.ok and not check.errors
    (scheme,) = check.schemes
    assert [s.skill for s in scheme.steps] == ["inspection", "liquid_spray", "monitoring"]
    assert [s.layer for s in scheme.steps] == [0, 1, 1]
    assert scheme.steps[0].robots == 2  # table S3: two robots inspect an alkane flame
    assert_sound(scheme, domain, alpha, seen_water)


def test_unknown_skill_rejected(domain, alpha):
    """A skill the domain does not know is named in the reason."""
    check = _check({"schemes": [{"steps": [_step(1, "teleport")]}]}, domain, alpha)
    assert not check.ok and "unknown skill 'teleport'" in check.errors[0]


def test_skill_the_group_lacks_rejected(domain):
    """A known skill no robot of the group has is rejected."""
    air = GroupProfile.from_spec(domain.groups["air"])
    check = _check({"schemes": [{"steps": [_step(1, "rescue")]}]}, domain, air)
    assert "no robot of group 'air' has skill 'rescue'" in check.errors[0]


def test_unknown_resource_rejected(domain, alpha):
    """A resource outside the domain is rejected; a resource the skill cannot use too."""
    check = _check({"schemes": [{"steps": [_step(1, "liquid_spray", "lava")]}]}, domain, alpha)
    assert "unknown resource 'lava'" in check.errors[0]
    check = _check({"schemes": [{"steps": [_step(1, "operation", "water")]}]}, domain, alpha)
    assert "resource 'water' is not used by skill 'operation'" in check.errors[0]


def test_cycle_and_dangling_dependencies_rejected(domain, alpha):
    """Cyclic, self and dangling dependencies are each rejected with their reason."""
    cyclic = {"schemes": [{"steps": [_step(1, "inspection", "", ["step_2"]),
                                     _step(2, "monitoring", "", ["step_1"])]}]}
    assert "dependency cycle" in _check(cyclic, domain, alpha).errors[0]
    dangling = {"schemes": [{"steps": [_step(1, "inspection", "", ["step_9"])]}]}
    assert "not a step of the scheme" in _check(dangling, domain, alpha).errors[0]
    selfdep = {"schemes": [{"steps": [_step(1, "inspection", "", ["step_1"])]}]}
    assert "depends on itself" in _check(selfdep, domain, alpha).errors[0]


def test_robot_count_beyond_group_rejected(domain, alpha):
    """Asking more robots with a skill than the group has is rejected."""
    answer = {"schemes": [{"steps": [_step(1, "rescue", robots=5)]}]}
    assert "needs 5 robots with 'rescue'" in _check(answer, domain, alpha).errors[0]
    answer = {"schemes": [{"steps": [_step(1, "rescue", robots=0)]}]}
    assert "robots must be an integer >= 1" in _check(answer, domain, alpha).errors[0]


def test_robot_counts_are_the_domains_never_fewer(domain, alpha, seen_water):
    """An answer asking one inspector where the domain asks two is raised to two, with a
    note; a group that cannot field the domain's count has no valid scheme (the task goes
    back to the cloud) instead of a capped count the world would never accept."""
    answer = {"schemes": [{"steps": [_step(1, "inspection", robots=1),
                                     _step(2, "liquid_spray", "water", ["step_1"]),
                                     _step(3, "monitoring", "", ["step_1"])]}]}
    check = _check(answer, domain, alpha, seen_water)
    assert check.ok and check.schemes[0].steps[0].robots == 2
    assert any("the domain asks 2 robots with 'inspection'; raised from 1" in n
               for n in check.schemes[0].notes)
    one_uav = GroupProfile("solo", tuple(r for r in alpha.robots if r.robot_type == "uav")[:1])
    answer = {"schemes": [{"steps": [_step(1, "inspection")]}]}
    check = _check(answer, domain, one_uav, seen_water)
    assert not check.ok and not check.schemes
    assert "needs 2 robots with 'inspection'; group 'solo' has 1" in check.errors[0]


def test_schema_errors_rejected(domain, alpha):
    """Wrong shapes get schema reasons, not exceptions."""
    cases = {
        "x": 'list "schemes"',
        json.dumps([1]): 'list "schemes"',
        '{"schemes": []}': "no schemes",
        '{"schemes": [{"steps": []}]}': "non-empty list",
        '{"schemes": [{"steps": [{"required_skill": "inspection"}]}]}': 'needs a string "id"',
        '{"schemes": [{"steps": [{"id": "a", "required_skill": "inspection", "dependency": 3}]}]}':
            "dependency must be a list",
        '{"schemes": [{"steps": [{"id": "a", "required_skill": "inspection", "success": 2}]}]}':
            "success must be",
    }
    for text, reason in cases.items():
        answer = json.loads(text) if text != "x" else text
        check = _check(answer, domain, alpha)
        assert not check.ok and reason in " ".join(check.errors), (text, check.errors)
    many = {"schemes": [{"steps": [_step(1, "inspection")]}] * 4}
    assert "at most 3" in _check(many, domain, alpha).errors[0]
    dup = {"schemes": [{"steps": [_step(1, "inspection"), _step(1, "monitoring")]}]}
    assert "duplicate step ids" in _check(dup, domain, alpha).errors[0]


def test_missing_resource_inserts_exploration(domain, alpha, assert_sound):
    """An unseen resource gets an exploration step before its user, with candidate places."""
    context = PerceptionContext(candidate_locations={"valve": ((7.0, 8.0),)})
    answer = {"schemes": [{"steps": [_step(1, "inspection"),
                                     _step(2, "operation", "valve", ["step_1"])]}]}
    (scheme,) = _check(answer, domain, alpha, context).schemes
    explore = next(s for s in scheme.steps if s.kind == "exploration")
    assert explore.skill == "local_exploration" and explore.resource == "valve"
    assert explore.candidate_locations == ((7.0, 8.0),)
    operate = next(s for s in scheme.steps if s.skill == "operation")
    assert explore.id in operate.depends_on
    assert any("exploration step" in n for n in scheme.notes)
    assert_sound(scheme, domain, alpha, context)


def test_no_explorer_means_invalid(domain):
    """Without a robot that can explore, a missing resource makes the scheme invalid."""
    dogs_only = GroupProfile("d", tuple(r for r in GroupProfile.from_spec(
        domain.groups["alpha"]).robots if r.robot_type == "dog"))
    dogs_only = GroupProfile("d", tuple(type(r)(r.robot_id, r.robot_type,
                                                r.skills - {"local_exploration"})
                                        for r in dogs_only.robots))
    answer = {"schemes": [{"steps": [_step(1, "operation", "valve")]}]}
    check = _check(answer, domain, dogs_only)
    assert "no robot of group 'd' can explore" in check.errors[0]


def test_aliases_and_mapping_steps_accepted(domain, alpha):
    """Declared aliases resolve (and are noted); authors' mapping-form steps parse."""
    answer = {"schemes": [{"steps": {"1": {"required_skill": "inspect", "resource": "",
                                           "dependency": []},
                                     "2": {"required_skill": "monitor", "resource": "",
                                           "dependency": [1]}}}]}
    check = _check(answer, domain, alpha, PerceptionContext(
        resources=(ResourceSighting("valve"),)))
    assert check.ok, check.errors
    (scheme,) = check.schemes
    assert [s.skill for s in scheme.steps] == ["inspection", "monitoring"]
    assert scheme.steps[1].depends_on == ("1",)
    assert any("'inspect' read as 'inspection'" in n for n in scheme.notes)


def test_one_bad_scheme_does_not_hide_good_ones(domain, alpha):
    """Valid schemes are kept and the bad one's reason is reported."""
    answer = {"schemes": [{"steps": [_step(1, "inspection")]},
                          {"steps": [_step(1, "teleport")]}]}
    check = _check(answer, domain, alpha)
    assert len(check.schemes) == 1 and not check.ok
    assert check.errors[0].startswith("scheme 2:")


_json = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 5) | st.sampled_from(
        ["inspection", "rescue", "teleport", "water", "lava", "valve", "step_1", "step_2", ""]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(
        ["id", "required_skill", "skill", "resource", "dependency", "robots", "duration",
         "success", "steps", "schemes"]), inner, max_size=6),
    max_leaves=30)


_answers = st.dictionaries(st.just("schemes"), st.lists(
    st.fixed_dictionaries({"steps": st.lists(st.fixed_dictionaries({
        "id": st.sampled_from(["step_1", "step_2", "step_3", 1]),
        "required_skill": st.sampled_from(["inspection", "rescue", "operation", "teleport",
                                           "liquid_spray", "inspect"]),
        "resource": st.sampled_from(["", "water", "valve", "lava", "foam"]),
        "dependency": st.lists(st.sampled_from(["step_1", "step_2", "step_3", 7]),
                               max_size=2),
    }), max_size=4)}), max_size=4), max_size=1) | _json


@settings(max_examples=300, deadline=None)
@given(answer=_answers)
def test_fuzzed_answers_never_crash_and_never_leak_invalid(answer, domain, alpha,
                                                          assert_sound):
    """Random answers: no exception, and every scheme let through passes the oracle."""
    context = PerceptionContext(resources=(ResourceSighting("water"),))
    check = validate_answer(answer, TASK, alpha, context, domain, ORIGIN)
    for scheme in check.schemes:
        assert_sound(scheme, domain, alpha, context)


def test_unavailable_resource_rejected(domain, alpha):
    """A resource the group searched for in vain is refused with that reason."""
    context = PerceptionContext(unavailable=frozenset({"metal_net"}))
    answer = {"schemes": [{"steps": [_step(1, "laying", "metal_net")]}]}
    check = _check(answer, domain, alpha, context)
    assert "'metal_net' was searched for and not found" in check.errors[0]


def test_hostile_answers_are_malformed_not_crashes():
    """Huge or absurdly nested answers are refused with a reason."""
    import pytest

    from ltlswarm.planners.subtasks.llm_protocol import MalformedAnswer, parse_json_answer

    with pytest.raises(MalformedAnswer, match="nested too deeply"):
        parse_json_answer("[" * 100_000 + "]" * 100_000)
    with pytest.raises(MalformedAnswer, match="characters long"):
        parse_json_answer('{"x": "' + "a" * 300_000 + '"}')
    with pytest.raises(MalformedAnswer, match="must be a JSON object"):
        parse_json_answer("[1, 2]")
    with pytest.raises(MalformedAnswer, match="not valid JSON"):
        parse_json_answer("Sure! Here are the schemes: ...")
