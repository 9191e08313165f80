"""Value types of the world: what `World` returns, and its argument checks."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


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
    pending: bool = False
    """True when the robots so far are too few (table S3 counts) and the world waits, within
    the join window, for more robots applying the same skill to the same feature."""
    robots: tuple[str, ...] = ()
    """The robots whose joint action produced the result."""
    joined: bool = False
    """True when the asking robots' team already acted (a partner's later question about
    the same joint action): the effects and completions were reported then, not again."""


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


def check_time(now: Any) -> float:
    """`now` as a float; WorldError unless a finite number."""
    if isinstance(now, bool) or not isinstance(now, int | float) or not math.isfinite(now):
        raise WorldError(f"time must be a finite number, got {now!r}")
    return float(now)


def check_position(position: Any) -> tuple[float, float]:
    """(x, y) of an (x, y[, z]) sequence; WorldError unless finite numbers."""
    try:
        x, y = float(position[0]), float(position[1])
    except (TypeError, ValueError, IndexError, KeyError):
        raise WorldError(f"position must be (x, y[, z]) numbers, got {position!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise WorldError(f"position must be finite, got {position!r}")
    return x, y
