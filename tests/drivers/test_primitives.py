"""Skill primitives per platform, the kinematic driver, and driver construction from config."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import pytest

from ltlswarm.drivers.base import Health, OutcomeStatus, Site
from ltlswarm.drivers.config import make_driver
from ltlswarm.drivers.kinematic import KinematicDriver
from ltlswarm.drivers.mavlink_driver import MavlinkDriver
from ltlswarm.drivers.primitives import (
    OPERATE,
    SkillRefused,
    Step,
    execute_plan,
    perform_skill,
    plan_skill,
)
from ltlswarm.drivers.quadruped.driver import QuadrupedDriver
from ltlswarm.drivers.quadruped.server import QuadrupedServer
from ltlswarm.drivers.sitl.server import SitlServer
from ltlswarm.planners.subtasks.domain import build_domain, load_domain
from ltlswarm.planners.subtasks.domain_model import PRIMITIVES

from helpers.paper_tables import TABLE_S2

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)

ALL_SKILLS = set().union(*TABLE_S2.values())


def test_every_skill_plans_exactly_where_table_s2_allows() -> None:
    """All 17 × 5 (skill, robot type) pairs: planned iff table S2 lists the skill, else refused."""
    assert len(ALL_SKILLS) == 17
    site = Site(40.0, 30.0)
    for robot_type, skills in TABLE_S2.items():
        for skill in sorted(ALL_SKILLS):
            if skill in skills:
                plan = plan_skill(skill, robot_type, site, seconds=5)
                assert plan.steps and plan.duration_s > 0
            else:
                with pytest.raises(SkillRefused, match="lacks skill"):
                    plan_skill(skill, robot_type, site)


def test_skill_names_match_the_domain() -> None:
    """The domain loader's skill names are table S2's."""
    assert set(load_domain().skills) == ALL_SKILLS


def test_aliases_and_unknown_names() -> None:
    """'inspect' resolves to inspection; unknown skills and robot types are refused by name."""
    assert plan_skill("inspect", "ugv", Site(1, 1)).skill == "inspection"
    with pytest.raises(SkillRefused, match="unknown skill 'teleport'"):
        plan_skill("teleport", "ugv", Site(1, 1))
    with pytest.raises(SkillRefused, match="unknown robot type"):
        plan_skill("inspection", "submarine", Site(1, 1))
    with pytest.raises(SkillRefused, match="seconds"):
        plan_skill("inspection", "ugv", Site(1, 1), seconds=-3)
    with pytest.raises(SkillRefused,
                       match="operation target must be one of valve, switch, got 'door'"):
        plan_skill("operation", "dog", Site(1, 1), target="door")


def test_liquid_spray_on_multirotor_is_takeoff_goto_hold_spray() -> None:
    """The brief's example: go to the site, hold at altitude, spray for d seconds."""
    plan = plan_skill("liquid_spray", "uav", Site(30, 40), seconds=12, altitude=8)
    assert [s.kind if s.kind != "perform" else s.action for s in plan.steps] == \
        ["takeoff", "goto", "hold", "actuate"]
    assert plan.steps[1].site == Site(30, 40, 8)
    assert plan.steps[3].args == {"payload": "liquid_sprayer", "seconds": 12}
    # duration oracle: climb 8 m at 1.5 m/s, fly the 3-D distance at 2 m/s, spray 12 s
    expected = 8 / 1.5 + math.dist((0, 0, 8), (30, 40, 8)) / 2.0 + 12
    assert math.isclose(plan.duration_s, expected)


def test_ground_and_legged_plans() -> None:
    """Ground robots drive to the site at z=0; the dog's rescue actuates its payload (the
    bridge's tool), its operation operates the domain's first fixed resource by default."""
    plan = plan_skill("solid_spray", "tugv", Site(6, 8, 5), start=Site(0, 0), seconds=4)
    assert plan.steps[0].site == Site(6, 8, 0) and math.isclose(plan.duration_s, 5 + 4)
    walk = Step("goto", site=Site(3, 4, 0), duration_s=2.5)
    assert plan_skill("rescue", "dog", Site(3, 4)).steps == (
        walk, Step("perform", "actuate", {"payload": "rescue", "seconds": 40.0}, duration_s=40.0))
    assert plan_skill("operation", "dog", Site(3, 4)).steps == (
        walk, Step("perform", "operate", {"target": "valve", "seconds": 15.0}, duration_s=15.0))
    carry = plan_skill("transportation", "ugv", Site(0, 0), pickup=(10, 0), dropoff=(10, 10),
                       seconds=6)
    assert [s.site for s in carry.steps if s.kind == "goto"] == [Site(10, 0), Site(10, 10)]
    assert [s.args for s in carry.steps if s.kind == "perform"] == \
        [{"payload": "loader", "seconds": 3.0}] * 2
    assert math.isclose(carry.duration_s, 5 + 3 + 5 + 3)


# a made-up domain: a pumping skill (work, payload pump) and a closing skill that operates a
# fixed gate (the sandbag it also uses is portable, the hose is another skill's)
FLOOD = build_domain({
    "skills": {"pumping": {"payload": "pump", "duration_s": 12.0},
               "closing": {"primitive": "operate", "duration_s": 6.0}},
    "robot_types": {
        "walker": {"platform": "quadruped", "max_speed_mps": 1.0,
                   "skills": ["pumping", "closing"]},
        "drone": {"platform": "multirotor", "max_speed_mps": 2.0, "skills": ["closing"]}},
    "resources": {"hose": {"used_by": ["pumping"]},
                  "gate": {"used_by": ["closing"], "portable": False, "aliases": ["sluice"]},
                  "sandbag": {"used_by": ["closing"], "portable": True}},
    "tasks": {},
})


def test_primitives_of_a_domain_given_as_data() -> None:
    """A domain's own skills plan by their primitive: work actuates the skill's payload,
    operate operates its fixed resource (default, or named by an alias) on a legged robot
    and actuates the skill's payload elsewhere."""
    site = Site(3, 4)
    walk = Step("goto", site=Site(3, 4, 0), duration_s=5.0)
    assert plan_skill("pumping", "walker", site, domain=FLOOD).steps == (
        walk, Step("perform", "actuate", {"payload": "pump", "seconds": 12.0}, duration_s=12.0))
    operate = (walk, Step("perform", "operate", {"target": "gate", "seconds": 6.0},
                          duration_s=6.0))
    assert plan_skill("closing", "walker", site, domain=FLOOD).steps == operate
    assert plan_skill("closing", "walker", site, domain=FLOOD, target="sluice").steps == operate
    assert plan_skill("closing", "drone", site, domain=FLOOD, seconds=2).steps == (
        Step("perform", "takeoff", {"altitude": 10.0}, duration_s=10.0 / 1.5),
        Step("goto", site=Site(3, 4, 10), duration_s=2.5),
        Step("hold", "hold"),
        Step("perform", "actuate", {"payload": "closing", "seconds": 2}, duration_s=2.0))


@pytest.mark.parametrize("target", ["sandbag", "hose", "door", 7])
def test_operate_target_must_be_a_fixed_resource_of_the_skill(target: object) -> None:
    """A portable resource, another skill's resource, an unknown name: refused, naming the
    allowed targets."""
    with pytest.raises(SkillRefused) as refused:
        plan_skill("closing", "walker", Site(3, 4), domain=FLOOD, target=target)
    assert str(refused.value) == f"closing target must be one of gate, got {target!r}"


def test_operate_skill_without_a_fixed_resource_is_refused() -> None:
    """An operate skill no fixed resource of the domain is used by cannot be planned."""
    bare = build_domain({"skills": {"closing": {"primitive": "operate"}},
                         "robot_types": {"walker": {"platform": "quadruped",
                                                    "skills": ["closing"]}},
                         "tasks": {}})
    with pytest.raises(SkillRefused, match="closing operates a fixed resource, but the domain "
                                           "has none it uses"):
        plan_skill("closing", "walker", Site(3, 4), domain=bare)


def test_plan_skill_knows_every_primitive_of_the_domain_model() -> None:
    """The primitive names plan_skill dispatches on are the domain model's."""
    assert set(PRIMITIVES) == {"work", OPERATE, "search", "carry"}


async def test_made_up_domain_runs_on_a_legged_body() -> None:
    """Both skills of the made-up domain run on a legged kinematic body."""
    body = KinematicDriver("legged1", time_scale=2000.0, period=0.005, legged=True)
    await body.connect()
    for skill in ("pumping", "closing"):
        outcome = await perform_skill(body, "walker", skill, Site(3, 4), domain=FLOOD, seconds=1)
        assert outcome.ok, (skill, outcome)
    assert body.state.distance_to(Site(3, 4)) < 1e-6
    refused = await body.perform("operate", seconds=1)
    assert refused.status is OutcomeStatus.REFUSED
    assert refused.reason == "bad arguments: operate needs a target name, got None"


def test_exploration_is_a_lawnmower_route() -> None:
    """global_exploration sweeps a square: rows alternate direction, route length is the cost."""
    plan = plan_skill("global_exploration", "uheli", Site(0, 0), radius=20, spacing=10)
    route = plan.steps[-1].args["waypoints"]
    assert len(route) == 10 and {p.z for p in route} == {10.0}
    assert route[0].x == -20 and route[1].x == 20 and route[2].x == 20 and route[3].x == -20
    with pytest.raises(SkillRefused, match="too large"):
        plan_skill("global_exploration", "uheli", Site(0, 0), radius=5000, spacing=1)
    # the square's defaults are the skill's: 100 m half-width, lines 20 m apart, 11 lines
    route = plan_skill("global_exploration", "uheli", Site(0, 0)).steps[-1].args["waypoints"]
    assert (len(route), route[0].x, route[0].y, route[-1].y) == (22, -100, -100, 100)


async def test_kinematic_driver_runs_skills_and_refuses_missing_actions() -> None:
    """A kinematic UGV runs solid_spray; a ground body cannot take off for a UAV plan."""
    ugv = KinematicDriver("ugv1", time_scale=50.0)
    await ugv.connect()
    outcome = await perform_skill(ugv, "ugv", "solid_spray", Site(20, -10), seconds=10)
    assert outcome.ok, outcome
    assert ugv.state.distance_to(Site(20, -10)) < 1e-6
    plan = plan_skill("liquid_spray", "uav", Site(5, 5))
    refused = await execute_plan(ugv, plan)
    assert refused.status is OutcomeStatus.REFUSED and "takeoff" in refused.reason
    uav = KinematicDriver("uav1", time_scale=50.0, aerial=True)
    await uav.connect()
    assert (await perform_skill(uav, "uav", "inspection", Site(5, 5), seconds=2)).ok
    assert math.isclose(uav.state.z, 10.0)


async def test_every_planned_skill_executes_on_a_matching_body() -> None:
    """Each (robot type, skill) of table S2 runs to success on a kinematic body of its kind."""
    for robot_type, skills in TABLE_S2.items():
        for skill in sorted(skills):
            body = KinematicDriver(f"{robot_type}-{skill}", time_scale=2000.0, period=0.005,
                                   aerial=robot_type in ("uheli", "uav"),
                                   legged=robot_type == "dog")
            await body.connect()
            outcome = await perform_skill(body, robot_type, skill, Site(8, 6), seconds=1,
                                          radius=6, spacing=3)
            assert outcome.ok, (robot_type, skill, outcome)


async def test_state_stream_follows_the_body() -> None:
    """states() yields successive snapshots while moving, ending at the site."""
    body = KinematicDriver("k", time_scale=20.0)
    await body.connect()
    seen = []

    async def watch() -> None:
        async for state in body.states():
            seen.append(state)
            if state.distance_to(Site(10, 0)) < 1e-6:
                return

    watcher = asyncio.create_task(watch())
    assert (await body.goto(Site(10, 0))).ok
    await asyncio.wait_for(watcher, 2.0)
    xs = [s.x for s in seen]
    assert len(xs) >= 5 and xs == sorted(xs) and xs[-1] == 10.0
    assert all(s.speed <= 2.0 + 1e-9 for s in seen)


async def test_kinematic_failure_injection_fails_running_command() -> None:
    """inject_failure mid-goto: FAILED outcome, failure signal, later commands fail at once."""
    body = KinematicDriver("k", time_scale=1.0)
    await body.connect()
    seen: list[Health] = []
    body.on_failure(lambda health, _reason: seen.append(health))
    task = asyncio.create_task(body.goto(Site(100, 0)))
    await asyncio.sleep(0.2)
    body.inject_failure("motor fault")
    outcome = await task
    assert outcome.status is OutcomeStatus.FAILED and "motor fault" in outcome.reason
    assert seen == [Health.FAILED]
    assert (await body.perform("wait", seconds=1)).status is OutcomeStatus.FAILED


async def test_liquid_spray_on_simulated_copter(copter: SitlServer) -> None:
    """uav liquid_spray over MAVLink: takes off, flies to 8 m over the site, relay on then off."""
    driver = MavlinkDriver("uav1", f"tcp:127.0.0.1:{copter.port}", time_scale=copter.speedup)
    assert (await driver.connect()).ok
    outcome = await perform_skill(driver, "uav", "liquid_spray", Site(12, 9), seconds=5,
                                  altitude=8)
    assert outcome.ok, outcome
    vehicle = copter.vehicle
    assert math.hypot(vehicle.east - 12, vehicle.north - 9) <= 1.0
    assert abs(vehicle.altitude - 8) <= 1.0 and vehicle.relays == {0: 0}
    await driver.close()


async def test_operation_on_simulated_quadruped(quadruped: QuadrupedServer) -> None:
    """dog operation(valve) over the bridge: walk to the valve, operate it."""
    driver = QuadrupedDriver("dog1", port=quadruped.port, time_scale=quadruped.speedup)
    assert (await driver.connect()).ok
    outcome = await perform_skill(driver, "dog", "operation", Site(-8, 6), target="valve",
                                  seconds=4)
    assert outcome.ok, outcome
    assert quadruped.robot.completed == ["operate"]
    assert math.hypot(quadruped.robot.x + 8, quadruped.robot.y - 6) <= 1.0
    await driver.close()


def test_make_driver_from_config_dicts() -> None:
    """Each driver kind builds from a dict; unknown keys and kinds are errors naming them."""
    mav = make_driver({"id": "uav1", "driver": "mavlink", "connection": "tcp:127.0.0.1:5770",
                       "origin": "-35.36,149.16,584", "time_scale": 5})
    assert isinstance(mav, MavlinkDriver) and mav.origin is not None and mav.time_scale == 5
    dog = make_driver({"id": "dog1", "driver": "quadruped", "port": 9101})
    assert isinstance(dog, QuadrupedDriver) and dog.port == 9101
    body = make_driver({"id": "k", "driver": "kinematic", "start": [1, 2], "aerial": True})
    assert isinstance(body, KinematicDriver) and body.state.x == 1 and "takeoff" in body.actions
    with pytest.raises(ValueError, match="unknown mavlink driver settings"):
        make_driver({"driver": "mavlink", "connection": "tcp:127.0.0.1:1", "colour": "red"})
    with pytest.raises(ValueError, match="needs 'connection'"):
        make_driver({"driver": "mavlink"})
    with pytest.raises(ValueError, match="driver must be one of"):
        make_driver({"driver": "ros"})
    with pytest.raises(ValueError, match="time_scale"):
        make_driver({"driver": "kinematic", "time_scale": 0})


async def test_simulated_fleet_of_every_robot_type() -> None:
    """start_fleet: one simulator per robot type, drivers from its configs, all reach sites."""
    from ltlswarm.drivers.fleet import start_fleet

    robots: list[dict[str, Any]] = [{"id": f"{kind}1", "type": kind, "x": 5.0 * i,
                                     "y": -3.0 * i} for i, kind in enumerate(TABLE_S2)]
    fleet = await start_fleet(robots, speedup=10.0)
    try:
        drivers = {rid: make_driver(config) for rid, config in fleet.configs.items()}
        assert {type(d).__name__ for d in drivers.values()} == {"MavlinkDriver", "QuadrupedDriver"}
        connects = await asyncio.gather(*(d.connect() for d in drivers.values()))
        assert all(o.ok for o in connects), connects
        for robot in robots:  # each starts where the fleet put it, in the shared world frame
            state = drivers[robot["id"]].state
            assert math.hypot(state.x - robot["x"], state.y - robot["y"]) < 0.05
        sites = {rid: Site(12.0, 7.0 + i, 9.0) for i, rid in enumerate(drivers)}
        outcomes = await asyncio.gather(*(d.goto(sites[rid]) for rid, d in drivers.items()))
        assert all(o.ok for o in outcomes), outcomes
        for d in drivers.values():
            await d.close()
    finally:
        await fleet.close()
    with pytest.raises(ValueError, match="unknown type"):
        await start_fleet([{"id": "x", "type": "submarine"}])
