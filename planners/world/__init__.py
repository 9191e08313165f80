"""The simulated chemical plant (pure; the world actor wraps it in asyncio).

`World.from_config("configs/scenarios/plant_hard.toml")` builds the paper's hard plant;
see `model.py` for the API, `config.py` and `swarm.py` for the file formats,
`effects.py` for the effect rules and `layout.py` for the point patterns.
"""

from __future__ import annotations

from typing import Any

from ltlswarm.planners.world.config import (
    PerceptionConfig,
    ScenarioConfig,
    ScenarioError,
    load_scenario,
)
from ltlswarm.planners.world.effects import EffectRule, EffectRules, EffectRulesError, Verdict
from ltlswarm.planners.world.generate import Feature
from ltlswarm.planners.world.model import (
    Appearance,
    Detection,
    EffectResult,
    FeatureStatus,
    World,
    WorldError,
)
from ltlswarm.planners.world.swarm import (
    RobotConfig,
    SwarmConfig,
    group_capability_gaps,
    load_swarm,
)
from ltlswarm.protocols.messages import Position
from ltlswarm.protocols.operator_flow import OperatorFlow
from ltlswarm.protocols.operator_script import ScriptedOperator
from ltlswarm.protocols.telemetry import Observation


def to_observation(detection: Detection) -> Observation:
    """The `Observation` message a robot publishes for a detection (the feature id rides
    in `attributes["feature_id"]`, so edges can merge repeated sightings)."""
    x, y = detection.position
    return Observation(
        observation_id=f"{detection.robot_id}:{detection.feature_id}:{detection.time:.1f}",
        robot_id=detection.robot_id,
        feature_type=detection.type_guess,
        kind=detection.kind_guess,  # type: ignore[arg-type]  # the domain's kinds
        position=Position(x=float(x), y=float(y)),
        time=detection.time,
        confidence=detection.confidence,
        attributes={"feature_id": detection.feature_id},
    )


def make_operator(scenario: ScenarioConfig) -> tuple[OperatorFlow, ScriptedOperator | None]:
    """The operator flow of a scenario (its timeouts) and, for policy "scripted", its script."""
    table: Any = scenario.operator
    timeouts = table.get("timeouts", {})
    script = None
    if table.get("policy", "scripted") == "scripted":
        script = ScriptedOperator.from_config(table.get("script", {}), seed=scenario.seed)
    return OperatorFlow(timeouts), script


__all__ = [
    "Appearance",
    "Detection",
    "EffectResult",
    "EffectRule",
    "EffectRules",
    "EffectRulesError",
    "Feature",
    "FeatureStatus",
    "PerceptionConfig",
    "RobotConfig",
    "ScenarioConfig",
    "ScenarioError",
    "SwarmConfig",
    "Verdict",
    "World",
    "WorldError",
    "group_capability_gaps",
    "load_scenario",
    "load_swarm",
    "make_operator",
    "to_observation",
]
