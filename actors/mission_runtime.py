"""Build and run every actor of one mission in one process (the demo; tests use it too).

`MissionSetup.load(scenario_path, swarm_path=None, speedup=None, ...)` reads the scenario,
its swarm and the domain and builds: the `World`, the first-run `SwarmConfig` the actors
share (robot speeds from the domain's table S2), one `SchemeGenerator`, and factories for
the world actor, the cloud, five edges (`MissionEdge`), forty robots (`MissionRobot`,
kinematic bodies), the operator and the recorder. `MissionRun(setup, bus)` starts them
under one `Supervisor` on one peer session (loopback, multicast scouting off), runs the
fault schedule of the scenario's `[faults]` table, and stops everything at the end.

The cloud, operator and recorder classes are looked up at run time
(`ltlswarm.actors.mission_cloud` / `ltlswarm.actors.cloud`, `ltlswarm.actors.operator`,
`ltlswarm.actors.recorder`); a caller may pass its own factories instead (the tests'
scripted cloud).

`[faults]` (all optional, simulated seconds):
    kill_busy_robot_at_s = 200.0     # stop a robot that is executing a subtask
    kill_robot = [{ id = "g2_uav1", at_s = 300.0 }]
    malformed_observation_at_s = 60.0   # garbage + a schema-invalid observation
    link_down = [{ group = "g3", from_s = 150.0, to_s = 300.0, base_range_m = 60.0 }]

Every actor gets the run's `DeliverySettings` (actors.outbox): durable outboxes in
`options["outbox_dir"]` (in memory without it), the run's `LinkModel` (`run.links`, where
link faults go) and `RendezvousPlan` (`run.plan`).
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import structlog

from ltlswarm.actors.base import Actor
from ltlswarm.actors.bus import Bus
from ltlswarm.actors.outbox import DeliverySettings, sender_from_key
from ltlswarm.actors.supervisor import RestartPolicy, Supervisor
from ltlswarm.actors.swarm_config import EdgeSpec, RobotSpec, SwarmConfig
from ltlswarm.actors.world import ScenarioConfig, World, load_scenario, load_swarm
from ltlswarm.actors.world import SwarmConfig as WorldSwarm
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.links import LinkModel
from ltlswarm.protocols.rendezvous import RendezvousPlan

log = structlog.get_logger("ltlswarm.mission")
ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "configs" / "scenarios"
Factory = Callable[[], Actor]
# cruise speeds of the simulated bodies (m/s; not from the paper, whose table S2 gives
# none): aircraft fly, ground robots drive; override with [run] speeds_mps in a scenario
DEFAULT_SPEEDS = {"uheli": 15.0, "uav": 10.0, "ugv": 6.0, "tugv": 5.0, "dog": 4.5}
PATROL_RINGS = {"uheli": (230.0,), "uav": (110.0, 330.0)}  # half-sizes of square loops, m


@dataclass
class MissionSetup:
    """Everything a run needs before any actor starts."""

    scenario: ScenarioConfig
    swarm: WorldSwarm
    domain: Any
    config: SwarmConfig
    clock: SimClock
    world: World
    generator: Any
    deployment: str
    options: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def load(
        cls,
        scenario_path: str | Path,
        *,
        swarm_path: str | Path | None = None,
        speedup: float | None = None,
        seed: int | None = None,
        deployment: str = "demo",
        generator: Any = None,
        llm_endpoint: str | None = None,
        llm_model: str | None = None,
        retriever: str = "keyword",
        state_hz: float = 4.0,
        wall_start: float | None = None,
        **options: Any,
    ) -> MissionSetup:
        """Read scenario, swarm and domain; build the world and the shared config."""
        from ltlswarm.planners.subtasks import load_domain

        domain = load_domain()
        scenario = load_scenario(scenario_path, domain)
        swarm_file = swarm_path or scenario.swarm_path
        if swarm_file is None:
            raise ValueError(f"{scenario_path}: the scenario names no swarm and none was given")
        swarm = load_swarm(swarm_file, domain)
        world = World.from_config(scenario, domain, seed=seed, swarm=swarm)
        speed = speedup or scenario.speedup
        run_table = scenario.extra.get("run", {})
        speeds = {**DEFAULT_SPEEDS, **dict(run_table.get("speeds_mps", {}))}
        config = shared_config(swarm, domain, deployment, speed, state_hz, speeds)
        clock = SimClock(wall_start=wall_start or time.time(), speedup=speed)
        if generator is None:
            generator = make_generator(domain, llm_endpoint, llm_model, retriever)
        return cls(
            scenario, swarm, domain, config, clock, world, generator, deployment, dict(options)
        )

    @property
    def duration_s(self) -> float:
        return float(self.options.get("duration_s") or self.scenario.duration_s)

    @property
    def run_table(self) -> Mapping[str, Any]:
        """The scenario's `[run]` table (speeds_mps, resource_reach_m, dispatch_horizon,
        dispatch_objective, dispatch_aging_s)."""
        table = self.scenario.extra.get("run", {})
        return table if isinstance(table, Mapping) else {}

    @property
    def faults(self) -> Mapping[str, Any]:
        table = self.scenario.extra.get("faults", {})
        return table if isinstance(table, Mapping) else {}

    def restart_clock(self, wall_start: float) -> None:
        """Start mission time 0 at `wall_start` (after the slow setup)."""
        self.clock = SimClock(wall_start=wall_start, speedup=self.clock.speedup)

    # ------------------------------------------------------------------ factories
    def world_actor(self) -> Actor:
        from ltlswarm.actors.world.actor import WorldActor

        return WorldActor(self.world, keys=self.config.keys, clock=self.clock)

    def edge(self, spec: EdgeSpec) -> Actor:
        from ltlswarm.actors.mission_edge import MissionEdge

        operator = self.scenario.operator
        return MissionEdge(
            spec,
            config=self.config,
            clock=self.clock,
            domain=self.domain,
            generator=self.generator,
            robot_types={r.id: r.type for r in self.swarm.robots},
            operator_timeouts=operator.get("timeouts", {}),
            confidence_threshold=float(operator.get("low_confidence_threshold", 0.7)),
            control_radius_m=self.scenario.control_radius_m,
            solver_seconds=float(self.options.get("solver_seconds", 0.2)),
            resource_reach_m=float(self.run_table.get("resource_reach_m", math.inf)),
            horizon=int(self.run_table.get("dispatch_horizon", 16)),
            dispatch_objective=str(self.run_table.get("dispatch_objective", "makespan")),
            dispatch_aging_s=_aging(self.run_table.get("dispatch_aging_s", 0.0)),
        )

    def robot(self, spec: RobotSpec) -> Actor:
        from ltlswarm.actors.mission_robot import MissionRobot

        radius = {
            name: (math.inf if res.portable else self.scenario.control_radius_m)
            for name, res in self.domain.resources.items()
        }
        return MissionRobot(
            spec,
            config=self.config,
            clock=self.clock,
            accept_radius_m=radius,
            patrol=self.patrol_route(spec),
        )

    def patrol_route(self, spec: RobotSpec) -> tuple[tuple[float, float], ...]:
        """Aircraft patrol a square loop around their group's base while idle (the k-th
        robot of a type takes the k-th ring); ground robots wait at the base."""
        rings = PATROL_RINGS.get(spec.robot_type, ())
        if not rings:
            return ()
        mates = [
            r.robot_id for r in self.config.members(spec.group) if r.robot_type == spec.robot_type
        ]
        half = rings[mates.index(spec.robot_id) % len(rings)]
        base = self.swarm.groups[spec.group][0].start
        width, height = self.scenario.size_m
        margin = 20.0

        def clip(value: float, top: float) -> float:
            return min(max(value, margin), top - margin)

        x0, x1 = clip(base[0] - half, width), clip(base[0] + half, width)
        y0, y1 = clip(base[1] - half, height), clip(base[1] + half, height)
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))

    def factories(self, extra: Mapping[str, Factory] | None = None) -> dict[str, Factory]:
        """Actor id -> factory: world, edges, robots, plus `extra` (cloud, operator, ...)."""
        result: dict[str, Factory] = {"world": self.world_actor}
        result.update(extra or {})
        for edge in self.config.edges:
            result[edge.edge_id] = _bind(self.edge, edge)
        for robot in self.config.robots:
            result[robot.robot_id] = _bind(self.robot, robot)
        return result


def _with_delivery(factory: Factory, delivery: DeliverySettings) -> Factory:
    def build() -> Actor:
        actor = factory()
        actor.delivery = delivery
        return actor

    return build


def _bind(method: Callable[[Any], Actor], argument: Any) -> Factory:
    return lambda: method(argument)


def shared_config(
    swarm: WorldSwarm,
    domain: Any,
    deployment: str,
    speedup: float,
    state_hz: float = 4.0,
    speeds: Mapping[str, float] | None = None,
) -> SwarmConfig:
    """The first-run `SwarmConfig` of a world swarm: edge `edge_<g>` per group; robot
    speeds from `speeds` (per type), else the domain's table S2 figure."""
    speeds = speeds or {}
    groups = list(swarm.groups)
    robots = tuple(
        RobotSpec(
            robot_id=r.id,
            robot_type=r.type,
            group=r.group,
            position=(r.start[0], r.start[1], 0.0),
            speed=float(speeds.get(r.type, domain.robot_types[r.type].max_speed_mps)),
        )
        for r in swarm.robots
    )
    return SwarmConfig(
        deployment=deployment,
        cloud_id="cloud",
        edges=tuple(EdgeSpec(edge_id=f"edge_{g}", group=g) for g in groups),
        robots=robots,
        state_hz=state_hz,
        status_hz=1.0,
        speedup=speedup,
    )


def make_generator(domain: Any, endpoint: str | None, model: str | None, retriever: str) -> Any:
    """The scheme generator: offline reasoner unless an LLM endpoint is given."""
    from ltlswarm.planners.subtasks.backends import LlmSettings
    from ltlswarm.planners.subtasks.backends import make_generator as build

    settings = None
    if endpoint:
        settings = LlmSettings.from_mapping({"endpoint": endpoint, "model": model})
    else:
        settings = LlmSettings.from_mapping({"backend": "offline"})
    return build(domain=domain, settings=settings, retriever=retriever, llm_budget_s=20.0)


class MissionRun:
    """Start the actors of a setup on a bus, run the faults, stop at the end."""

    def __init__(self, setup: MissionSetup, bus: Bus, extra: Mapping[str, Factory]) -> None:
        self.setup = setup
        self.bus = bus
        self.supervisor = Supervisor(bus, setup.config.keys, RestartPolicy(max_restarts=3))
        self.links, self.plan = LinkModel(), RendezvousPlan()
        self.delivery = DeliverySettings(
            store_dir=setup.options.get("outbox_dir"),
            plan=self.plan,
            links=self.links,
            sender_of=sender_from_key(setup.config.keys, setup.config),
            position_of=self._position_of,
        )
        self.factories = {
            actor_id: _with_delivery(factory, self.delivery)
            for actor_id, factory in setup.factories(extra).items()
        }
        self.faults_done: list[str] = []

    def _position_of(self, robot_id: str) -> tuple[float, float] | None:
        position = getattr(self.actor(robot_id), "position", None)
        return None if position is None else (position.x, position.y)

    def start(self) -> None:
        """Start every actor (world first, robots last)."""
        for actor_id, factory in self.factories.items():
            self.supervisor.start(actor_id, factory)

    def actor(self, actor_id: str) -> Actor | None:
        """The running instance of an actor."""
        return self.supervisor.actors.get(actor_id)

    async def run_faults(self, stop: asyncio.Event) -> None:
        """Apply the scenario's `[faults]` at their simulated times."""
        from ltlswarm.actors.mission_faults import apply_faults, fault_schedule

        def record(name: str, at: float, detail: str) -> None:
            self.faults_done.append(f"{name} at {at:g} s: {detail}")
            log.info("mission.fault", fault=name, at=at, detail=detail)

        schedule = fault_schedule(self.setup.faults, self)
        await apply_faults(schedule, self.setup.clock, stop, record)

    async def stop(self) -> None:
        """Stop every actor."""
        await self.supervisor.stop_all()


def _aging(value: Any) -> float | None:
    """`[run] dispatch_aging_s`: seconds, or 0 (no aging)."""
    return float(value) or None
