"""Offline reasoner: valid schemes with the plans' alternatives for every table S3 task."""

from __future__ import annotations

import pytest

from ltlswarm.planners.subtasks.generator import SchemeGenerator
from ltlswarm.planners.subtasks.models import (
    GroupProfile,
    PerceptionContext,
    ResourceSighting,
    TaskRequest,
    to_assignment_subtasks,
)
from ltlswarm.planners.subtasks.offline import NO_LLM_NOTE, OFFLINE_REASONER_NAME
from ltlswarm.planners.subtasks.plan_text import Action, read_plan

ALL_RESOURCES = PerceptionContext(resources=tuple(
    ResourceSighting(r, (float(i), 1.0)) for i, r in enumerate(
        ["valve", "switch", "water", "foam", "activated_carbon", "asbestos_felt", "oxygen",
         "metal_net", "antidote"])))

# Expected (skill, resource) sequences per task type, read by hand from the paper's plans.
EXPECTED = {
    "alkane_gas_flame": [  # shut the valve, or spray water
        [("inspection", None), ("operation", "valve"), ("monitoring", None)],
        [("inspection", None), ("liquid_spray", "water"), ("monitoring", None)]],
    "high_temp_liquid_flame": [  # asbestos felt; if unavailable, water
        [("inspection", None), ("laying", "asbestos_felt"), ("monitoring", None)],
        [("inspection", None), ("liquid_spray", "water"), ("monitoring", None)]],
    "high-voltage_electrical_flame": [  # switch off; alternatively foam
        [("inspection", None), ("operation", "switch"), ("monitoring", None)],
        [("inspection", None), ("liquid_spray", "foam"), ("monitoring", None)]],
    "trapped_person": [
        [("inspection", None), ("cleanup", None), ("rescue", None), ("monitoring", None)]],
    "poisoned_person": [
        [("inspection", None), ("gas_spray", "oxygen"), ("rescue", None), ("monitoring", None)]],
    "hydrogen_sulfide_leakage": [  # if feasible ignite, then adsorb
        [("inspection", None), ("ignition", None), ("solid_spray", "activated_carbon"),
         ("monitoring", None)],
        [("inspection", None), ("solid_spray", "activated_carbon"), ("monitoring", None)]],
    "damaged_tank": [
        [("inspection", None), ("liquid_spray", "water"), ("fixing", None),
         ("monitoring", None)]],
}


def _plain(scheme):
    """Action steps in plan order (step_1, step_2, ...), as (skill, resource)."""
    actions = sorted((s for s in scheme.steps if s.kind == "action"),
                     key=lambda s: int(s.id.removeprefix("step_")))
    return [(s.skill, s.resource) for s in actions]


@pytest.mark.parametrize("task_type", sorted(EXPECTED))
def test_every_task_type_gets_its_alternatives(task_type, domain, alpha, assert_sound):
    """Each table S3 task yields valid schemes, one per alternative of its plan."""
    task = TaskRequest("t", domain.task(task_type).description, task_type, (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, alpha, ALL_RESOURCES)
    assert [_plain(s) for s in result.schemes] == EXPECTED[task_type]
    assert not result.used_llm and result.reasoner == OFFLINE_REASONER_NAME
    for scheme in result.schemes:
        assert "no LLM" in scheme.reasoner and NO_LLM_NOTE in scheme.notes
        assert scheme.plan_id == task_type
        assert_sound(scheme, domain, alpha, ALL_RESOURCES)
    # Table S3's robot counts, capped by the group's capable robots.
    for scheme in result.schemes:
        for step in scheme.steps:
            wanted = domain.task(task_type).robot_count(step.skill)
            assert step.robots == min(wanted, alpha.capable(step.skill))


def test_dependencies_follow_the_plan(domain, alpha):
    """Steps chain in plan order; 'throughout, monitor' waits only for the first step."""
    task = TaskRequest("t", "electrical flame", "high-voltage_electrical_flame", (0.0, 0.0))
    scheme = SchemeGenerator(domain).generate(task, alpha, ALL_RESOURCES).schemes[0]
    deps = {s.skill: s.depends_on for s in scheme.steps}
    assert deps == {"inspection": (), "operation": ("step_1",), "monitoring": ("step_1",)}
    assert [len(layer) for layer in scheme.layers()] == [1, 2]


def test_missing_resources_become_exploration(domain, alpha, assert_sound):
    """With nothing seen, the valve and water schemes explore first, at the candidates."""
    context = PerceptionContext(candidate_locations={"*": ((50.0, 60.0),)})
    task = TaskRequest("t", "gas flame", "alkane_gas_flame", (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, alpha, context)
    for scheme, resource in zip(result.schemes, ("valve", "water"), strict=True):
        explore = [s for s in scheme.steps if s.kind == "exploration"]
        assert [(s.resource, s.candidate_locations) for s in explore] == [
            (resource, ((50.0, 60.0),))]
        assert_sound(scheme, domain, alpha, context)


def test_group_without_a_skill_loses_that_scheme(domain, assert_sound):
    """An aerial group cannot operate the valve: only the water scheme remains."""
    air = GroupProfile.from_spec(domain.groups["air"])
    task = TaskRequest("t", "gas flame", "alkane_gas_flame", (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, air, ALL_RESOURCES)
    assert [_plain(s) for s in result.schemes] == [EXPECTED["alkane_gas_flame"][1]]
    dropped = [e for e in result.events if e.kind == "dropped_scheme"]
    assert dropped and "no robot of group 'air' has skill 'operation'" in dropped[0].detail


def test_group_that_can_do_nothing_gets_no_scheme(domain):
    """No valid scheme at all is an empty result with an event, never an invalid scheme."""
    air = GroupProfile.from_spec(domain.groups["air"])
    task = TaskRequest("t", "person under rubble", "trapped_person", (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, air, ALL_RESOURCES)
    assert result.schemes == ()
    assert any(e.kind == "no_feasible_scheme" for e in result.events)


def test_task_type_inferred_from_description(domain, alpha):
    """Without a task type, the top retrieved plan decides it (and says so)."""
    task = TaskRequest("t", "a poisoned worker needs help", None, (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, alpha, ALL_RESOURCES)
    assert result.schemes[0].task_type == "poisoned_person"
    assert any(e.kind == "task_type_inferred" for e in result.events)


def test_plan_reader_phrasings(domain):
    """Either/or, one-is/the-other, alternatively, if-feasible and goal clauses are read."""
    def read(text):
        return [[(a.skill, a.resource) for a in v] for v in read_plan(text, domain)]

    assert read("First inspect. Either shut off the valve or spray water.") == [
        [("inspection", None), ("operation", "valve")],
        [("inspection", None), ("liquid_spray", "water")]]
    assert read("Two approaches can be considered: one is to shut off valves, and the other "
                "is to use water spray.") == [[("operation", "valve")],
                                              [("liquid_spray", "water")]]
    assert read("Cover it with asbestos felt, thereby cutting off the oxygen supply.") == [
        [("laying", "asbestos_felt")]]
    assert read("If feasible, ignite the gas, then apply activated carbon.") == [
        [("ignition", None), ("solid_spray", "activated_carbon")],
        [("solid_spray", "activated_carbon")]]
    assert read("Administer oxygen. Monitor until the person is rescued.") == [
        [("gas_spray", "oxygen"), ("monitoring", None)]]
    assert read("Nothing here names a skill.") == []
    concurrent = read_plan("Inspect. Throughout, monitor the site.", domain)[0]
    assert concurrent == [Action("inspection"), Action("monitoring", None, True)]


def test_unreadable_plan_falls_back_to_table_s3(domain, alpha):
    """A plan with no recognisable action uses the task's required skills of table S3."""
    from ltlswarm.planners.subtasks.offline import OfflineReasoner

    plan = domain.plans_for("trapped_person")[0]
    blank = type(plan)(plan.id, plan.task_type, "Do what must be done.")
    answer, notes = OfflineReasoner().propose(blank, "trapped_person", domain)
    skills = [s["required_skill"] for s in answer["schemes"][0]["steps"]]
    assert skills == ["inspection", "cleanup", "rescue", "monitoring"]
    assert any("table S3" in n for n in notes)


def test_assignment_export(domain, alpha, seen_water):
    """Schemes convert to planners/assignment subtasks with prefixed ids and `after`."""
    from ltlswarm.planners.assignment.instance import parse_instance

    task = TaskRequest("fire1", "gas flame", "alkane_gas_flame", (5.0, 6.0))
    result = SchemeGenerator(domain).generate(task, alpha, seen_water)
    subtasks = [s for scheme in result.schemes
                for s in to_assignment_subtasks(scheme, task, seen_water)]
    ids = {s["id"] for s in subtasks}
    assert all(a in ids for s in subtasks for a in s["after"])
    water = next(s for s in subtasks if s["resource"] == "water")
    assert water["resource_location"] == [3.0, 4.0] and water["location"] == [5.0, 6.0]
    robots = [{"id": r.robot_id, "skills": sorted(r.skills), "position": [0.0, 0.0],
               "speed": 2.0} for r in alpha.robots]
    instance = parse_instance({"time": 0.0, "robots": robots, "subtasks": subtasks,
                               "uncertainty_budget": 1.0})
    assert len(instance.subtasks) == len(subtasks)
    with pytest.raises(ValueError, match="no location"):
        to_assignment_subtasks(result.schemes[0], TaskRequest("x", "y"))


async def test_generate_async_runs_retrieval_off_the_loop(domain, alpha):
    """Retrieval runs in a worker thread; concurrent generations both succeed."""
    import asyncio
    import threading

    from ltlswarm.drivers.llm import scheme_generator
    from ltlswarm.planners.subtasks.retrieval import KeywordRetriever

    threads = []

    class Recording(KeywordRetriever):
        def search(self, query, k=3):
            threads.append(threading.get_ident())
            return super().search(query, k)

    generator = scheme_generator(domain, Recording(domain.plans))
    tasks = [TaskRequest(f"t{i}", text, None, (0.0, 0.0))
             for i, text in enumerate(["gas flame", "damaged storage tank"])]
    results = await asyncio.gather(*(generator.generate_async(t, alpha, ALL_RESOURCES)
                                     for t in tasks))
    assert all(r.schemes for r in results)
    assert threads and threading.get_ident() not in threads


def test_regeneration_after_failed_exploration(domain, alpha):
    """Fig. 3B: the felt was not found, so only the water scheme is offered."""
    context = PerceptionContext(resources=(ResourceSighting("water", (1.0, 1.0)),),
                                unavailable=frozenset({"asbestos_felt"}))
    task = TaskRequest("t", "liquid flame", "high_temp_liquid_flame", (0.0, 0.0))
    result = SchemeGenerator(domain).generate(task, alpha, context)
    assert [_plain(s) for s in result.schemes] == [EXPECTED["high_temp_liquid_flame"][1]]
    assert any("searched for and not found" in e.detail for e in result.events)


def test_scheme_estimates(domain, alpha):
    """Critical path and success estimate follow the DAG (checked by hand)."""
    from ltlswarm.planners.subtasks.validation import Origin, validate_answer

    answer = {"schemes": [{"steps": [
        {"id": "a", "required_skill": "inspection", "resource": "", "dependency": [],
         "duration": 10, "success": 0.9},
        {"id": "b", "required_skill": "monitoring", "resource": "", "dependency": ["a"],
         "duration": 30, "success": 0.8},
        {"id": "c", "required_skill": "rescue", "resource": "", "dependency": ["a"],
         "duration": 5, "success": 0.5}]}]}
    task = TaskRequest("t", "x", "trapped_person", (0.0, 0.0))
    (scheme,) = validate_answer(answer, task, alpha, PerceptionContext(), domain,
                                Origin("test", False)).schemes
    assert scheme.critical_path_s() == 40.0
    assert abs(scheme.success_estimate() - 0.9 * 0.8 * 0.5) < 1e-12
    assert scheme.to_dict()["critical_path_s"] == 40.0


def test_missing_embedding_model_falls_back_to_keywords(domain, alpha, tmp_path):
    """An embedding model that is not on disk degrades retrieval, with an event."""
    from ltlswarm.drivers.llm.embedding import EmbeddingRetriever

    retriever = EmbeddingRetriever(domain.plans, "no-such/model", cache_dir=tmp_path)
    task = TaskRequest("t", "gas flame", "alkane_gas_flame", (0.0, 0.0))
    result = SchemeGenerator(domain, retriever).generate(task, alpha, ALL_RESOURCES)
    assert result.schemes and any(e.kind == "retrieval_fallback" for e in result.events)
