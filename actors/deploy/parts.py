"""How each actor of a mission is made from a `MissionSetup`: `factories(setup, ...)`.

One function per role: the world actor around the setup's `World`, the cloud with its
settings from the scenario (store in the run dir), the edge of a group with the scenario's
operator and dispatch settings, a robot with its body's driver and patrol, the operator
(the scenario's script, or nobody: `operator_policy = "absent"`) and the recorder.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ltlswarm.actors.cloud.actor import CloudActor
from ltlswarm.actors.cloud.actor import settings_for as cloud_settings
from ltlswarm.actors.deploy.builder import CLOUD_STORE, MissionSetup
from ltlswarm.actors.edge.actor import EdgeActor
from ltlswarm.actors.edge.actor import settings_for as edge_settings
from ltlswarm.actors.operator.actor import OperatorActor
from ltlswarm.actors.recorder.actor import RecorderActor
from ltlswarm.actors.robot.actor import RobotActor
from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.outbox import DeliverySettings
from ltlswarm.actors.world.actor import WorldActor
from ltlswarm.planners.world import make_operator
from ltlswarm.protocols.rendezvous import RendezvousPlan
from ltlswarm.protocols.roster import EdgeSpec, RobotSpec

Factory = Callable[[], Actor]


def factories(setup: MissionSetup, run_dir: Path, delivery: DeliverySettings
              ) -> dict[str, Factory]:
    """Actor id -> factory, in start order: world, cloud, recorder, operator, edges,
    robots. Every actor gets `delivery`."""
    made: dict[str, Factory] = {
        "world": lambda: world_actor(setup),
        "cloud": lambda: cloud_actor(setup, run_dir / CLOUD_STORE, delivery.plan),
        "recorder": lambda: recorder_actor(setup),
        "operator": lambda: operator_actor(setup),
    }
    for edge in setup.roster.edges:
        made[edge.edge_id] = _bound(edge_actor, setup, edge, delivery.plan)
    for robot in setup.roster.robots:
        made[robot.robot_id] = _bound(robot_actor, setup, robot)
    return {actor_id: with_delivery(factory, delivery) for actor_id, factory in made.items()}


def _bound(make: Callable[..., Actor], *args: Any) -> Factory:
    return lambda: make(*args)


def with_delivery(factory: Factory, delivery: DeliverySettings) -> Factory:
    """`factory`, its actor given `delivery` before it starts."""

    def build() -> Actor:
        actor = factory()
        actor.delivery = delivery
        return actor

    return build


def world_actor(setup: MissionSetup) -> WorldActor:
    """The simulated plant on the bus."""
    return WorldActor(setup.world, keys=setup.roster.keys, clock=setup.clock)


def cloud_actor(setup: MissionSetup, store: Path, contacts: RendezvousPlan) -> CloudActor:
    """The mission cloud, its repository at `store`."""
    bases = {g: robots[0].start for g, robots in setup.swarm.groups.items()}
    settings = cloud_settings(
        setup.roster, setup.domain, group_bases=bases,
        operator_timeouts=setup.scenario.operator.get("timeouts", {}), seed=setup.world.seed)
    return CloudActor(setup.roster, settings, store_path=store, clock=setup.clock,
                      contacts=contacts)


def edge_actor(setup: MissionSetup, spec: EdgeSpec, contacts: RendezvousPlan) -> EdgeActor:
    """The edge of one group, with the scenario's operator and dispatch settings."""
    operator, run = setup.scenario.operator, setup.run_table
    settings = edge_settings(
        setup.roster, domain=setup.domain, generator=setup.generator,
        robot_types={r.id: r.type for r in setup.swarm.robots},
        operator_timeouts=operator.get("timeouts", {}),
        confidence_threshold=float(operator.get("low_confidence_threshold", 0.7)),
        control_radius_m=setup.scenario.control_radius_m,
        solver_seconds=float(setup.options.get("solver_seconds", 0.2)),
        resource_reach_m=float(run.get("resource_reach_m", math.inf)),
        horizon=int(run.get("dispatch_horizon", 16)),
        dispatch_objective=str(run.get("dispatch_objective", "makespan")),
        dispatch_aging_s=_aging(run.get("dispatch_aging_s", 0.0)),
    )
    return EdgeActor(spec, setup.roster, settings, clock=setup.clock, contacts=contacts)


def robot_actor(setup: MissionSetup, spec: RobotSpec) -> RobotActor:
    """A robot with its body (kinematic, or the simulated vehicle deploy gave it)."""
    return RobotActor(spec, roster=setup.roster, clock=setup.clock,
                      driver_config=setup.bodies[spec.robot_id],
                      accept_radius_m=setup.accept_radius(), patrol=setup.patrol_route(spec))


def operator_actor(setup: MissionSetup) -> OperatorActor:
    """The scenario's scripted operator, or the absent one (never answers)."""
    policy = setup.options.get("operator_policy", "scripted")
    script: Any = make_operator(setup.scenario)[1] if policy == "scripted" else None
    return OperatorActor("operator", keys=setup.roster.keys, clock=setup.clock, script=script,
                         truth=setup.world.truth)


def recorder_actor(setup: MissionSetup) -> RecorderActor:
    """The recorder: the report from the traffic."""
    robots = {r.id: (r.type, r.group) for r in setup.swarm.robots}
    return RecorderActor("recorder", keys=setup.roster.keys, clock=setup.clock, robots=robots)


def _aging(value: Any) -> float | None:
    """`[run] dispatch_aging_s`: seconds, or 0 (no aging)."""
    return float(value) or None
