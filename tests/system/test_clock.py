"""The shared simulated clock converts wall time to mission time and back, exactly."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ltlswarm.protocols.clock import SimClock

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
speeds = st.floats(min_value=0.01, max_value=1000.0)


def test_now_scales_elapsed_wall_time_by_speedup() -> None:
    """Ten wall seconds at speed-up 20 are 200 mission seconds."""
    clock = SimClock(wall_start=100.0, speedup=20.0)
    assert clock.now(100.0) == 0.0
    assert clock.now(110.0) == pytest.approx(200.0)
    assert clock.wall_delay(660.0) == pytest.approx(33.0)
    assert clock.sim_duration(2.0) == pytest.approx(40.0)


@given(wall_start=finite, speedup=speeds, sim_start=finite, sim=finite)
def test_wall_at_inverts_now(
    wall_start: float, speedup: float, sim_start: float, sim: float
) -> None:
    """now(wall_at(t)) == t for any clock (up to float rounding)."""
    clock = SimClock(wall_start=wall_start, speedup=speedup, sim_start=sim_start)
    assert clock.now(clock.wall_at(sim)) == pytest.approx(sim, rel=1e-9, abs=1e-6)


@given(speedup=speeds, new_speed=speeds, wall=finite)
def test_rebased_clock_is_continuous(speedup: float, new_speed: float, wall: float) -> None:
    """Changing the speed-up never makes mission time jump."""
    clock = SimClock(wall_start=0.0, speedup=speedup)
    faster = clock.rebased(wall, new_speed)
    assert faster.now(wall) == pytest.approx(clock.now(wall), rel=1e-9, abs=1e-6)
    scale = max(1.0, abs(faster.now(wall)))  # float spacing of the values subtracted
    assert faster.now(wall + 1.0) - faster.now(wall) == pytest.approx(new_speed, abs=1e-9 * scale)


def test_dict_round_trip() -> None:
    """A clock survives to_dict/from_dict (how it travels in configs)."""
    clock = SimClock(wall_start=12.5, speedup=3.0, sim_start=40.0)
    assert SimClock.from_dict(clock.to_dict()) == clock


@pytest.mark.parametrize(
    ("fields", "named"),
    [
        ({"wall_start": 0.0, "speedup": 0.0}, "speedup"),
        ({"wall_start": 0.0, "speedup": -2.0}, "speedup"),
        ({"wall_start": math.nan}, "wall_start"),
        ({"wall_start": 0.0, "sim_start": math.inf}, "sim_start"),
        ({"wall_start": "soon"}, "wall_start"),
        ({"wall_start": True}, "wall_start"),
        ({"speedup": 2.0}, "wall_start"),
        ({"wall_start": 0.0, "tick": 1}, "unknown"),
    ],
)
def test_bad_clock_fields_are_named(fields: dict, named: str) -> None:
    """A malformed clock config raises ValueError naming the field."""
    with pytest.raises(ValueError, match=named):
        SimClock.from_dict(fields)


def test_bad_wall_argument_is_rejected() -> None:
    """now() refuses NaN instead of returning NaN mission time."""
    with pytest.raises(ValueError, match="wall"):
        SimClock(wall_start=0.0).now(math.nan)
