"""Simulated vehicles of the deployment: the plan (battery, speed limits) and a robot's
travel through its driver (a goto the vehicle does not make fails the subtask; it never
claims to be there), its patrol and its return home when its edge is silent."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from ltlswarm.actors.deploy.config import load_deploy
from ltlswarm.actors.deploy.parts import robot_actor
from ltlswarm.actors.deploy.process import load_setup, start_lead_s
from ltlswarm.actors.deploy.vehicles import vehicle_plan
from ltlswarm.actors.robot.actor import TRAVEL_ATTEMPTS, RobotActor
from ltlswarm.drivers.base import Outcome, OutcomeStatus, VehicleState
from ltlswarm.drivers.sitl.vehicle import draw_amps
from ltlswarm.protocols.messages import Dispatch, Position, Subtask

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.virtual_time


@pytest.fixture(scope="module")
def setup():  # type: ignore[no-untyped-def]
    """The hard scenario's MissionSetup, as every process builds it."""
    deploy = load_deploy(ROOT / "configs" / "deploy" / "plant.toml")
    return load_setup(deploy, time.time())


def _option(argv: tuple[str, ...], name: str) -> str:
    return argv[argv.index(name) + 1]


def test_plan_sizes_batteries_and_speed_limits_for_the_mission(setup) -> None:  # type: ignore[no-untyped-def]
    """Each copter's battery lasts the robots' lead plus the mission at cruise speed (with
    margin, checked against the sim's current draw); each quadruped's speed limit, in sim and
    driver, is the robot's cruise speed (not the table S2 default of 2 m/s)."""
    speeds = {r.robot_id: r.speed for r in setup.roster.robots}
    flight_s = setup.duration_s + start_lead_s("robots-g1", "simulated") * setup.clock.speedup
    plan = vehicle_plan(setup.roster.robots, setup.platforms(), setup.clock.speedup, flight_s,
                        20000)
    assert [v.port for v in plan] == list(range(20000, 20000 + len(plan)))
    for vehicle in plan:
        speed = speeds[vehicle.robot_id]
        if vehicle.simulator == "copter":
            capacity = float(_option(vehicle.argv, "--battery-mah"))
            lasts_s = capacity / (draw_amps("copter", True, False, speed) * 1000.0 / 3600.0)
            assert flight_s * 1.2 <= lasts_s <= flight_s * 2.0
            assert float(_option(vehicle.argv, "--speed")) == speed
        else:
            assert float(_option(vehicle.argv, "--max-speed")) == speed > 2.0
            assert vehicle.driver["max_speed"] == speed


class _Driver:
    """A driver stand-in whose gotos return the given outcomes in turn."""

    def __init__(self, outcomes: list[Outcome], lose_link: bool = False) -> None:
        import asyncio

        self.outcomes, self.calls = list(outcomes), 0
        self.failed = asyncio.Event()
        self.failure_reason = "no HEARTBEAT for 5.2 s" if lose_link else None
        if lose_link:
            self.failed.set()
        self.state = VehicleState("r")

    async def goto(self, site: Any, **_options: Any) -> Outcome:
        self.calls += 1
        return self.outcomes.pop(0) if self.outcomes else Outcome.success("goto")


def _robot(setup, driver: _Driver) -> tuple[RobotActor, list[tuple[str, str]]]:  # type: ignore[no-untyped-def]
    spec = next(r for r in setup.roster.robots if r.robot_type == "uav")
    robot = robot_actor(setup, spec)
    robot.driver = driver  # type: ignore[assignment]
    reports: list[tuple[str, str]] = []
    robot.progress = lambda _d, state, _f, detail: reports.append((state, detail))  # type: ignore[method-assign]
    return robot, reports


def _dispatch(robot: RobotActor) -> Dispatch:
    subtask = Subtask(subtask_id="t1.s1", task_id="f001", skill="inspection", duration=1.0,
                      location=Position(x=900.0, y=900.0))
    return Dispatch(dispatch_id="d1", robot_id=robot.actor_id, group_id="g1", subtask=subtask,
                    start_at=0.0)


async def test_refused_travel_fails_the_subtask_with_the_vehicles_reason(setup) -> None:  # type: ignore[no-untyped-def]
    """Gotos refused every time (battery empty): tried TRAVEL_ATTEMPTS times, then the subtask
    fails with the vehicle's reason and the robot never works or acts on the world."""
    refusal = Outcome.refused("goto", "ARM FAILED: PreArm: Battery below minimum")
    driver = _Driver([refusal] * TRAVEL_ATTEMPTS)
    robot, reports = _robot(setup, driver)
    await robot.execution.execute(_dispatch(robot))
    assert driver.calls == TRAVEL_ATTEMPTS
    assert reports[0][0] == "pending"
    assert reports[-1][0] == "failed"
    assert "travel failed" in reports[-1][1] and "Battery below minimum" in reports[-1][1]
    assert all(state != "running" for state, _ in reports)


async def test_one_timed_out_goto_is_retried_and_the_subtask_goes_on(setup, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A goto that timed out once (loaded machine) is tried again; the subtask then runs."""
    driver = _Driver([Outcome(OutcomeStatus.TIMEOUT, "goto", "did not finish within 40.0 s")])
    robot, reports = _robot(setup, driver)

    async def applied(_dispatch: Dispatch) -> tuple[str, str]:
        return "succeeded", "inspected"

    monkeypatch.setattr(robot.execution, "_apply", applied)
    await robot.execution.execute(_dispatch(robot))
    assert driver.calls == 2
    assert [state for state, _ in reports] == ["pending", "running", "succeeded"]


async def test_lost_link_during_travel_stops_the_robot(setup) -> None:  # type: ignore[no-untyped-def]
    """A goto that failed because the link went raises (the robot stops, like any failure)."""
    driver = _Driver([Outcome(OutcomeStatus.LINK_LOST, "goto", "no HEARTBEAT")], lose_link=True)
    robot, _reports = _robot(setup, driver)
    with pytest.raises(RuntimeError, match="vehicle lost: no HEARTBEAT"):
        await robot.execution.execute(_dispatch(robot))
    assert driver.calls == 1


class _MovingDriver(_Driver):
    """Gotos take a moment and move the robot there (its position follows, as from states)."""

    def __init__(self, robot_holder: list[RobotActor]) -> None:
        super().__init__([])
        self.sites: list[tuple[float, float]] = []
        self.holder = robot_holder

    async def goto(self, site: Any, **_options: Any) -> Outcome:
        import asyncio

        self.sites.append((site.x, site.y))
        await asyncio.sleep(0.05)
        robot = self.holder[0]
        robot.position = Position(x=site.x, y=site.y, z=robot.position.z)
        return Outcome.success("goto")


async def _idle_sites(setup, robot_type: str, silent: bool, seconds: float = 0.6):  # type: ignore[no-untyped-def]
    import asyncio

    spec = next(r for r in setup.roster.robots if r.robot_type == robot_type)
    robot = robot_actor(setup, spec)
    holder = [robot]
    driver = _MovingDriver(holder)
    robot.driver = driver  # type: ignore[assignment]
    robot.position = Position(x=spec.position[0] + 100.0, y=spec.position[1], z=0.0)
    robot.edge_silent = lambda: silent  # type: ignore[method-assign]
    loop = asyncio.ensure_future(robot._idle_loop())
    await asyncio.sleep(seconds)
    loop.cancel()
    return spec, robot, driver.sites


async def test_idle_aircraft_patrols_and_goes_home_when_its_edge_is_silent(setup) -> None:  # type: ignore[no-untyped-def]
    """An idle aircraft flies its patrol waypoints in turn; while its edge is silent it flies
    to its base instead and stays there (the rendezvous its edge expects)."""
    spec, robot, sites = await _idle_sites(setup, "uav", silent=False)
    route = robot.patrol
    assert len(sites) >= 4 and sites[:4] == [tuple(p) for p in route[:4]]
    spec, robot, sites = await _idle_sites(setup, "uav", silent=True)
    assert sites == [(spec.position[0], spec.position[1])]
    assert robot.mode == "idle"


async def test_idle_quadruped_waits_and_walks_home_when_its_edge_is_silent(setup) -> None:  # type: ignore[no-untyped-def]
    """A legged robot has no patrol: idle, it stays put; cut off, it walks home."""
    _spec, _robot, sites = await _idle_sites(setup, "dog", silent=False)
    assert sites == []
    spec, _robot, sites = await _idle_sites(setup, "dog", silent=True)
    assert sites == [(spec.position[0], spec.position[1])]
