"""The one builder: every actor of a mission, the same for the demo and for deploy.

`MissionSetup.load(scenario_path, ...)` reads the scenario, its swarm and the domain and
makes what every actor shares: the `World`, the `Roster` (robot speeds from the scenario's
`[run] speeds_mps` or the domain's cruise speeds), the simulated clock and the scheme generator.
`actors.deploy.parts.factories(setup, run_dir, delivery)` then gives a factory for every
actor id — world, cloud, operator, recorder, one edge per group, every robot — built exactly
one way, whether the demo starts them all in one process (`actors.deploy.run`) or a
deployment starts each in its own (`actors.deploy.process`). `setup.delivery(...)` is the
reliable-delivery settings the actors get (durable outboxes in `<run dir>/outbox`, the
planned contacts, the simulated radio when there is one). `clear_run(run_dir)` empties a run
directory for a fresh mission; a restarted process finds its cloud store and outbox there
and resumes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ltlswarm.actors.runtime.outbox import DeliverySettings, sender_from_key
from ltlswarm.actors.runtime.timebase import wall_time
from ltlswarm.planners.world import ScenarioConfig, World, load_scenario, load_swarm
from ltlswarm.planners.world import SwarmConfig as WorldSwarm
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.links import LinkModel, PositionOf
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import EdgeSpec, RobotSpec, Roster

ROOT = Path(__file__).resolve().parent.parent.parent
SCENARIOS = ROOT / "configs" / "scenarios"
CLOUD_STORE = "cloud.sqlite"


def roster_of(swarm: WorldSwarm, domain: Any, deployment: str, speedup: float,
              state_hz: float = 4.0, speeds: Mapping[str, float] | None = None) -> Roster:
    """The roster of a world swarm: edge `edge_<g>` per group; robot speeds from `speeds`
    (per type), else the domain's cruise speed of the type."""
    speeds = speeds or {}
    robots = tuple(
        RobotSpec(robot_id=r.id, robot_type=r.type, group=r.group,
                  position=(r.start[0], r.start[1], 0.0),
                  speed=float(speeds.get(r.type, domain.robot_types[r.type].cruise_speed)))
        for r in swarm.robots)
    return Roster(deployment=deployment, cloud_id="cloud",
                  edges=tuple(EdgeSpec(edge_id=f"edge_{g}", group=g) for g in swarm.groups),
                  robots=robots, state_hz=state_hz, status_hz=1.0, speedup=speedup)


def clear_run(run_dir: Path) -> None:
    """Empty a run directory of a previous mission's store, outboxes and reports."""
    store = run_dir / CLOUD_STORE
    for leftover in (store, Path(f"{store}-wal"), Path(f"{store}-shm")):
        leftover.unlink(missing_ok=True)
    outboxes = run_dir / "outbox"
    if outboxes.is_dir():
        for leftover in outboxes.glob("*.sqlite*"):
            leftover.unlink(missing_ok=True)


@dataclass
class MissionSetup:
    """Everything a run needs before any actor starts (see the module docstring)."""

    scenario: ScenarioConfig
    swarm: WorldSwarm
    domain: Any
    roster: Roster
    clock: SimClock
    world: World
    generator: Any
    options: dict[str, Any] = field(default_factory=dict)
    bodies: dict[str, dict[str, Any]] = field(default_factory=dict)  # robot -> driver config

    @classmethod
    def load(cls, scenario_path: str | Path, *, swarm_path: str | Path | None = None,
             speedup: float | None = None, seed: int | None = None,
             deployment: str = "demo", generator: Any = None, llm_endpoint: str | None = None,
             llm_model: str | None = None, retriever: str = "keyword", state_hz: float = 4.0,
             wall_start: float | None = None, domain_path: str | Path | None = None,
             **options: Any) -> MissionSetup:
        """Read scenario, swarm and domain (`domain_path`, else the scenario's `[scenario]
        domain`, else the shipped plant); build the world, the roster and the clock."""
        from ltlswarm.planners.subtasks import load_domain
        from ltlswarm.planners.world.config import scenario_domain_path

        domain = load_domain(domain_path or scenario_domain_path(scenario_path))
        scenario = load_scenario(scenario_path, domain)
        swarm_file = swarm_path or scenario.swarm_path
        if swarm_file is None:
            raise ValueError(f"{scenario_path}: the scenario names no swarm and none was given")
        swarm = load_swarm(swarm_file, domain)
        world = World.from_config(scenario, domain, seed=seed, swarm=swarm)
        speed = speedup or scenario.speedup
        run_table = scenario.extra.get("run", {})
        speeds = dict(run_table.get("speeds_mps", {}))
        roster = roster_of(swarm, domain, deployment, speed, state_hz, speeds)
        clock = SimClock(wall_start=wall_start or wall_time(), speedup=speed)
        if generator is None:
            generator = make_generator(domain, llm_endpoint, llm_model, retriever)
        setup = cls(scenario, swarm, domain, roster, clock, world, generator, dict(options))
        setup.bodies = {r.robot_id: setup.kinematic_body(r) for r in roster.robots}
        return setup

    @property
    def duration_s(self) -> float:
        """Simulated seconds of the mission."""
        return float(self.options.get("duration_s") or self.scenario.duration_s)

    @property
    def run_table(self) -> Mapping[str, Any]:
        """The scenario's `[run]` table (speeds_mps, resource_reach_m, dispatch_horizon,
        dispatch_objective, dispatch_aging_s)."""
        table = self.scenario.extra.get("run", {})
        return table if isinstance(table, Mapping) else {}

    @property
    def faults(self) -> Mapping[str, Any]:
        """The scenario's `[faults]` table."""
        table = self.scenario.extra.get("faults", {})
        return table if isinstance(table, Mapping) else {}

    def restart_clock(self, wall_start: float) -> None:
        """Start mission time 0 at `wall_start` (after the slow setup)."""
        self.clock = SimClock(wall_start=wall_start, speedup=self.clock.speedup)

    def delivery(self, run_dir: Path | None, plan: RendezvousPlan | None = None,
                 links: LinkModel | None = None,
                 position_of: PositionOf | None = None) -> DeliverySettings:
        """The reliable-delivery settings of the run's actors (see the module docstring)."""
        return DeliverySettings(
            store_dir=None if run_dir is None else run_dir / "outbox",
            plan=plan or RendezvousPlan(), links=links,
            sender_of=sender_from_key(self.roster.keys, self.roster), position_of=position_of)

    def kinematic_body(self, robot: RobotSpec) -> dict[str, Any]:
        """The in-process body of a robot (see `actors.deploy.vehicles`)."""
        from ltlswarm.actors.deploy.vehicles import kinematic_body

        kind = self.domain.robot_types[robot.robot_type]
        return kinematic_body(robot, self.clock.speedup, self.roster.state_hz,
                              aerial=kind.aerial, legged=kind.legged)

    def platforms(self) -> dict[str, str]:
        """The domain's platform of every robot type."""
        return {name: kind.platform for name, kind in self.domain.robot_types.items()}

    def patrol_route(self, spec: RobotSpec) -> tuple[tuple[float, float], ...]:
        """Robots of a type with patrol rings (the domain's `patrol_rings_m`) loop a square
        around their group's base while idle (the k-th robot of a type takes the k-th
        ring); the others wait at the base."""
        rings = self.domain.robot_types[spec.robot_type].patrol_rings_m
        if not rings:
            return ()
        mates = [r.robot_id for r in self.roster.members(spec.group)
                 if r.robot_type == spec.robot_type]
        half = rings[mates.index(spec.robot_id) % len(rings)]
        base = self.swarm.groups[spec.group][0].start
        width, height = self.scenario.size_m
        margin = 20.0

        def clip(value: float, top: float) -> float:
            return min(max(value, margin), top - margin)

        x0, x1 = clip(base[0] - half, width), clip(base[0] + half, width)
        y0, y1 = clip(base[1] - half, height), clip(base[1] + half, height)
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))

    def accept_radius(self) -> dict[str, float]:
        """How far from a search's centre a found resource still serves the task: portable
        ones anywhere, valves and switches within the control radius."""
        return {name: (math.inf if res.portable else self.scenario.control_radius_m)
                for name, res in self.domain.resources.items()}


def make_generator(domain: Any, endpoint: str | None, model: str | None, retriever: str) -> Any:
    """The scheme generator: the offline plan reader unless an LLM endpoint is given."""
    from ltlswarm.drivers.llm import LlmSettings
    from ltlswarm.drivers.llm import make_generator as build

    if endpoint:
        settings = LlmSettings.from_mapping({"endpoint": endpoint, "model": model})
    else:
        settings = LlmSettings.from_mapping({"backend": "offline"})
    return build(domain=domain, settings=settings, retriever=retriever, llm_budget_s=20.0)
