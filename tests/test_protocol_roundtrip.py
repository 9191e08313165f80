"""Property test: any valid message, generated from its own annotations, survives the codec."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Annotated, Any, Literal, Union

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ltlswarm.protocols import MESSAGE_TYPES, MessageError, decode, encode, to_json
from ltlswarm.protocols.schema import Range, Record
from ltlswarm.protocols.validators import _IdMarker

# fields whose random values would almost never satisfy a cross-field rule
OVERRIDES: dict[tuple[str, str], st.SearchStrategy[Any]] = {
    ("Subtask", "depends_on"): st.just(()),
}


def strategy_for(hint: Any, owner: str = "", field: str = "") -> st.SearchStrategy[Any]:
    """A Hypothesis strategy for values of annotation `hint` (inverse of the validators)."""
    if (owner, field) in OVERRIDES:
        return OVERRIDES[(owner, field)]
    origin = typing.get_origin(hint)
    if origin is Annotated:
        base, *constraints = typing.get_args(hint)
        for constraint in constraints:
            if isinstance(constraint, _IdMarker):
                return st.from_regex(r"\A[A-Za-z0-9_.:\-]{1,16}\Z")
            if isinstance(constraint, Range):
                if base is int:
                    return st.integers(
                        int(constraint.low or -(2**62)), int(constraint.high or 2**62)
                    )
                return st.floats(
                    constraint.low, constraint.high, allow_nan=False, allow_infinity=False
                )
        return strategy_for(base)
    if origin in (Union, types.UnionType):
        return st.one_of([strategy_for(option) for option in typing.get_args(hint)])
    if origin is Literal:
        return st.sampled_from(typing.get_args(hint))
    if origin is tuple:
        return st.lists(strategy_for(typing.get_args(hint)[0]), max_size=3).map(tuple)
    if origin is dict:
        key, value = typing.get_args(hint)
        return st.dictionaries(strategy_for(key), strategy_for(value), max_size=3)
    if hint is type(None):
        return st.none()
    if isinstance(hint, type) and issubclass(hint, Record):
        return records(hint)
    return {
        str: st.text(max_size=20),
        int: st.integers(-(2**62), 2**62),
        float: st.floats(allow_nan=False, allow_infinity=False),
        bool: st.booleans(),
    }[hint]


def records(cls: type) -> st.SearchStrategy[Any]:
    """Valid instances of a record type (draws that break a cross-field rule are skipped)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    fields = {
        f.name: strategy_for(hints[f.name], cls.__name__, f.name) for f in dataclasses.fields(cls)
    }

    @st.composite
    def build(draw: st.DrawFn) -> Any:
        values = {name: draw(strategy) for name, strategy in fields.items()}
        try:
            return cls(**values)
        except MessageError:
            assume(False)

    return build()


@pytest.mark.parametrize("tag", sorted(MESSAGE_TYPES))
def test_generated_messages_round_trip(tag: str) -> None:
    """For every type: decode(encode(m)) == m and the JSON form is stable, for random valid m."""

    @settings(
        max_examples=60,
        deadline=None,
        suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
    )
    @given(records(MESSAGE_TYPES[tag]))
    def check(msg: Any) -> None:
        again = decode(encode(msg))
        assert again == msg
        assert to_json(again) == to_json(msg)

    check()
