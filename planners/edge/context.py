"""Context analysis of an edge (pure): what each member observation means for the group.

`ContextAnalyzer.analyse(observation)` merges repeated sightings of one feature (by
`attributes["feature_id"]`, else by the same type within `merge_radius_m`) and returns a
`Finding`:

- `duplicate`: the feature is already known (as a task, a resource, rejected or asked about);
- `ask`: the confidence is below `threshold`; the operator must confirm, reclassify or
  reject it (`resolve(...)` later turns the answer into a task / resource finding); a
  confident sighting of the same feature meanwhile settles it without the operator (its
  later answer is then moot: `resolve` raises KeyError);
- `task`: a newly confirmed task feature;
- `new_resource_type`: the first resource of its type this group knows;
- `new_resource_instance`: another instance of a known resource type;
- `ignored`: a feature of a kind the group does not act on (obstacles) or of a type the
  domain does not know (named in `detail`).

Known resources (`resources`) are what subtask generation calls the group's perception
context; `add_resource` also takes resources reported by other groups.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Literal

from ltlswarm.protocols.telemetry import Observation

FindingKind = Literal[
    "duplicate", "ask", "task", "new_resource_type", "new_resource_instance", "ignored"
]
Point = tuple[float, float]


@dataclass(frozen=True)
class Finding:
    """What one observation means for the group."""

    kind: FindingKind
    feature_id: str
    feature_type: str
    position: Point
    confidence: float
    robot_id: str
    time: float
    detail: str = ""


@dataclass
class _Known:
    state: str  # asked | task | resource | rejected | ignored
    feature_type: str
    position: Point
    robot_id: str
    confidence: float
    time: float


@dataclass
class ContextAnalyzer:
    """The group's map of features it has seen (see module docstring)."""

    domain: Any
    threshold: float = 0.7
    merge_radius_m: float = 8.0
    known: dict[str, _Known] = field(default_factory=dict)
    resources: dict[str, dict[str, Point]] = field(default_factory=dict)  # type -> id -> xy

    def analyse(self, observation: Observation) -> Finding:
        """Classify one observation (see module docstring)."""
        feature_id = self._feature_id(observation)
        position = (float(observation.position.x), float(observation.position.y))
        finding = _finding_maker(observation, feature_id, position)
        canonical = self.domain.canonical_feature(observation.feature_type)
        entry = self.known.get(feature_id)
        if (
            entry is not None
            and entry.state == "asked"
            and canonical is not None
            and (observation.confidence >= self.threshold)
        ):  # a confident sighting by another robot settles a pending question
            del self.known[feature_id]
            kind = self.domain.feature_types[canonical].kind
            return self._accept(feature_id, canonical, kind, observation, position)
        if entry is not None:
            return finding("duplicate", observation.feature_type, entry.state)
        if canonical is None:
            self._remember(feature_id, "ignored", observation, position)
            return finding("ignored", observation.feature_type, "unknown feature type")
        kind = self.domain.feature_types[canonical].kind
        if observation.confidence < self.threshold:
            self._remember(feature_id, "asked", observation, position, canonical)
            return finding("ask", canonical, f"confidence {observation.confidence:.2f}")
        return self._accept(feature_id, canonical, kind, observation, position)

    def resolve(self, feature_id: str, choice: str, true_type: str | None = None) -> Finding:
        """The operator's answer (or the default) to an `ask`: confirm, reclassify, reject."""
        entry = self.known.get(feature_id)
        if entry is None or entry.state != "asked":
            raise KeyError(f"no pending detection {feature_id!r}")
        make = _finding_maker(None, feature_id, entry.position, entry)
        if choice == "reject":
            entry.state = "rejected"
            return make("duplicate", entry.feature_type, "rejected by the operator")
        feature_type = entry.feature_type
        if choice == "reclassify":
            canonical = self.domain.canonical_feature(true_type or "")
            if canonical is None:
                entry.state = "rejected"
                return make("ignored", str(true_type), "reclassified to an unknown type")
            feature_type = canonical
        kind = self.domain.feature_types[feature_type].kind
        del self.known[feature_id]
        fake = Observation(
            observation_id=f"resolved:{feature_id}",
            robot_id=entry.robot_id,
            feature_type=feature_type,
            kind=kind,
            position=_pos(entry.position),
            time=entry.time,
            confidence=1.0,
            attributes={"feature_id": feature_id},
        )
        return self._accept(feature_id, feature_type, kind, fake, entry.position)

    def add_resource(self, resource_id: str, resource_type: str, position: Point) -> FindingKind:
        """Record a resource (from our robots or another group): its finding kind."""
        of_type = self.resources.setdefault(resource_type, {})
        if resource_id in of_type:
            return "duplicate"
        first = not of_type
        of_type[resource_id] = position
        if resource_id not in self.known:
            self.known[resource_id] = _Known("resource", resource_type, position, "", 1.0, 0.0)
        return "new_resource_type" if first else "new_resource_instance"

    def remove_resource(self, resource_id: str) -> None:
        """Forget a resource instance (used up or found missing)."""
        for of_type in self.resources.values():
            of_type.pop(resource_id, None)

    def nearest_resource(self, resource_type: str, point: Point) -> tuple[str, Point] | None:
        """The known instance of `resource_type` nearest to `point`."""
        of_type = self.resources.get(resource_type, {})
        if not of_type:
            return None
        best = min(of_type.items(), key=lambda item: (math.dist(item[1], point), item[0]))
        return best

    # internals
    def _accept(
        self, feature_id: str, feature_type: str, kind: str, obs: Observation, position: Point
    ) -> Finding:
        make = _finding_maker(obs, feature_id, position)
        if kind == "task":
            self._remember(feature_id, "task", obs, position, feature_type)
            return make("task", feature_type, "")
        if kind == "resource":
            outcome = self.add_resource(feature_id, feature_type, position)
            self.known[feature_id] = _Known(
                "resource", feature_type, position, obs.robot_id, obs.confidence, obs.time
            )
            return make(outcome if outcome != "duplicate" else "duplicate", feature_type, "")
        self._remember(feature_id, "ignored", obs, position, feature_type)
        return make("ignored", feature_type, f"kind {kind}")

    def _remember(
        self,
        feature_id: str,
        state: str,
        obs: Observation,
        position: Point,
        feature_type: str | None = None,
    ) -> None:
        self.known[feature_id] = _Known(
            state,
            feature_type or obs.feature_type,
            position,
            obs.robot_id,
            obs.confidence,
            obs.time,
        )

    def _feature_id(self, obs: Observation) -> str:
        given = obs.attributes.get("feature_id", "")
        if given:
            return given
        canonical = self.domain.canonical_feature(obs.feature_type) or obs.feature_type
        here = (obs.position.x, obs.position.y)
        for feature_id, entry in self.known.items():
            if entry.feature_type == canonical and math.dist(entry.position, here) <= (
                self.merge_radius_m
            ):
                return feature_id
        return f"obs-{obs.robot_id}-{len(self.known)}"


def proposition_for(domain: Any, feature_type: str, feature_id: str) -> str:
    """The LTL proposition of a task instance: `<type abbreviation>_<n>` (n from the id)."""
    abbreviation = domain.feature_types[feature_type].proposition or "task"
    digits = re.findall(r"\d+", feature_id)
    number = int(digits[-1]) if digits else abs(hash(feature_id)) % 100000
    return f"{abbreviation}_{number}"


def _pos(point: Point) -> Any:
    from ltlswarm.protocols.messages import Position

    return Position(x=point[0], y=point[1])


def _finding_maker(obs: Observation | None, feature_id: str, position: Point, entry=None):
    robot = obs.robot_id if obs is not None else entry.robot_id
    confidence = obs.confidence if obs is not None else entry.confidence
    when = obs.time if obs is not None else entry.time

    def make(kind: FindingKind, feature_type: str, detail: str) -> Finding:
        return Finding(kind, feature_id, feature_type, position, confidence, robot, when, detail)

    return make
