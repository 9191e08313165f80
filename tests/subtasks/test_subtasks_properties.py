"""Property tests: the plan reader against a text generator; schemes sound for any group."""

from __future__ import annotations

import itertools

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ltlswarm.planners.subtasks.generator import SchemeGenerator
from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    TaskRequest,
)
from ltlswarm.planners.subtasks.plan_text import read_plan

# (skill, resource) -> a way to say it in a plan
PHRASES = {
    ("inspection", None): "inspect the scene",
    ("monitoring", None): "monitor the site",
    ("operation", "valve"): "shut off the valve",
    ("operation", "switch"): "operate the switch",
    ("liquid_spray", "water"): "spray water on it",
    ("liquid_spray", "foam"): "use foam spray",
    ("laying", "asbestos_felt"): "cover it with asbestos felt",
    ("laying", "metal_net"): "lay a metal net",
    ("solid_spray", "activated_carbon"): "apply activated carbon",
    ("gas_spray", "oxygen"): "administer oxygen",
    ("rescue", None): "rescue the person",
    ("cleanup", None): "clear the debris",
    ("ignition", None): "ignite the leak",
    ("fixing", None): "repair the tank",
}
ACTIONS = sorted(PHRASES, key=str)
action = st.sampled_from(ACTIONS)
segment = st.one_of(action.map(lambda a: [a]),
                    st.tuples(action, action).filter(lambda p: p[0] != p[1]).map(list))


def _render(segments: list[list[tuple]], style: int) -> str:
    sentences = []
    for index, seg in enumerate(segments):
        opener = "First, " if index == 0 else "Finally, " if index == len(segments) - 1 \
            else "Then, "
        if len(seg) == 1:
            sentences.append(f"{opener}{PHRASES[seg[0]]}.")
        elif style == 0:
            sentences.append(f"{opener}either {PHRASES[seg[0]]} or {PHRASES[seg[1]]}.")
        else:
            sentences.append(f"{opener}{PHRASES[seg[0]]}. Alternatively, {PHRASES[seg[1]]}.")
    return " ".join(sentences)


@settings(max_examples=300, deadline=None)
@given(st.lists(segment, min_size=1, max_size=4), st.integers(0, 1))
def test_reader_recovers_generated_plans(domain, segments, style):
    """Text rendered from known alternatives is read back into exactly those variants."""
    expected = [list(v) for v in itertools.product(*segments)]
    for variant in expected:  # the reader merges immediate repeats; keep cases unambiguous
        assume(all(a != b for a, b in itertools.pairwise(variant)))
    assume(len({tuple(v) for v in expected}) == len(expected))
    got = [[(a.skill, a.resource) for a in v]
           for v in read_plan(_render(segments, style), domain, limit=64)]
    assert got == expected


robot_counts = st.dictionaries(st.sampled_from(["uheli", "uav", "ugv", "tugv", "dog"]),
                               st.integers(1, 3), min_size=1, max_size=5)
resources = st.frozensets(st.sampled_from(["valve", "switch", "water", "foam",
                                           "activated_carbon", "asbestos_felt", "oxygen",
                                           "metal_net", "antidote"]))


@settings(max_examples=150, deadline=None)
@given(robot_counts, resources, resources, st.sampled_from([
    "alkane_gas_flame", "high_temp_liquid_flame", "high-voltage_electrical_flame",
    "trapped_person", "poisoned_person", "hydrogen_sulfide_leakage", "damaged_tank"]))
def test_schemes_sound_for_any_group(domain, assert_sound, counts, seen, unavailable,
                                     task_type):
    """Whatever the group and what it has seen, every scheme passes the independent check."""
    group = GroupProfile.from_types("g", counts, domain)
    context = PerceptionContext(tuple(ResourceSighting(r, (1.0, 1.0)) for r in seen),
                                {"*": ((5.0, 5.0),)}, unavailable - seen)
    task = TaskRequest("t", task_type.replace("_", " "), task_type, (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, group, context)
    for scheme in result.schemes:
        assert_sound(scheme, domain, group, context)
        assert not {s.resource for s in scheme.steps} & context.unavailable
    if not result.schemes:
        assert any(e.kind == "no_feasible_scheme" for e in result.events)
