"""The simulated chemical plant (pure; the world actor wraps it in asyncio).

`World.from_config("configs/scenarios/plant_hard.toml")` builds the paper's hard plant;
see `model.py` for the API, `config.py` for the scenario and swarm file formats,
`effects.py` for the effect rules and `layout.py` for the point patterns.
"""

from __future__ import annotations

from typing import Any

from actors.world.config import (
    PerceptionConfig,
    RobotConfig,
    ScenarioConfig,
    ScenarioError,
    SwarmConfig,
    group_capability_gaps,
    load_scenario,
    load_swarm,
)
from actors.world.effects import EffectRule, EffectRules, EffectRulesError, Verdict
from actors.world.generate import Feature
from actors.world.model import (
    Appearance,
    Detection,
    EffectResult,
    FeatureStatus,
    World,
    WorldError,
)
from protocols.operator_flow import OperatorFlow
from protocols.operator_script import ScriptedOperator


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
]
