"""The simulated radio links: which pairs of actors can hear each other, when.

Pure: `LinkModel.up(a, b, now, position_of)` says whether a message from `a` reaches `b` at
simulated time `now`. Links are up unless an `Outage` covers the pair:

- `Outage(side_a, side_b, start, end)`: nothing passes between an actor of `side_a` and one
  of `side_b` (either direction) during [start, end);
- `bases` + `base_range_m`: a robot of the outage within `base_range_m` of its own base
  still gets through (the base's short-range link: where a rendezvous happens);
- `windows`: planned contact windows (start, end) inside the outage during which the link
  works (e.g. a backhaul pass); the same windows go into the actors' `RendezvousPlan`.

The transport (`ltlswarm.actors.runtime.outbox`) drops what the model says does not pass:
planners never see the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

PositionOf = Callable[[str], tuple[float, float] | None]


@dataclass(frozen=True)
class Outage:
    """One link outage between two sets of actors (see the module docstring)."""

    side_a: frozenset[str]
    side_b: frozenset[str]
    start: float
    end: float
    bases: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # robot -> base
    base_range_m: float = 0.0
    windows: tuple[tuple[float, float], ...] = ()
    name: str = "link_down"

    def __post_init__(self) -> None:
        if not self.side_a or not self.side_b:
            raise ValueError(f"outage {self.name}: both sides need at least one actor")
        if not (0.0 <= self.start < self.end):
            raise ValueError(
                f"outage {self.name}: need 0 <= start < end, got {self.start}, {self.end}"
            )
        if self.base_range_m < 0:
            raise ValueError(f"outage {self.name}: base_range_m must be >= 0")
        for lo, hi in self.windows:
            if not lo < hi:
                raise ValueError(f"outage {self.name}: window ({lo}, {hi}) is empty")

    def separates(self, a: str, b: str) -> bool:
        """True when `a` and `b` are on opposite sides."""
        return (a in self.side_a and b in self.side_b) or (a in self.side_b and b in self.side_a)

    def blocks(self, a: str, b: str, now: float, position_of: PositionOf | None = None) -> bool:
        """True when this outage stops traffic between `a` and `b` at `now`."""
        if not (self.start <= now < self.end) or not self.separates(a, b):
            return False
        if any(lo <= now < hi for lo, hi in self.windows):
            return False
        if self.base_range_m > 0 and position_of is not None:
            for robot in (a, b):
                base = self.bases.get(robot)
                where = position_of(robot) if base is not None else None
                if base and where and math.dist(where, base) <= self.base_range_m:
                    return False
        return True


class LinkModel:
    """All outages of a run; shared by the actors of one process (the simulated radio)."""

    def __init__(self, outages: Iterable[Outage] = ()) -> None:
        self.outages: list[Outage] = list(outages)
        self.dropped = 0  # messages the model stopped

    def add(self, outage: Outage) -> None:
        """One more outage."""
        self.outages.append(outage)

    def up(self, a: str, b: str, now: float, position_of: PositionOf | None = None) -> bool:
        """Does a message from `a` reach `b` at `now`?"""
        return not any(o.blocks(a, b, now, position_of) for o in self.outages)

    def passes(self, a: str, b: str, now: float, position_of: PositionOf | None = None) -> bool:
        """`up`, counting what is dropped."""
        ok = self.up(a, b, now, position_of)
        if not ok:
            self.dropped += 1
        return ok
