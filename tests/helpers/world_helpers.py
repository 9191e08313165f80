"""Helpers for world tests: the shipped domain and small hand-written scenarios."""

from __future__ import annotations

import functools
import textwrap
from pathlib import Path

from ltlswarm.planners.subtasks.domain import load_domain
from ltlswarm.planners.world import World

SCENARIOS = Path(__file__).resolve().parents[2] / "configs" / "scenarios"


@functools.cache
def domain():
    """The shipped chemical-plant domain (loaded once)."""
    return load_domain()


def write_scenario(
    tmp: Path,
    features: str = "",
    *,
    extra: str = "",
    rate: float = 0.0,
    plant_features: int = 0,
    enforce: bool = True,
    tasks: str = "",
) -> Path:
    """A scenario file in `tmp` whose features are the given [[feature]] tables."""
    text = (
        textwrap.dedent(f"""
        [scenario]
        name = "test"
        difficulty = "easy"
        seed = 5
        effects = "{SCENARIOS / "effects_plant.toml"}"
        [plant]
        size_m = [1000.0, 1000.0]
        features = {plant_features}
        layout = "even"
        [tasks]
        {tasks}
        [resources]
        weights = {{ water = 1 }}
        [perception]
        misclassification_rate = {rate}
        range_m = {{ uheli = 150.0, uav = 80.0, ugv = 25.0, tugv = 25.0, dog = 20.0 }}
        [action]
        action_range_m = 25.0
        control_radius_m = 150.0
        enforce_robot_counts = {str(enforce).lower()}
        """)
        + textwrap.dedent(extra)
        + textwrap.dedent(features)
    )
    path = tmp / "scenario.toml"
    path.write_text(text)
    return path


def world(tmp: Path, features: str, robots: dict[str, str] | None = None, **kwargs) -> World:
    """A World of a hand-written scenario; `robots` maps robot id -> robot type."""
    built = World.from_config(write_scenario(tmp, features, **kwargs), domain())
    if robots is not None:
        built.robots = dict(robots)
    return built
