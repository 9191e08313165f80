"""Subtask effects: rules as data decide which skill and resource change which feature."""

from __future__ import annotations

import pytest

from ltlswarm.planners.world.config import read_toml
from ltlswarm.planners.world.effects import EffectRulesError, parse_effect_rules

from helpers.world_helpers import SCENARIOS, domain, world

ROBOTS = {
    "uav1": "uav",
    "uav2": "uav",
    "ugv1": "ugv",
    "tugv1": "tugv",
    "tugv2": "tugv",
    "dog1": "dog",
    "dog2": "dog",
}


def feature(
    fid: str,
    ftype: str,
    x: float = 500.0,
    y: float = 500.0,
    appear: float = 0.0,
    quantity: int | None = None,
) -> str:
    """One [[feature]] table."""
    extra = f"quantity = {quantity}\n" if quantity is not None else ""
    return (
        f'[[feature]]\nid = "{fid}"\ntype = "{ftype}"\nposition = [{x}, {y}]\n'
        f"appear_s = {appear}\n{extra}"
    )


@pytest.fixture
def plant(tmp_path):
    """A small plant: one of each fire, casualties, a leak, a tank, and nearby resources."""
    text = "".join(
        [
            feature("gas", "alkane_gas_flame", 100, 100),
            feature("valve", "valve", 180, 100),
            feature("oil", "high_temp_liquid_flame", 400, 100),
            feature("volt", "high-voltage_electrical_flame", 700, 100),
            feature("switch", "switch", 760, 140),
            feature("trap", "trapped_person", 100, 400),
            feature("poison", "poisoned_person", 400, 400),
            feature("h2s", "hydrogen_sulfide_leakage", 700, 400),
            feature("tank", "damaged_tank", 100, 700),
            feature("water", "water", 500, 500),
            feature("foam", "foam", 520, 500, quantity=1),
            feature("felt", "asbestos_felt", 540, 500),
            feature("oxygen", "oxygen", 560, 500),
            feature("carbon", "activated_carbon", 580, 500),
            feature("net", "metal_net", 600, 500, appear=300.0),
            feature("late_fire", "alkane_gas_flame", 900, 900, appear=200.0),
        ]
    )
    return world(tmp_path, text, robots=ROBOTS)


def test_water_puts_out_an_alkane_gas_flame(plant) -> None:
    """Spraying water on a gas flame extinguishes it and completes the task."""
    result = plant.apply("liquid_spray", "water", "gas", ["uav1"], 10.0)
    assert result.ok and result.completed == ("gas",) and "extinguished" in result.effects
    assert result.resource_id == "water"
    assert plant.feature_status()["gas"].state == "completed"


def test_water_on_a_live_electrical_fire_is_refused_until_power_is_off(plant) -> None:
    """Water on a high-voltage flame is refused; after the switch is operated the fire is out."""
    refused = plant.apply("liquid_spray", "water", "volt", ["uav1"], 10.0)
    assert not refused.ok and "refused" in refused.cause and "conducts" in refused.cause
    assert plant.feature_status(10.0)["volt"].state == "active"
    cut = plant.apply("operation", "switch", "volt", ["dog1"], 20.0)
    assert cut.ok and cut.completed == ("volt",) and cut.resource_id == "switch"


def test_operating_a_valve_feature_acts_on_the_fire_it_feeds(plant) -> None:
    """Targeting the valve itself shuts the gas to fires within the control radius."""
    result = plant.apply("operation", "", "valve", ["dog1"], 5.0)
    assert result.ok and result.affected == ("gas",) and result.completed == ("gas",)
    again = plant.apply("operation", "", "valve", ["dog1"], 6.0)
    assert again.ok and again.affected == () and "no task within" in again.cause


def test_rescue_needs_the_debris_cleared_first(plant) -> None:
    """A trapped person is rescued only after cleanup (rule `needs`)."""
    early = plant.apply("rescue", "", "trap", ["dog1"], 10.0)
    assert not early.ok and "needs cleared" in early.cause
    assert plant.apply("cleanup", "", "trap", ["tugv1", "tugv2"], 20.0).ok
    assert plant.apply("rescue", "", "trap", ["dog1"], 30.0).completed == ("trap",)


def test_a_poisoned_person_needs_treatment_and_rescue(plant) -> None:
    """Rescue alone does not complete a poisoning; oxygen too does."""
    first = plant.apply("rescue", "", "poison", ["dog1"], 10.0)
    assert first.ok and first.completed == ()
    second = plant.apply("gas_spray", "oxygen", "poison", ["uav1"], 20.0)
    assert second.completed == ("poison",)


@pytest.mark.parametrize(
    ("fid", "steps"),
    [
        ("oil", [("laying", "asbestos_felt", ["tugv1", "tugv2"])]),
        ("h2s", [("ignition", "", ["ugv1"]), ("solid_spray", "activated_carbon", ["ugv1"])]),
        ("tank", [("liquid_spray", "water", ["ugv1"]), ("fixing", "", ["dog1"])]),
    ],
)
def test_expert_schemes_complete_their_tasks(plant, fid: str, steps: list) -> None:
    """The authors' expert schemes, applied in order, complete the task at their last step."""
    results = [
        plant.apply(skill, res, fid, robots, 10.0 + i)
        for i, (skill, res, robots) in enumerate(steps)
    ]
    assert all(r.ok for r in results), [r.cause for r in results]
    assert results[-1].completed == (fid,)
    assert all(r.completed == () for r in results[:-1])


def test_inspection_and_monitoring_record_but_do_not_complete(plant) -> None:
    """Common rules record effects on any task without completing it."""
    result = plant.apply("inspection", "", "gas", ["uav1", "uav2"], 1.0)
    assert result.ok and result.effects == ("inspected",) and result.completed == ()
    assert plant.feature_status(1.0)["gas"].effects == ("inspected",)


@pytest.mark.parametrize(
    ("args", "cause"),
    [
        (("liquid_spray", "water", "trap", ["uav1"]), "has no effect on trapped_person"),
        (("dance", "", "gas", ["uav1"]), "unknown skill"),
        (("liquid_spray", "lava", "gas", ["uav1"]), "unknown resource"),
        (("liquid_spray", "water", "nowhere", ["uav1"]), "unknown feature"),
        (("liquid_spray", "water", "late_fire", ["uav1"]), "not present yet"),
        (("liquid_spray", "water", "gas", ["ghost"]), "unknown robot"),
        (("liquid_spray", "water", "gas", []), "no robot"),
        (("fixing", "", "tank", ["uav1"]), "lacks skill fixing"),
        (("cleanup", "", "trap", ["tugv1"]), "needs 2 robots"),
        (("laying", "metal_net", "volt", ["tugv1"]), "no metal_net available"),
    ],
)
def test_failed_actions_say_why(plant, args, cause: str) -> None:
    """Every failing action is a result with a cause, never an exception."""
    result = plant.apply(*args, 10.0)
    assert not result.ok and cause in result.cause, result.cause
    assert plant.feature_status(10.0)["gas"].state == "active"


def test_robot_must_be_within_action_range(plant) -> None:
    """A robot far from the feature cannot act on it."""
    result = plant.apply(
        "liquid_spray", "water", "gas", ["uav1"], 10.0, positions={"uav1": (400.0, 400.0)}
    )
    assert not result.ok and "action range" in result.cause
    ok = plant.apply(
        "liquid_spray", "water", "gas", ["uav1"], 10.0, positions={"uav1": (110.0, 95.0, 5.0)}
    )
    assert ok.ok


def test_finite_resources_are_used_up(plant) -> None:
    """A foam instance with one use extinguishes one fire, then is gone."""
    first = plant.apply("liquid_spray", "foam", "gas", ["uav1"], 10.0, resource_id="foam")
    assert first.ok and plant.feature_status(10.0)["foam"].state == "used_up"
    second = plant.apply("liquid_spray", "foam", "oil", ["uav1"], 11.0, resource_id="foam")
    assert not second.ok and "not available" in second.cause


def test_fixed_resource_must_be_near_the_task(plant) -> None:
    """A switch 660 m away is out of reach of the fire (fixed resources act locally)."""
    result = plant.apply("operation", "switch", "gas", ["dog1"], 10.0, resource_id="switch")
    assert not result.ok and "acts within" in result.cause


def test_aliases_resolve_to_canonical_names(plant) -> None:
    """Table S3 skill names (inspect, fix) and resource aliases work like the S2 names."""
    assert plant.apply("fix", "", "tank", ["dog1"], 10.0).completed == ("tank",)
    assert plant.apply("inspect", "", "gas", ["uav1", "uav2"], 10.0).ok


def test_snapshot_is_json_ready(plant) -> None:
    """The snapshot lists every feature and application as plain JSON values."""
    import json

    plant.apply("liquid_spray", "water", "gas", ["uav1"], 10.0)
    snap = json.loads(json.dumps(plant.snapshot(10.0)))
    assert snap["tasks_completed"] == 1 and len(snap["features"]) == len(plant.features)
    assert snap["applications"][0]["completed"] == ["gas"]


def test_shipped_effect_rules_cover_every_task_type() -> None:
    """The shipped rules parse against the domain and name every task type."""
    d = domain()
    rules = parse_effect_rules(
        read_toml(SCENARIOS / "effects_plant.toml"),
        list(d.skills),
        list(d.resources),
        list(d.task_types()),
    )
    assert set(rules.tasks) == set(d.task_types())


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"tasks": {"volcano": {"requires": ["x"]}}}, "not a task type"),
        ({"common": [{"skill": "juggling", "effects": ["x"]}]}, "not a skill"),
        ({"common": [{"skill": "rescue", "resource": "gold", "effects": ["x"]}]}, "not a resource"),
        ({"common": [{"skill": "rescue"}]}, "exactly one"),
        ({"common": [{"skill": "rescue", "effects": ["x"], "colour": 1}]}, "unknown fields"),
        ({"tasks": {"damaged_tank": {"requires": ["sealed"], "rules": []}}}, "no rule produces"),
        ({"weather": {}}, "unknown tables"),
    ],
)
def test_malformed_effect_rules_are_named(data, message: str) -> None:
    """Bad effect rules raise EffectRulesError naming what is wrong."""
    d = domain()
    with pytest.raises(EffectRulesError, match=message):
        parse_effect_rules(data, list(d.skills), list(d.resources), list(d.task_types()))


def test_robots_acting_one_by_one_add_up_within_the_join_window(plant) -> None:
    """Two tracked robots clearing debris in separate calls count as the 2 table S3 asks for."""
    first = plant.apply("cleanup", "", "trap", ["tugv1"], 10.0)
    assert not first.ok and first.pending and "1 so far" in first.cause
    second = plant.apply("cleanup", "", "trap", ["tugv2"], 40.0)
    assert second.ok and second.robots == ("tugv1", "tugv2") and second.effects == ("cleared",)


def test_contributions_expire_after_the_join_window(plant) -> None:
    """A helper arriving after the join window does not complete an earlier robot's part."""
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 10.0).pending
    late = plant.apply("cleanup", "", "trap", ["tugv2"], 10.0 + 61.0)
    assert late.pending and "1 so far (tugv2)" in late.cause


def test_a_partner_asking_again_gets_its_teams_result_once(plant) -> None:
    """The first robot's second question (rejoin) after the team acted gets the joint
    result, marked joined, without the effects counted again; the task stays one."""
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 10.0).pending
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 12.0, rejoin=True).pending
    team = plant.apply("cleanup", "", "trap", ["tugv2"], 20.0)
    assert team.ok and team.robots == ("tugv1", "tugv2") and not team.joined
    again = plant.apply("cleanup", "", "trap", ["tugv1"], 22.0, rejoin=True)
    assert again.ok and again.joined and again.robots == ("tugv1", "tugv2")
    assert again.effects == () and again.completed == ()


def test_a_robot_whose_partners_never_came_fails_once_the_window_passed(plant) -> None:
    """Asking again past the join window of its first question: failed, not pending, and
    why; a new attempt afterwards starts a window of its own."""
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 10.0).pending
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 69.0, rejoin=True).pending
    late = plant.apply("cleanup", "", "trap", ["tugv1"], 71.0, rejoin=True)
    assert not late.ok and not late.pending
    assert "needs 2 robots; no partner joined tugv1 within 60 s" in late.cause
    fresh = plant.apply("cleanup", "", "trap", ["tugv1"], 72.0)
    assert fresh.pending and "1 so far (tugv1)" in fresh.cause
    assert plant.apply("cleanup", "", "trap", ["tugv2"], 100.0).ok


def test_a_robot_that_left_a_joint_action_no_longer_counts(plant) -> None:
    """tugv1 waits, then is taken off the step (leave): tugv2 arriving next does not make
    a team with it; leaving leaves no application in the history."""
    assert plant.apply("cleanup", "", "trap", ["tugv1"], 10.0).pending
    before = len(plant.applications())
    left = plant.apply("cleanup", "", "trap", ["tugv1"], 12.0, leave=True)
    assert not left.ok and not left.pending and left.cause == "left the joint cleanup"
    assert len(plant.applications()) == before
    alone = plant.apply("cleanup", "", "trap", ["tugv2"], 14.0)
    assert alone.pending and "1 so far (tugv2)" in alone.cause
    nothing = plant.apply("cleanup", "", "trap", ["tugv1"], 15.0, leave=True)
    assert nothing.cause == "nothing to leave"


def test_the_world_says_a_task_is_completed_from_its_state(plant) -> None:
    """is_completed reads the world's state: false until every effect holds."""
    assert not plant.is_completed("trap")
    assert not plant.is_completed("no such feature")


def test_locate_finds_the_nearest_present_instance(plant) -> None:
    """locate() returns the nearest present feature of a type, honouring range and time."""
    assert plant.locate("water", (0.0, 0.0), 0.0).feature_id == "water"
    assert plant.locate("metal_net", (600.0, 500.0), 100.0) is None
    assert plant.locate("metal net", (600.0, 500.0), 300.0).feature_id == "net"
    assert plant.locate("water", (0.0, 0.0), 0.0, within_m=100.0) is None


def test_breadth_first_plans_agree_with_the_fixed_point_oracle() -> None:
    """plan_steps (search through evaluate) and achievable (fixed point) agree for every task
    type and every subset of the nine resource types; every plan really completes the task."""
    import itertools

    from ltlswarm.planners.world.effects import plan_steps

    d = domain()
    rules = parse_effect_rules(
        read_toml(SCENARIOS / "effects_plant.toml"),
        list(d.skills),
        list(d.resources),
        list(d.task_types()),
    )
    names = sorted(d.resources)
    for task_type in d.task_types():
        for size in range(len(names) + 1):
            for subset in itertools.combinations(names, size):
                available = frozenset(subset)
                steps = plan_steps(rules, task_type, available)
                assert (steps is not None) == rules.achievable(task_type, available)
                if steps is not None:
                    state: frozenset[str] = frozenset()
                    for skill, resource in steps:
                        assert resource == "" or resource in available
                        verdict = rules.evaluate(task_type, skill, resource, state)
                        assert verdict.ok
                        state |= set(verdict.effects)
                    assert rules.is_complete(task_type, state)


def test_random_action_sequences_keep_the_world_consistent(tmp_path) -> None:
    """Whatever robots do, completed tasks hold their required effects, stocks never go
    negative, and nothing un-completes."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from helpers.world_helpers import write_scenario

    d = domain()
    scenario_path = write_scenario(
        tmp_path,
        "".join(
            [
                feature("gas", "alkane_gas_flame", 100, 100),
                feature("valve", "valve", 150, 100),
                feature("volt", "high-voltage_electrical_flame", 300, 100),
                feature("switch", "switch", 320, 120),
                feature("trap", "trapped_person", 100, 400),
                feature("poison", "poisoned_person", 400, 400),
                feature("foam", "foam", 520, 500, quantity=2),
                feature("water", "water", 500, 500),
                feature("oxygen", "oxygen", 560, 500, quantity=1),
            ]
        ),
    )
    targets = ["gas", "valve", "volt", "switch", "trap", "poison", "foam"]
    skills = sorted(d.skills)
    resources = ["", *sorted(d.resources)]
    robots = sorted(ROBOTS)

    @settings(max_examples=60, deadline=None)
    @given(
        st.lists(
            st.tuples(
                st.sampled_from(skills),
                st.sampled_from(resources),
                st.sampled_from(targets),
                st.lists(st.sampled_from(robots), min_size=1, max_size=3),
            ),
            max_size=25,
        )
    )
    def run(actions: list) -> None:
        from ltlswarm.planners.world import World

        built = World.from_config(scenario_path, d)
        built.robots = dict(ROBOTS)
        done: dict[str, float] = {}
        for t, (skill, resource, target, team) in enumerate(actions):
            built.apply(skill, resource, target, team, float(t))
            for fid, status in built.feature_status(float(t)).items():
                if status.remaining is not None:
                    assert status.remaining >= 0
                if status.kind == "task" and status.state == "completed":
                    spec = built.scenario.effects.tasks[status.type]
                    assert set(spec.requires) <= set(status.effects)
                    assert done.setdefault(fid, status.completed_at) == status.completed_at
                assert fid not in done or status.state == "completed"

    run()
