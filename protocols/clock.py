"""The shared simulated clock: pure arithmetic between wall time and mission time.

Every actor of a run holds the same `SimClock` (it travels in the config, see
`to_dict`/`from_dict`), so simulated time agrees across processes without any message.
The clock never reads a clock itself: callers pass the wall time they read
(`time.monotonic()` in one process, `time.time()` across processes) and get mission
seconds back. Rules this module keeps:

- mission time is `sim_start + (wall - wall_start) * speedup`, monotonic in wall time;
- a speed-up change (`rebased`) keeps mission time continuous at the wall instant of the change;
- bad values (non-finite, speed-up <= 0) raise `ValueError` naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"clock field {name!r} must be a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"clock field {name!r} must be finite, got {value!r}")
    return number


@dataclass(frozen=True)
class SimClock:
    """Maps wall seconds to simulated mission seconds with a constant speed-up."""

    wall_start: float
    """Wall time (seconds, any epoch the callers share) at which mission time was `sim_start`."""
    speedup: float = 1.0
    """Simulated seconds per wall second (20.0 runs an 11-minute mission in 33 s)."""
    sim_start: float = 0.0
    """Mission time at `wall_start` (0 for a fresh mission, later for a resumed one)."""

    def __post_init__(self) -> None:
        _finite("wall_start", self.wall_start)
        _finite("sim_start", self.sim_start)
        if _finite("speedup", self.speedup) <= 0.0:
            raise ValueError(f"clock field 'speedup' must be > 0, got {self.speedup!r}")

    def now(self, wall: float) -> float:
        """Mission time at wall time `wall`."""
        return self.sim_start + (_finite("wall", wall) - self.wall_start) * self.speedup

    def wall_at(self, sim: float) -> float:
        """Wall time at which mission time reaches `sim`."""
        return self.wall_start + (_finite("sim", sim) - self.sim_start) / self.speedup

    def wall_delay(self, sim_seconds: float) -> float:
        """Wall seconds to wait so that `sim_seconds` of mission time pass (never negative)."""
        return max(0.0, _finite("sim_seconds", sim_seconds) / self.speedup)

    def sim_duration(self, wall_seconds: float) -> float:
        """Mission seconds that pass during `wall_seconds` of wall time."""
        return _finite("wall_seconds", wall_seconds) * self.speedup

    def rebased(self, wall: float, speedup: float) -> SimClock:
        """The clock that runs at `speedup` from wall time `wall` on, continuous at `wall`."""
        return SimClock(wall_start=wall, speedup=speedup, sim_start=self.now(wall))

    def to_dict(self) -> dict[str, float]:
        """Plain dict for configs and messages."""
        return {"wall_start": self.wall_start, "speedup": self.speedup, "sim_start": self.sim_start}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SimClock:
        """Inverse of `to_dict`; unknown keys or missing `wall_start` raise `ValueError`."""
        if not isinstance(data, Mapping):
            raise ValueError(f"clock must be a mapping, got {type(data).__name__}")
        unknown = set(data) - {"wall_start", "speedup", "sim_start"}
        if unknown:
            raise ValueError(f"clock has unknown fields {sorted(unknown)}")
        if "wall_start" not in data:
            raise ValueError("clock field 'wall_start' is missing")
        return cls(
            wall_start=_finite("wall_start", data["wall_start"]),
            speedup=_finite("speedup", data.get("speedup", 1.0)),
            sim_start=_finite("sim_start", data.get("sim_start", 0.0)),
        )
