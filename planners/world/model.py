"""The simulated chemical plant: features appear, robots perceive them, skills change them.

Pure and explicit: no asyncio, no clock, no threads. Every method takes the simulated time
`now`; randomness comes from the scenario seed only. Perception is deterministic per
(seed, feature, robot) — a robot always sees a given feature the same way — so the same
scenario gives the same detections in one process or many, whatever the message order.

- `World.from_config(scenario, domain, seed, swarm)` builds the plant (see `config.py`).
- `step(now)` -> features that appeared since the last step (the discovery schedule).
- `perceive(robot_id, position, platform, now)` -> detections within the sensor range of
  the platform; a misclassified detection carries a wrong type and a lower confidence.
- `apply(skill, resource, feature_id, robot_ids, now, ...)` -> `EffectResult` following
  the effect rules (`actions.py`); a task completes once all its required effects hold.
- `locate(type, position, now)` (the exploration primitive), `feature_status()`,
  `truth(feature_id)`, `snapshot()` for monitoring and the report.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ltlswarm.planners.world.actions import WorldActions
from ltlswarm.planners.world.config import ScenarioConfig, load_scenario, scenario_domain_path
from ltlswarm.planners.world.generate import Feature, generate_features
from ltlswarm.planners.world.swarm import SwarmConfig, load_swarm
from ltlswarm.planners.world.types import (
    Appearance,
    Detection,
    EffectResult,
    FeatureStatus,
    WorldError,
    check_position,
    check_time,
)


@dataclass
class _Live:
    effects: set[str] = field(default_factory=set)
    completed_at: float | None = None
    remaining: int | None = None


class World(WorldActions):
    """The plant of one scenario (see module docstring)."""

    def __init__(
        self,
        scenario: ScenarioConfig,
        domain: Any,
        features: Sequence[Feature],
        robots: dict[str, str] | None = None,
        seed: int | None = None,
    ) -> None:
        self.scenario, self.domain = scenario, domain
        self.seed = scenario.seed if seed is None else seed
        self.features = {f.feature_id: f for f in features}
        self.robots = dict(robots or {})
        self._live = {f.feature_id: _Live(remaining=f.quantity) for f in features}
        self._announced: set[str] = set()
        self._last_step = -math.inf
        self._history: list[EffectResult] = []
        self._joint: dict[tuple[str, str, str], dict[str, float]] = {}
        self._joined: dict[tuple[str, str, str], EffectResult] = {}
        self._draws: dict[tuple[str, str], tuple[str, float, tuple[float, float]]] = {}
        self._all_types = sorted(domain.feature_types)
        self._ids = list(self.features)
        self._index = {fid: i for i, fid in enumerate(self._ids)}
        self._xy = np.array([self.features[f].position for f in self._ids], float).reshape(-1, 2)
        self._appear = np.array([self.features[f].appear_s for f in self._ids], float)
        self._gone = np.array([f.quantity == 0 for f in features], bool)

    @classmethod
    def from_config(
        cls,
        scenario: ScenarioConfig | str | Path,
        domain: Any = None,
        seed: int | None = None,
        swarm: SwarmConfig | str | Path | None = None,
    ) -> World:
        """Build the plant of a scenario (file or parsed) with the domain (default: shipped)."""
        if domain is None:  # the scenario's own (`[scenario] domain`), else the plant
            from ltlswarm.planners.subtasks.domain import load_domain

            path = None if isinstance(scenario, ScenarioConfig) else scenario_domain_path(scenario)
            domain = load_domain(path)
        if not isinstance(scenario, ScenarioConfig):
            scenario = load_scenario(scenario, domain)
        if swarm is None and scenario.swarm_path is not None:
            swarm = scenario.swarm_path
        if swarm is not None and not isinstance(swarm, SwarmConfig):
            swarm = load_swarm(swarm, domain)
        seed = scenario.seed if seed is None else seed
        features = generate_features(scenario, domain, np.random.default_rng(seed))
        robots = {r.id: r.type for r in swarm.robots} if swarm is not None else None
        return cls(scenario, domain, features, robots, seed)

    # ------------------------------------------------------------------ time
    def step(self, now: float) -> list[Appearance]:
        """Features that appeared up to `now` and were not reported before, by time.

        Ground truth for the world actor and the report; the swarm itself learns about
        features only through `perceive`."""
        now = check_time(now)
        if now < self._last_step:
            raise WorldError(f"step time went backwards: {now} < {self._last_step}")
        self._last_step = now
        fresh = sorted(
            (
                f
                for f in self.features.values()
                if f.appear_s <= now and f.feature_id not in self._announced
            ),
            key=lambda f: (f.appear_s, f.feature_id),
        )
        self._announced.update(f.feature_id for f in fresh)
        return [Appearance(f.feature_id, f.type, f.kind, f.position, f.appear_s) for f in fresh]

    # ------------------------------------------------------------------ perception
    def perceive(
        self, robot_id: str, position: Sequence[float], platform: str, now: float
    ) -> list[Detection]:
        """Detections of present features within the range of `platform` (robot type or
        platform kind, e.g. "multirotor"), nearest first."""
        now = check_time(now)
        x, y = check_position(position)
        robot_type = self._robot_type(platform)
        reach = self.scenario.perception.range_m[robot_type]
        if not self._ids:
            return []
        squared = (self._xy[:, 0] - x) ** 2 + (self._xy[:, 1] - y) ** 2
        visible = np.flatnonzero((squared <= reach * reach) & (self._appear <= now) & ~self._gone)
        detections = [
            self._detect(
                self.features[self._ids[i]], robot_id, robot_type, math.sqrt(squared[i]), now
            )
            for i in visible
        ]
        detections.sort(key=lambda d: (d.distance_m, d.feature_id))
        return detections

    def _detect(
        self, feature: Feature, robot_id: str, robot_type: str, distance: float, now: float
    ) -> Detection:
        key = (feature.feature_id, robot_id)
        if key not in self._draws:  # deterministic per (seed, feature, robot): cache is exact
            sensing = self.scenario.perception
            draw = random.Random(f"{self.seed}|perceive|{feature.feature_id}|{robot_id}")
            guess = feature.type
            if draw.random() < sensing.misclassification_rate:
                guess = draw.choice([t for t in self._all_types if t != feature.type])
                confidence = draw.uniform(*sensing.confidence_wrong)
            else:
                confidence = draw.uniform(*sensing.confidence_correct)
            noise = sensing.position_noise_m.get(robot_type, 0.0)
            offset = (draw.gauss(0.0, noise), draw.gauss(0.0, noise))
            self._draws[key] = (guess, round(confidence, 4), offset)
        guess, confidence, (dx, dy) = self._draws[key]
        seen = (feature.position[0] + dx, feature.position[1] + dy)
        kind = self.domain.feature_types[guess].kind
        return Detection(feature.feature_id, robot_id, guess, kind, confidence, seen, distance, now)

    def locate(
        self, feature_type: str, position: Sequence[float], now: float, within_m: float = math.inf
    ) -> Feature | None:
        """The nearest present feature of `feature_type` within `within_m` of `position`:
        what an exploration subtask searching that region finds (simulation only)."""
        now = check_time(now)
        x, y = check_position(position)
        canonical = self.domain.canonical_feature(feature_type) or feature_type
        best: tuple[float, str] | None = None
        for feature in self.features.values():
            if feature.type == canonical and self._present(feature, now):
                gap = math.hypot(feature.position[0] - x, feature.position[1] - y)
                if gap <= within_m and (best is None or (gap, feature.feature_id) < best):
                    best = (gap, feature.feature_id)
        return self.features[best[1]] if best else None

    # ------------------------------------------------------------------ truth
    def _present(self, feature: Feature, now: float) -> bool:
        return feature.appear_s <= now and not self._gone[self._index[feature.feature_id]]

    def _mark_gone(self, feature_id: str) -> None:
        self._gone[self._index[feature_id]] = True

    def truth(self, feature_id: str) -> str | None:
        """The true type of a feature (for scoring and the scripted operator); None if unknown."""
        feature = self.features.get(feature_id)
        return feature.type if feature else None

    def is_completed(self, feature_id: str) -> bool:
        """Whether the world's state shows task `feature_id` completed (its effects hold)."""
        live = self._live.get(feature_id)
        return live is not None and live.completed_at is not None

    def feature_status(self, now: float | None = None) -> dict[str, FeatureStatus]:
        """Ground truth of every feature (state at `now`, default: the last step)."""
        at = self._last_step if now is None else check_time(now)
        return {fid: self._status(f, at) for fid, f in self.features.items()}

    def _status(self, feature: Feature, now: float) -> FeatureStatus:
        live = self._live[feature.feature_id]
        if feature.appear_s > now and live.completed_at is None:
            state = "hidden"
        elif feature.kind == "task":
            state = "completed" if live.completed_at is not None else "active"
        else:
            state = "used_up" if live.remaining == 0 else "available"
        return FeatureStatus(
            feature.feature_id,
            feature.type,
            feature.kind,
            feature.position,
            feature.appear_s,
            state,
            tuple(sorted(live.effects)),
            live.completed_at,
            live.remaining,
        )

    def applications(self) -> list[EffectResult]:
        """Every apply() result so far, in call order."""
        return list(self._history)

    def snapshot(self, now: float | None = None) -> dict[str, Any]:
        """JSON-ready ground truth for the report: plant, features, applications."""
        status = self.feature_status(now)
        tasks = [s for s in status.values() if s.kind == "task"]
        categories = {
            name: f.category for name, f in self.domain.feature_types.items() if f.kind == "task"
        }
        return {
            "scenario": self.scenario.name,
            "difficulty": self.scenario.difficulty,
            "seed": self.seed,
            "size_m": list(self.scenario.size_m),
            "categories": categories,
            "features": [_status_json(s) for s in status.values()],
            "tasks_total": len(tasks),
            "tasks_completed": sum(s.state == "completed" for s in tasks),
            "applications": [_result_json(r) for r in self._history],
        }

    def _robot_type(self, platform: str) -> str:
        if platform in self.scenario.perception.range_m:
            return platform
        if platform in self.robots:
            return self.robots[platform]
        for name, robot_type in self.domain.robot_types.items():
            if robot_type.platform == platform:
                return name
        raise WorldError(
            f"unknown platform {platform!r}; use a robot type "
            f"{sorted(self.domain.robot_types)} or a platform kind"
        )


def _status_json(s: FeatureStatus) -> dict[str, Any]:
    return {
        "id": s.feature_id,
        "type": s.type,
        "kind": s.kind,
        "x": s.position[0],
        "y": s.position[1],
        "appear_s": s.appear_s,
        "state": s.state,
        "effects": list(s.effects),
        "completed_at": s.completed_at,
        "remaining": s.remaining,
    }


def _result_json(r: EffectResult) -> dict[str, Any]:
    return {
        "ok": r.ok,
        "feature_id": r.feature_id,
        "skill": r.skill,
        "resource": r.resource,
        "time": r.time,
        "effects": list(r.effects),
        "completed": list(r.completed),
        "robots": list(r.robots),
        "pending": r.pending,
        "joined": r.joined,
        "cause": r.cause,
    }


__all__ = [
    "Appearance",
    "Detection",
    "EffectResult",
    "FeatureStatus",
    "World",
    "WorldError",
]
