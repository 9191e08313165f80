"""Generate the features of a scenario: positions, types and the discovery schedule.

Deterministic for a given seed: positions from `layout.place_points`, task types in the
scenario's counts, resource types in proportion to their weights (largest remainder, so
every weighted type is present), task appearance times: `initial_tasks` at t = 0, the rest
spread uniformly over the discovery window; resources at t = 0 unless listed as late.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ltlswarm.planners.world.config import ScenarioConfig, ScenarioError
from ltlswarm.planners.world.layout import place_points


@dataclass(frozen=True)
class Feature:
    """A feature placed in the plant (ground truth)."""

    feature_id: str
    type: str
    kind: str
    position: tuple[float, float]
    appear_s: float
    quantity: int | None = None
    """Uses left (resources); None is unlimited."""


def proportional_counts(total: int, weights: dict[str, float]) -> dict[str, int]:
    """Split `total` in proportion to `weights` (largest remainder, ties by name)."""
    positive = {k: w for k, w in weights.items() if w > 0}
    if total == 0 or not positive:
        return {}
    scale = sum(positive.values())
    raw = {k: total * w / scale for k, w in positive.items()}
    counts = {k: math.floor(v) for k, v in raw.items()}
    order = sorted(positive, key=lambda k: (-(raw[k] - counts[k]), k))
    for name in order[: total - sum(counts.values())]:
        counts[name] += 1
    return counts


def generate_features(
    scenario: ScenarioConfig, domain: Any, rng: np.random.Generator
) -> list[Feature]:
    """All features of the scenario (generated, then the explicit `[[feature]]` entries)."""
    points = place_points(
        scenario.layout,
        scenario.feature_count,
        scenario.size_m,
        rng,
        clusters=scenario.clusters,
        cluster_sigma_m=scenario.cluster_sigma_m,
        cluster_centres=np.array(scenario.cluster_centres) if scenario.cluster_centres else None,
        min_separation_m=scenario.min_separation_m,
    )
    types = [t for t, n in scenario.task_counts.items() for _ in range(n)]
    n_resources = scenario.feature_count - len(types)
    resource_counts = proportional_counts(n_resources, dict(scenario.resource_weights))
    types += [t for t, n in resource_counts.items() for _ in range(n)]
    order = rng.permutation(len(types))
    types = [types[i] for i in order]
    task_slots = [i for i, t in enumerate(types) if domain.feature_types[t].kind == "task"]
    appear = _task_schedule(len(task_slots), scenario, rng)
    schedule = dict(
        zip([task_slots[i] for i in rng.permutation(len(task_slots))], appear, strict=True)
    )
    features = []
    for index, (feature_type, point) in enumerate(zip(types, points, strict=True)):
        kind = domain.feature_types[feature_type].kind
        late = scenario.resource_late_s.get(feature_type, 0.0)
        when = schedule[index] if kind == "task" else late
        quantity = scenario.resource_quantity.get(feature_type) if kind == "resource" else None
        features.append(
            Feature(
                f"f{index:03d}",
                feature_type,
                kind,
                (round(float(point[0]), 2), round(float(point[1]), 2)),
                round(float(when), 2),
                quantity,
            )
        )
    for i, spec in enumerate(scenario.explicit_features):
        features.append(_explicit(spec, len(features), scenario, domain, f"feature[{i}]"))
    ids = [f.feature_id for f in features]
    if len(set(ids)) != len(ids):
        duplicated = sorted({i for i in ids if ids.count(i) > 1})
        raise ScenarioError(f"{scenario.source}: feature ids {duplicated} are not unique")
    return features


def _task_schedule(count: int, scenario: ScenarioConfig, rng: np.random.Generator) -> list[float]:
    initial = min(count, scenario.initial_tasks)
    low, high = scenario.discovery_window_s
    later = np.sort(rng.uniform(low, high, count - initial))
    return [0.0] * initial + [float(t) for t in later]


def _explicit(spec: Any, index: int, scenario: ScenarioConfig, domain: Any, where: str) -> Feature:
    ctx = f"{scenario.source}: {where}"
    if not isinstance(spec, dict):
        raise ScenarioError(f"{ctx}: must be a table")
    unknown = set(spec) - {"id", "type", "position", "appear_s", "quantity"}
    if unknown:
        raise ScenarioError(f"{ctx}: unknown fields {sorted(unknown)}")
    canonical = domain.canonical_feature(str(spec.get("type", "")))
    if canonical is None:
        raise ScenarioError(f"{ctx}.type: {spec.get('type')!r} is not a feature type")
    position = spec.get("position")
    if (
        not isinstance(position, list)
        or len(position) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in position)
        or not all(0 <= v <= s for v, s in zip(position, scenario.size_m, strict=True))
    ):
        raise ScenarioError(f"{ctx}.position: must be [x, y] inside the plant")
    appear = spec.get("appear_s", 0.0)
    if isinstance(appear, bool) or not isinstance(appear, int | float) or appear < 0:
        raise ScenarioError(f"{ctx}.appear_s: must be a number >= 0")
    kind = domain.feature_types[canonical].kind
    quantity = (
        spec.get("quantity", scenario.resource_quantity.get(canonical))
        if kind == "resource"
        else None
    )
    return Feature(
        str(spec.get("id", f"f{index:03d}")),
        canonical,
        kind,
        (float(position[0]), float(position[1])),
        float(appear),
        quantity,
    )
