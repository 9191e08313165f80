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
  the effect rules; a task completes once all its required effects hold.
- `feature_status()`, `truth(feature_id)`, `snapshot()` for monitoring and the report.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from actors.world.config import (
    ScenarioConfig,
    ScenarioError,
    SwarmConfig,
    load_scenario,
    load_swarm,
)
from actors.world.generate import Feature, generate_features


class WorldError(ValueError):
    """A call to the world with malformed arguments (not a failed action: see EffectResult)."""


@dataclass(frozen=True)
class Appearance:
    """A feature became present in the plant."""

    feature_id: str
    type: str
    kind: str
    position: tuple[float, float]
    time: float


@dataclass(frozen=True)
class Detection:
    """What one robot perceives of one feature (the type is a guess)."""

    feature_id: str
    robot_id: str
    type_guess: str
    kind_guess: str
    confidence: float
    position: tuple[float, float]
    distance_m: float
    time: float


@dataclass(frozen=True)
class EffectResult:
    """Outcome of applying a skill: the new effects, the tasks it completed, or why not."""

    ok: bool
    feature_id: str
    skill: str
    resource: str
    time: float
    effects: tuple[str, ...] = ()
    completed: tuple[str, ...] = ()
    affected: tuple[str, ...] = ()
    resource_id: str | None = None
    cause: str = ""


@dataclass(frozen=True)
class FeatureStatus:
    """Ground truth of one feature at the last call."""

    feature_id: str
    type: str
    kind: str
    position: tuple[float, float]
    appear_s: float
    state: str
    """tasks: hidden | active | completed; resources: hidden | available | used_up."""
    effects: tuple[str, ...]
    completed_at: float | None
    remaining: int | None


@dataclass
class _Live:
    effects: set[str] = field(default_factory=set)
    completed_at: float | None = None
    remaining: int | None = None


class World:
    """The plant of one scenario (see module docstring)."""

    def __init__(
        self,
        scenario: ScenarioConfig,
        domain: Any,
        features: Sequence[Feature],
        robots: Mapping[str, str] | None = None,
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
        self._all_types = sorted(domain.feature_types)

    @classmethod
    def from_config(
        cls,
        scenario: ScenarioConfig | str | Path,
        domain: Any = None,
        seed: int | None = None,
        swarm: SwarmConfig | str | Path | None = None,
    ) -> World:
        """Build the plant of a scenario (file or parsed) with the domain (default: shipped)."""
        if domain is None:
            from planners.subtasks.domain import load_domain

            domain = load_domain()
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
        """Features that appeared up to `now` and were not reported before, by time."""
        now = _time(now)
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
        platform kind, e.g. "uav" or "multirotor"), nearest first."""
        now = _time(now)
        x, y = _position(position)
        robot_type = self._robot_type(platform)
        reach = self.scenario.perception.range_m[robot_type]
        detections = []
        for feature in self.features.values():
            if not self._present(feature, now):
                continue
            distance = math.hypot(feature.position[0] - x, feature.position[1] - y)
            if distance <= reach:
                detections.append(self._detect(feature, robot_id, robot_type, distance, now))
        detections.sort(key=lambda d: (d.distance_m, d.feature_id))
        return detections

    def _detect(
        self, feature: Feature, robot_id: str, robot_type: str, distance: float, now: float
    ) -> Detection:
        sensing = self.scenario.perception
        draw = random.Random(f"{self.seed}|perceive|{feature.feature_id}|{robot_id}")
        guess = feature.type
        if draw.random() < sensing.misclassification_rate:
            guess = draw.choice([t for t in self._all_types if t != feature.type])
            confidence = draw.uniform(*sensing.confidence_wrong)
        else:
            confidence = draw.uniform(*sensing.confidence_correct)
        noise = sensing.position_noise_m.get(robot_type, 0.0)
        seen = (
            feature.position[0] + draw.gauss(0.0, noise),
            feature.position[1] + draw.gauss(0.0, noise),
        )
        return Detection(
            feature.feature_id,
            robot_id,
            guess,
            self.domain.feature_types[guess].kind,
            round(confidence, 4),
            seen,
            distance,
            now,
        )

    # ------------------------------------------------------------------ effects
    def apply(
        self,
        skill: str,
        resource: str | None,
        feature_id: str,
        robot_ids: Iterable[str],
        now: float,
        *,
        resource_id: str | None = None,
        positions: Mapping[str, Sequence[float]] | None = None,
    ) -> EffectResult:
        """Apply `skill` (with `resource`, a type name or "") to feature `feature_id`.

        The target is the task; `resource_id` picks the resource instance (else the nearest
        present one is used). Operating a valve or switch may also target the resource
        feature itself: it then acts on the tasks within `control_radius_m` that it feeds.
        Failures are results with a `cause`, never exceptions.
        """
        now = _time(now)
        robots = sorted(set(robot_ids))
        skill_name = self.domain.canonical_skill(skill) or skill
        res_name = "" if not resource else (self.domain.canonical_resource(resource) or resource)
        result = self._apply(
            skill_name, res_name, feature_id, robots, now, resource_id, positions or {}
        )
        self._history.append(result)
        return result

    def _apply(
        self,
        skill: str,
        resource: str,
        feature_id: str,
        robots: list[str],
        now: float,
        resource_id: str | None,
        positions: Mapping[str, Sequence[float]],
    ) -> EffectResult:
        def fail(cause: str) -> EffectResult:
            return EffectResult(False, feature_id, skill, resource, now, cause=cause)

        if skill not in self.domain.skills:
            return fail(f"unknown skill {skill!r}")
        if resource and resource not in self.domain.resources:
            return fail(f"unknown resource {resource!r}")
        feature = self.features.get(feature_id)
        if feature is None:
            return fail(f"unknown feature {feature_id!r}")
        if feature.appear_s > now:
            return fail(f"feature {feature_id} is not present yet")
        problem = self._check_robots(skill, feature, robots, positions)
        if problem:
            return fail(problem)
        if feature.kind == "resource":
            return self._apply_to_resource(skill, feature, robots, now)
        instance = None
        if resource:
            instance = self._resource_instance(resource, feature, resource_id, now)
            if isinstance(instance, str):
                return fail(instance)
        return self._affect(skill, resource, feature, now, instance)

    def _affect(
        self,
        skill: str,
        resource: str,
        task: Feature,
        now: float,
        instance: Feature | None,
        via: str | None = None,
    ) -> EffectResult:
        live = self._live[task.feature_id]
        verdict = self.scenario.effects.evaluate(
            task.type, skill, resource, frozenset(live.effects)
        )
        rid = instance.feature_id if instance else None
        if not verdict.ok:
            return EffectResult(
                False,
                via or task.feature_id,
                skill,
                resource,
                now,
                resource_id=rid,
                cause=verdict.cause,
            )
        if instance is not None and self.domain.resources[resource].portable:
            stock = self._live[instance.feature_id]
            if stock.remaining is not None:
                stock.remaining -= 1
        new = tuple(e for e in verdict.effects if e not in live.effects)
        live.effects.update(verdict.effects)
        completed: tuple[str, ...] = ()
        if live.completed_at is None and self.scenario.effects.is_complete(
            task.type, frozenset(live.effects)
        ):
            live.completed_at = now
            completed = (task.feature_id,)
        return EffectResult(
            True,
            via or task.feature_id,
            skill,
            resource,
            now,
            new,
            completed,
            (task.feature_id,),
            rid,
        )

    def _apply_to_resource(
        self, skill: str, feature: Feature, robots: list[str], now: float
    ) -> EffectResult:
        spec = self.domain.resources[feature.type]
        if skill not in spec.used_by and skill != "transportation":
            return EffectResult(
                False,
                feature.feature_id,
                skill,
                feature.type,
                now,
                cause=f"{skill} has no use on {feature.type}",
            )
        if spec.portable:
            if self._live[feature.feature_id].remaining == 0:
                return EffectResult(
                    False,
                    feature.feature_id,
                    skill,
                    feature.type,
                    now,
                    cause=f"{feature.feature_id} ({feature.type}) is used up",
                )
            return EffectResult(
                True,
                feature.feature_id,
                skill,
                feature.type,
                now,
                ("acquired",),
                resource_id=feature.feature_id,
            )
        effects, completed, affected = [], [], []
        for task in self._tasks_near(feature, now):
            outcome = self._affect(skill, feature.type, task, now, feature, feature.feature_id)
            if outcome.ok:
                effects += outcome.effects
                completed += outcome.completed
                affected.append(task.feature_id)
        cause = (
            ""
            if affected
            else f"no task within {self.scenario.control_radius_m:g} m "
            f"depends on {feature.feature_id} ({feature.type})"
        )
        return EffectResult(
            True,
            feature.feature_id,
            skill,
            feature.type,
            now,
            tuple(dict.fromkeys(effects)),
            tuple(completed),
            tuple(affected),
            feature.feature_id,
            cause,
        )

    def _check_robots(
        self,
        skill: str,
        feature: Feature,
        robots: list[str],
        positions: Mapping[str, Sequence[float]],
    ) -> str:
        if not robots:
            return "no robot applies the skill"
        if self.robots:
            for robot in robots:
                robot_type = self.robots.get(robot)
                if robot_type is None:
                    return f"unknown robot {robot!r}"
                if skill not in self.domain.robot_types[robot_type].skills:
                    return f"robot {robot} ({robot_type}) lacks skill {skill}"
        for robot in robots:
            if robot in positions:
                x, y = _position(positions[robot])
                gap = math.hypot(feature.position[0] - x, feature.position[1] - y)
                if gap > self.scenario.action_range_m:
                    return (
                        f"robot {robot} is {gap:.0f} m from {feature.feature_id} (action "
                        f"range {self.scenario.action_range_m:g} m)"
                    )
        if feature.kind == "task" and self.scenario.enforce_robot_counts:
            needed = self.domain.feature_types[feature.type].robot_count(skill, 1)
            if len(robots) < needed:
                return f"{skill} on {feature.type} needs {needed} robots, got {len(robots)}"
        return ""

    def _resource_instance(
        self, resource: str, task: Feature, resource_id: str | None, now: float
    ) -> Feature | str:
        fixed = not self.domain.resources[resource].portable
        radius = self.scenario.control_radius_m
        if resource_id is not None:
            instance = self.features.get(resource_id)
            if instance is None or instance.type != resource:
                return f"{resource_id!r} is not a {resource} of the plant"
            if not self._present(instance, now):
                return f"{resource_id} ({resource}) is not available"
            if fixed and _distance(instance, task) > radius:
                return (
                    f"{resource_id} is {_distance(instance, task):.0f} m from "
                    f"{task.feature_id}; a {resource} acts within {radius:g} m"
                )
            return instance
        candidates = [
            f
            for f in self.features.values()
            if f.type == resource
            and self._present(f, now)
            and (not fixed or _distance(f, task) <= radius)
        ]
        if not candidates:
            where = f" within {radius:g} m" if fixed else " in the plant"
            return f"no {resource} available{where}"
        return min(candidates, key=lambda f: (_distance(f, task), f.feature_id))

    def _tasks_near(self, resource: Feature, now: float) -> list[Feature]:
        radius = self.scenario.control_radius_m
        return sorted(
            (
                f
                for f in self.features.values()
                if f.kind == "task" and self._present(f, now) and _distance(f, resource) <= radius
            ),
            key=lambda f: (_distance(f, resource), f.feature_id),
        )

    # ------------------------------------------------------------------ truth
    def _present(self, feature: Feature, now: float) -> bool:
        live = self._live[feature.feature_id]
        if feature.appear_s > now:
            return False
        if feature.kind == "task":
            return live.completed_at is None
        return live.remaining is None or live.remaining > 0

    def truth(self, feature_id: str) -> str | None:
        """The true type of a feature (for scoring and the scripted operator); None if unknown."""
        feature = self.features.get(feature_id)
        return feature.type if feature else None

    def feature_status(self, now: float | None = None) -> dict[str, FeatureStatus]:
        """Ground truth of every feature (state at `now`, default: the last step)."""
        at = self._last_step if now is None else _time(now)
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
        return {
            "scenario": self.scenario.name,
            "difficulty": self.scenario.difficulty,
            "seed": self.seed,
            "size_m": list(self.scenario.size_m),
            "categories": {
                name: f.category
                for name, f in self.domain.feature_types.items()
                if f.kind == "task"
            },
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


def _time(now: Any) -> float:
    if isinstance(now, bool) or not isinstance(now, int | float) or not math.isfinite(now):
        raise WorldError(f"time must be a finite number, got {now!r}")
    return float(now)


def _position(position: Any) -> tuple[float, float]:
    try:
        x, y = float(position[0]), float(position[1])
    except (TypeError, ValueError, IndexError):
        raise WorldError(f"position must be (x, y[, z]) numbers, got {position!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise WorldError(f"position must be finite, got {position!r}")
    return x, y


def _distance(a: Feature, b: Feature) -> float:
    return math.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1])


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
        "cause": r.cause,
    }


__all__ = [
    "Appearance",
    "Detection",
    "EffectResult",
    "FeatureStatus",
    "ScenarioError",
    "World",
    "WorldError",
]
