"""Simulated vehicles of a mission deployment, and the mission robot that drives one.

With `vehicles = "simulated"` in a mission deploy config, every helicopter and multirotor
flies a MAVLink copter simulator (`ltlswarm sitl --type copter`) and every legged robot
walks a quadruped simulator (`ltlswarm quadruped-sim`), each its own OS process started by
deploy; wheeled and tracked ground robots keep their kinematic body.

- `vehicle_plan(setup, base_port)` -> one `Vehicle` per simulated robot: its simulator's
  command line (port `base_port + k` for the k-th such robot in swarm order, home at the
  robot's start, the robot type's cruise speed as the vehicle's speed limit, the mission's
  speed-up; a copter's battery sized by `ltlswarm.drivers.sitl.vehicle.battery_for` to fly at
  cruise speed from the robots' start to the mission's end with a 1.5 margin, as the
  demo's kinematic bodies never run flat) and the `ltlswarm.drivers.config.make_driver` config the
  robot uses to reach it. Deploy and the robots processes compute the same plan from the
  same setup.
- `DrivenMissionRobot`: a `MissionRobot` whose travel (`_travel_to`) and idle moves go
  through the driver (`_idle_loop`: the patrol loop, or back to base while its edge is
  silent, as MissionRobot's rendezvous); its published position is the vehicle's (x, y)
  from the driver's state stream. A goto the vehicle refuses or does not finish (battery empty, mode
  change refused, timeout) is tried `TRAVEL_ATTEMPTS` times, then the subtask fails with
  the driver's reason (`travel failed: ...`) — the robot never claims to be where it is
  not. A lost link (simulator gone) fails the subtask in progress with the driver's
  reason, and the robot stops itself so that its liveliness token vanishes like any
  robot failure.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from dataclasses import dataclass
from typing import Any

from ltlswarm.actors.mission_robot import MissionRobot
from ltlswarm.protocols.messages import Dispatch, Position

SIMULATORS = {"uheli": "copter", "uav": "copter", "dog": "quadruped"}
DEFAULT_BASE_PORT = 15760
TRAVEL_ATTEMPTS = 3
IDLE_TOLERANCE_M = 3.0  # patrol waypoints and the base count as reached this close
BATTERY_MARGIN = 1.5


class TravelFailed(Exception):
    """The vehicle did not get to a subtask's location; the message says why."""


@dataclass(frozen=True)
class Vehicle:
    """One simulated vehicle: how to start it and how its robot reaches it."""

    robot_id: str
    simulator: str  # copter or quadruped
    port: int
    argv: tuple[str, ...]  # ltlswarm arguments of the simulator process
    driver: dict[str, Any]  # make_driver config


def vehicle_plan(setup: Any, base_port: int = DEFAULT_BASE_PORT) -> list[Vehicle]:
    """The simulated vehicles of a setup (see module docstring)."""
    from ltlswarm.actors.mission_process import start_lead_s
    from ltlswarm.drivers.geo import offset
    from ltlswarm.drivers.sitl.server import DEFAULT_HOME
    from ltlswarm.drivers.sitl.vehicle import battery_for

    speedup = setup.clock.speedup
    flight_s = setup.duration_s + start_lead_s("robots-", "simulated") * speedup
    origin = {"lat": DEFAULT_HOME.lat, "lon": DEFAULT_HOME.lon, "alt": DEFAULT_HOME.alt}
    plan: list[Vehicle] = []
    for robot in setup.config.robots:
        simulator = SIMULATORS.get(robot.robot_type)
        if simulator is None:
            continue
        port = base_port + len(plan)
        x, y = robot.position[0], robot.position[1]
        argv: tuple[str, ...]
        driver: dict[str, Any]
        if simulator == "copter":
            home = offset(DEFAULT_HOME, y, x)
            argv = ("sitl", "--type", "copter", "--port", str(port), "--sysid",
                    str(len(plan) % 254 + 1), "--speed", repr(robot.speed), "--speedup",
                    repr(speedup), f"--home={home.lat!r},{home.lon!r},{home.alt!r}",
                    "--battery-mah",
                    repr(round(battery_for("copter", robot.speed, flight_s, BATTERY_MARGIN))))
            driver = {"id": robot.robot_id, "driver": "mavlink", "vehicle_type": "copter",
                      "connection": f"tcp:127.0.0.1:{port}", "max_speed": robot.speed,
                      "origin": origin, "time_scale": speedup}
        else:
            argv = ("quadruped-sim", "--port", str(port), "--speedup", repr(speedup),
                    f"--x={x!r}", f"--y={y!r}", "--max-speed", repr(robot.speed))
            driver = {"id": robot.robot_id, "driver": "quadruped", "port": port,
                      "time_scale": speedup, "max_speed": robot.speed}
        plan.append(Vehicle(robot.robot_id, simulator, port, argv, driver))
    return plan


class DrivenMissionRobot(MissionRobot):
    """A mission robot whose body is a simulated vehicle behind a driver."""

    def __init__(self, *args: Any, driver_config: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._take_body(driver_config)

    @classmethod
    def adopt(cls, robot: MissionRobot, driver_config: dict[str, Any]) -> DrivenMissionRobot:
        """Give a robot built by `MissionSetup.robot` (same arguments as in the demo) a
        driven body, before it starts."""
        robot.__class__ = cls
        assert isinstance(robot, DrivenMissionRobot)
        robot._take_body(driver_config)
        return robot

    def _take_body(self, driver_config: dict[str, Any]) -> None:
        self.driver_config = dict(driver_config)
        self.driver: Any = None
        self._route = self.patrol
        self.patrol = ()  # MissionRobot's kinematic patrol is replaced by _idle_loop

    async def on_start(self) -> None:
        from ltlswarm.drivers.config import make_driver

        self.driver = make_driver(self.driver_config)
        outcome = None
        for _attempt in range(20):  # the simulator process may still be starting
            outcome = await self.driver.connect()
            if outcome.ok:
                break
            await asyncio.sleep(0.5)
        if outcome is None or not outcome.ok:
            raise RuntimeError(f"{self.actor_id}: no vehicle ({outcome and outcome.reason})")
        self.spawn(self._follow_states())
        self.spawn(self._idle_loop())
        await super().on_start()

    async def on_stop(self) -> None:
        if self.driver is not None:
            with contextlib.suppress(Exception):
                await self.driver.close()
        await super().on_stop()

    async def _follow_states(self) -> None:
        async for state in self.driver.states():
            self.position = Position(x=state.x, y=state.y, z=self.position.z)

    async def execute(self, dispatch: Dispatch) -> None:
        """The mission robot's execution; a travel the vehicle did not make fails it."""
        try:
            await super().execute(dispatch)
        except TravelFailed as error:
            self.log.warning("robot.travel_failed", subtask=dispatch.subtask.subtask_id,
                             reason=str(error))
            self._progress(dispatch, "failed", 0.0, f"travel failed: {error}")

    async def _apply(self, dispatch: Dispatch) -> tuple[str, str]:
        state, detail = await super()._apply(dispatch)
        if state == "failed" and " m from " in detail:  # where were we, by whose account?
            location = dispatch.subtask.location
            vehicle = self.driver.state
            self.log.warning("robot.apply_out_of_range", detail=detail,
                             position=(round(self.position.x), round(self.position.y)),
                             vehicle=(round(vehicle.x), round(vehicle.y)),
                             location=location and (round(location.x), round(location.y)))
        return state, detail

    async def _travel_to(self, target: Position) -> None:
        from ltlswarm.drivers.base import Site

        outcome = None
        for _attempt in range(TRAVEL_ATTEMPTS):
            outcome = await self.driver.goto(Site(target.x, target.y), speed=self.spec.speed,
                                             tolerance=2.0)
            if outcome.ok:
                return
            if self.driver.failed.is_set():
                raise RuntimeError(f"vehicle lost: {self.driver.failure_reason}")
            await asyncio.sleep(0.2)
        assert outcome is not None
        raise TravelFailed(f"{outcome.status}: {outcome.reason}")

    def _patrol_step(self) -> None:
        """The kinematic patrol and return-to-base of MissionRobot move `position` by
        themselves; here the vehicle moves (`_idle_loop`) and the driver tells us where."""

    def _idle_goal(self, waypoint: int) -> tuple[float, float, bool] | None:
        """Where an idle robot goes: (x, y, returning) — its base while the edge is silent
        (the rendezvous of MissionRobot), else the patrol's next waypoint; None: stay."""
        if self.edge_silent():
            x, y = self.spec.position[0], self.spec.position[1]
            if math.dist((x, y), (self.position.x, self.position.y)) < IDLE_TOLERANCE_M:
                return None
            return x, y, True
        if not self._route:
            return None
        x, y = self._route[waypoint % len(self._route)]
        return x, y, False

    async def _idle_loop(self) -> None:
        """While idle, go where `_idle_goal` says through the driver; a dispatch supersedes
        it, and so does a change of goal (the edge heard again, or lost)."""
        from ltlswarm.drivers.base import Site

        waypoint = 0
        while not self.driver.failed.is_set():
            goal = None if self.current is not None else self._idle_goal(waypoint)
            if goal is None:
                if self.current is None:
                    self.mode, self.speed = "idle", 0.0
                await asyncio.sleep(0.2)
                continue
            x, y, returning = goal
            self.mode, self.speed = "moving", self.spec.speed
            trip = asyncio.ensure_future(
                self.driver.goto(Site(x, y), speed=self.spec.speed, tolerance=IDLE_TOLERANCE_M))
            while not trip.done():
                await asyncio.wait({trip}, timeout=0.2)
                if not trip.done() and self.current is None and self.edge_silent() != returning:
                    trip.cancel()  # the goal changed; the next goto supersedes this one
            if trip.cancelled():
                continue
            if trip.result().ok and not returning:
                waypoint += 1
            elif not trip.result().ok:
                await asyncio.sleep(0.2)
