"""Scenario configs (TOML): how many features of what, where and when (swarms: swarm.py).

A scenario file (`configs/scenarios/plant_*.toml`) names its swarm file and its effect
rules file (paths relative to the scenario). Feature, skill and resource names are the
domain's (`ltlswarm.planners.subtasks.domain.load_domain`); aliases are resolved to canonical names
and unknown names raise `ScenarioError` naming the file and key. Tables this module does
not know (for example `[run]`) are kept in `ScenarioConfig.extra` for the actors.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ltlswarm.planners.world.effects import EffectRules, EffectRulesError, parse_effect_rules
from ltlswarm.planners.world.layout import LAYOUTS

DIFFICULTIES = ("easy", "medium", "hard")


class ScenarioError(ValueError):
    """A scenario or swarm file is malformed; the message names the file and the key."""


@dataclass(frozen=True)
class PerceptionConfig:
    """Sensing: range per robot type, misclassification, confidences, position noise."""

    misclassification_rate: float
    range_m: Mapping[str, float]
    confidence_correct: tuple[float, float] = (0.72, 0.99)
    confidence_wrong: tuple[float, float] = (0.35, 0.69)
    position_noise_m: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ScenarioConfig:
    """A parsed scenario (see configs/scenarios/plant_hard.toml for every field)."""

    name: str
    difficulty: str
    seed: int
    duration_s: float
    speedup: float
    size_m: tuple[float, float]
    feature_count: int
    layout: str
    clusters: int
    cluster_sigma_m: float
    cluster_centres: tuple[tuple[float, float], ...]
    min_separation_m: float
    task_counts: Mapping[str, int]
    initial_tasks: int
    discovery_window_s: tuple[float, float]
    resource_weights: Mapping[str, float]
    resource_late_s: Mapping[str, float]
    resource_quantity: Mapping[str, int]
    perception: PerceptionConfig
    action_range_m: float
    control_radius_m: float
    enforce_robot_counts: bool
    join_window_s: float
    operator: Mapping[str, Any]
    effects: EffectRules
    swarm_path: Path | None
    explicit_features: tuple[Mapping[str, Any], ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def task_total(self) -> int:
        """Task features the generator places (explicit ones not counted)."""
        return sum(self.task_counts.values())


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, turning I/O and syntax errors into `ScenarioError`."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: cannot parse TOML: {exc}") from exc


class _Reader:
    """Typed field access with errors that name the file and key."""

    def __init__(self, table: Any, where: str) -> None:
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{where}: must be a table")
        self.table, self.where = table, where

    def number(
        self, key: str, default: float | None = None, low: float = -math.inf, high: float = math.inf
    ) -> float:
        value = self.table.get(key, default)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (math.isfinite(value) and low <= value <= high)
        ):
            raise ScenarioError(
                f"{self.where}.{key}: must be a number in [{low}, {high}], got {value!r}"
            )
        return float(value)

    def integer(self, key: str, default: int | None = None, low: int = 0) -> int:
        value = self.table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ScenarioError(f"{self.where}.{key}: must be an integer >= {low}, got {value!r}")
        return value

    def pair(self, key: str, default: tuple[float, float]) -> tuple[float, float]:
        low, high = self._two_numbers(key, default, "[low, high]")
        if low > high:
            raise ScenarioError(f"{self.where}.{key}: must be [low, high], got {[low, high]!r}")
        return low, high

    def point(self, key: str, default: tuple[float, float]) -> tuple[float, float]:
        return self._two_numbers(key, default, "[x, y]")

    def _two_numbers(
        self, key: str, default: tuple[float, float], shape: str
    ) -> tuple[float, float]:
        value = self.table.get(key, list(default))
        if (
            not isinstance(value, list)
            or len(value) != 2
            or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in value
            )
        ):
            raise ScenarioError(f"{self.where}.{key}: must be {shape}, got {value!r}")
        return float(value[0]), float(value[1])

    def sub(self, key: str) -> _Reader:
        return _Reader(self.table.get(key, {}), f"{self.where}.{key}")

    def only(self, *keys: str) -> None:
        unknown = set(self.table) - set(keys)
        if unknown:
            raise ScenarioError(f"{self.where}: unknown fields {sorted(unknown)}")


def _canonical(domain: Any, name: str, kind: str, where: str) -> str:
    canonical = domain.canonical_feature(name)
    if canonical is None or domain.feature_types[canonical].kind != kind:
        known = sorted(n for n, f in domain.feature_types.items() if f.kind == kind)
        raise ScenarioError(f"{where}: {name!r} is not a {kind} type of the domain; known: {known}")
    return canonical


def _named_numbers(
    reader: _Reader, key: str, domain: Any, kind: str, low: float = 0.0, integer: bool = False
) -> dict[str, Any]:
    sub = reader.sub(key)
    result = {}
    for name in sub.table:
        canonical = _canonical(domain, name, kind, f"{sub.where}.{name}")
        result[canonical] = (
            sub.integer(name, low=int(low)) if integer else sub.number(name, low=low)
        )
    return result


def _per_robot_type(reader: _Reader, key: str, domain: Any) -> dict[str, float]:
    sub = reader.sub(key)
    for name in sub.table:
        if name not in domain.robot_types:
            known = sorted(domain.robot_types)
            raise ScenarioError(f"{sub.where}.{name}: not a robot type {known}")
    return {name: sub.number(name, low=0.0) for name in sub.table}


def _centres(plant: _Reader, size: tuple[float, float]) -> tuple[tuple[float, float], ...]:
    value = plant.table.get("cluster_centres", [])
    ok = isinstance(value, list) and all(
        isinstance(c, list)
        and len(c) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in c)
        and 0 <= c[0] <= size[0]
        and 0 <= c[1] <= size[1]
        for c in value
    )
    if not ok:
        raise ScenarioError(f"{plant.where}.cluster_centres: must be [[x, y], ...] in the plant")
    return tuple((float(c[0]), float(c[1])) for c in value)


def scenario_domain_path(path: str | Path) -> Path | None:
    """The domain folder a scenario names (`[scenario] domain`, relative to the file), or
    None for the default domain. Read before the scenario itself, which is checked
    against that domain."""
    path = Path(path)
    head = read_toml(path).get("scenario", {})
    named = head.get("domain") if isinstance(head, dict) else None
    if named is None:
        return None
    if not isinstance(named, str) or not named:
        raise ScenarioError(f"{path}: scenario.domain must be a folder path (text)")
    return path.parent / named


def load_scenario(path: str | Path, domain: Any) -> ScenarioConfig:
    """Parse and check a scenario file against `domain`."""
    path = Path(path)
    data = read_toml(path)
    where = str(path)
    root = _Reader(data, where)
    head = root.sub("scenario")
    head.only("name", "difficulty", "seed", "duration_s", "speedup", "swarm", "effects",
              "domain")
    difficulty = head.table.get("difficulty")
    if difficulty not in DIFFICULTIES:
        raise ScenarioError(f"{where}: scenario.difficulty must be one of {DIFFICULTIES}")
    plant = root.sub("plant")
    plant.only(
        "size_m",
        "features",
        "layout",
        "clusters",
        "cluster_sigma_m",
        "cluster_centres",
        "min_separation_m",
    )
    layout = plant.table.get("layout")
    if layout not in LAYOUTS:
        raise ScenarioError(f"{where}: plant.layout must be one of {LAYOUTS}, got {layout!r}")
    size = plant.pair("size_m", (1000.0, 1000.0))
    discovery = root.sub("discovery")
    discovery.only("initial_tasks", "window_s")
    resources = root.sub("resources")
    resources.only("weights", "late_s", "quantity")
    sensing = root.sub("perception")
    sensing.only(
        "misclassification_rate",
        "range_m",
        "confidence_correct",
        "confidence_wrong",
        "position_noise_m",
    )
    ranges = _per_robot_type(sensing, "range_m", domain)
    missing = sorted(set(domain.robot_types) - set(ranges))
    if missing:
        raise ScenarioError(f"{where}: perception.range_m lacks robot types {missing}")
    action = root.sub("action")
    action.only("action_range_m", "control_radius_m", "enforce_robot_counts", "join_window_s")
    task_counts = _named_numbers(root, "tasks", domain, "task", integer=True)
    feature_count = plant.integer("features", low=0)
    if sum(task_counts.values()) > feature_count:
        raise ScenarioError(
            f"{where}: more task features ({sum(task_counts.values())}) than "
            f"plant.features ({feature_count})"
        )
    weights = _named_numbers(resources, "weights", domain, "resource")
    if sum(task_counts.values()) < feature_count and not any(weights.values()):
        raise ScenarioError(f"{where}: resources.weights must give some resource a weight > 0")
    effects_path = path.parent / str(head.table.get("effects", "effects_plant.toml"))
    try:
        effects = parse_effect_rules(
            read_toml(effects_path),
            list(domain.skills),
            list(domain.resources),
            list(domain.task_types()),
            where=str(effects_path),
        )
    except EffectRulesError as exc:
        raise ScenarioError(str(exc)) from exc
    operator = data.get("operator", {})
    if not isinstance(operator, Mapping):
        raise ScenarioError(f"{where}: [operator] must be a table")
    explicit = data.get("feature", [])
    if not isinstance(explicit, list):
        raise ScenarioError(f"{where}: [[feature]] must be an array of tables")
    known = {
        "scenario",
        "plant",
        "tasks",
        "discovery",
        "resources",
        "perception",
        "action",
        "operator",
        "feature",
    }
    return ScenarioConfig(
        name=str(head.table.get("name", path.stem)),
        difficulty=difficulty,
        seed=head.integer("seed", 0),
        duration_s=head.number("duration_s", 660.0, low=1.0),
        speedup=head.number("speedup", 1.0, low=1e-3),
        size_m=size,
        feature_count=feature_count,
        layout=layout,
        clusters=plant.integer("clusters", 6, low=1),
        cluster_sigma_m=plant.number("cluster_sigma_m", 45.0, low=1.0),
        cluster_centres=_centres(plant, size),
        min_separation_m=plant.number("min_separation_m", 0.0, low=0.0),
        task_counts=task_counts,
        initial_tasks=discovery.integer("initial_tasks", 0),
        discovery_window_s=discovery.pair("window_s", (0.0, 420.0)),
        resource_weights=weights,
        resource_late_s=_named_numbers(resources, "late_s", domain, "resource"),
        resource_quantity=_named_numbers(
            resources, "quantity", domain, "resource", low=1, integer=True
        ),
        perception=PerceptionConfig(
            misclassification_rate=sensing.number("misclassification_rate", 0.05, 0.0, 1.0),
            range_m=ranges,
            confidence_correct=sensing.pair("confidence_correct", (0.72, 0.99)),
            confidence_wrong=sensing.pair("confidence_wrong", (0.35, 0.69)),
            position_noise_m=_per_robot_type(sensing, "position_noise_m", domain),
        ),
        action_range_m=action.number("action_range_m", 25.0, low=0.0),
        control_radius_m=action.number("control_radius_m", 150.0, low=0.0),
        enforce_robot_counts=bool(action.table.get("enforce_robot_counts", True)),
        join_window_s=action.number("join_window_s", 60.0, low=0.0),
        operator=operator,
        effects=effects,
        swarm_path=(path.parent / head.table["swarm"]) if head.table.get("swarm") else None,
        explicit_features=tuple(explicit),
        extra={k: v for k, v in data.items() if k not in known},
        source=where,
    )
