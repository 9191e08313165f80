"""Compiled field validators: one cached function per annotation, errors naming the field.

`validator(hint)` returns a function that checks a value against the annotation and
returns it in canonical form (int -> float for float fields, list -> tuple, dict -> read-only
map), raising `MessageError`. Paths are built only on failure: each enclosing level adds its
field name or index with `MessageError.under`, so the happy path does no string work.
Record types plug themselves in through `NESTED_VALIDATORS` (see `ltlswarm.protocols.schema`).
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal, Union

_ID_PATTERN = re.compile(r"^[A-Za-z0-9_.:\-]{1,128}$")
MAX_TEXT = 65_536  # longest free-text string accepted
MAX_ITEMS = 4_096  # longest tuple/dict accepted


class MessageError(ValueError):
    """A payload or value that is not a valid message; `.field` names where, `.reason` what kind.

    `reason` is a short code used for metrics: not_msgpack, too_large, not_envelope,
    bad_version, unknown_type, bad_field, wrong_message.
    """

    def __init__(self, field: str, problem: str, reason: str = "bad_field") -> None:
        super().__init__(f"{field}: {problem}" if field else problem)
        self.field = field
        self.problem = problem
        self.reason = reason

    def under(self, parent: str) -> MessageError:
        """The same error seen from the enclosing field `parent` (paths grow outwards)."""
        if not self.field:
            field = parent
        elif self.field.startswith("["):
            field = f"{parent}{self.field}"
        else:
            field = f"{parent}.{self.field}"
        return MessageError(field, self.problem, self.reason)


@dataclasses.dataclass(frozen=True)
class Range:
    """Annotated constraint: a number within [low, high] (either bound may be None)."""

    low: float | None = None
    high: float | None = None


class _IdMarker:
    """Annotated marker: a non-empty id that is safe as one Zenoh key chunk."""


Id = Annotated[str, _IdMarker()]
"""An identifier: 1-128 characters of letters, digits, `_ . : -` (safe inside a key)."""
Probability = Annotated[float, Range(0.0, 1.0)]
Fraction = Annotated[float, Range(0.0, 1.0)]
Seconds = Annotated[float, Range(0.0, None)]
"""A non-negative duration or simulated-clock time, in seconds."""


Validator = Callable[[Any], Any]
_VALIDATORS: dict[Any, Validator] = {}
NESTED_VALIDATORS: list[Callable[[Any], Validator | None]] = []  # record-type hooks


def check_value(hint: Any, value: Any, path: str) -> Any:
    """Validate `value` against annotation `hint`; return it in canonical form."""
    try:
        return validator(hint)(value)
    except MessageError as error:
        raise error.under(path) from None


def validator(hint: Any) -> Validator:
    """The (cached) function that checks and canonicalises values of annotation `hint`."""
    compiled = _VALIDATORS.get(hint)
    if compiled is None:
        compiled = _compile(hint)
        _VALIDATORS[hint] = compiled
    return compiled


def _compile(hint: Any) -> Validator:
    origin = typing.get_origin(hint)
    if origin is Annotated:
        return _compile_annotated(hint)
    if origin in (Union, types.UnionType):
        return _compile_union(hint)
    if origin is Literal:
        allowed = frozenset(typing.get_args(hint))

        def literal(value: Any) -> Any:
            if type(value) is str and value in allowed:
                return value
            raise MessageError("", f"{value!r:.60} is not one of {sorted(allowed)}")

        return literal
    if origin is tuple:
        return _compile_tuple(hint)
    if origin is dict:
        return _compile_dict(hint)
    for hook in NESTED_VALIDATORS:
        nested = hook(hint)
        if nested is not None:
            return nested
    return _compile_scalar(hint)


def _compile_annotated(hint: Any) -> Validator:
    base, *constraints = typing.get_args(hint)
    inner = validator(base)
    checks = [c for c in constraints if isinstance(c, _IdMarker | Range)]
    if base is str and len(checks) == 1 and isinstance(checks[0], _IdMarker):
        match = _ID_PATTERN.match

        def identifier(value: Any) -> Any:
            if type(value) is str and match(value):
                return value
            inner(value)  # raises the type error for non-strings
            _apply_constraint(checks[0], value)
            return value

        return identifier

    def annotated(value: Any) -> Any:
        value = inner(value)
        for constraint in checks:
            _apply_constraint(constraint, value)
        return value

    return annotated


def _compile_union(hint: Any) -> Validator:
    options = typing.get_args(hint)
    none_ok = type(None) in options
    compiled = [validator(o) for o in options if o is not type(None)]

    def union(value: Any) -> Any:
        if value is None and none_ok:
            return None
        errors = []
        for option in compiled:
            try:
                return option(value)
            except MessageError as error:
                errors.append(error)
        if len(errors) == 1:
            raise errors[0]
        raise MessageError("", f"{_kind(value)} matches none of {hint}")

    return union


def _compile_scalar(hint: Any) -> Validator:
    if hint is bool:

        def boolean(value: Any) -> Any:
            if type(value) is bool:
                return value
            raise MessageError("", f"expected bool, got {_kind(value)}")

        return boolean
    if hint is int:

        def integer(value: Any) -> Any:
            if type(value) is int:
                if -(2**62) <= value <= 2**62:
                    return value
                raise MessageError("", "integer out of range")
            raise MessageError("", f"expected int, got {_kind(value)}")

        return integer
    if hint is float:

        def number(value: Any) -> Any:
            kind = type(value)
            if kind is float or kind is int:
                number = float(value)
                if math.isfinite(number):
                    return number
                raise MessageError("", f"{number} is not a finite number")
            raise MessageError("", f"expected float, got {_kind(value)}")

        return number
    if hint is str:

        def text(value: Any) -> Any:
            if type(value) is str:
                if len(value) <= MAX_TEXT:
                    return value
                raise MessageError("", f"text longer than {MAX_TEXT} characters")
            raise MessageError("", f"expected str, got {_kind(value)}")

        return text
    raise TypeError(f"unsupported annotation {hint!r}")


def _compile_tuple(hint: Any) -> Validator:
    args = typing.get_args(hint)
    if not (len(args) == 2 and args[1] is Ellipsis):
        raise TypeError(f"only variadic tuples are supported, not {hint!r}")
    item = validator(args[0])

    def sequence(value: Any) -> Any:
        if not isinstance(value, list | tuple):
            raise MessageError("", f"expected a list, got {_kind(value)}")
        if len(value) > MAX_ITEMS:
            raise MessageError("", f"more than {MAX_ITEMS} items")
        checked = []
        for index, element in enumerate(value):
            try:
                checked.append(item(element))
            except MessageError as error:
                raise error.under(f"[{index}]") from None
        if type(value) is tuple and all(a is b for a, b in zip(checked, value, strict=True)):
            return value
        return tuple(checked)

    return sequence


def _compile_dict(hint: Any) -> Validator:
    key_hint, value_hint = typing.get_args(hint)
    check_key, check_item = validator(key_hint), validator(value_hint)

    def mapping(value: Any) -> Any:
        if not isinstance(value, Mapping):
            raise MessageError("", f"expected a map, got {_kind(value)}")
        if len(value) > MAX_ITEMS:
            raise MessageError("", f"more than {MAX_ITEMS} entries")
        if type(value) is types.MappingProxyType and not value:
            return value
        checked = {}
        for key, item in value.items():
            try:
                checked[check_key(key)] = check_item(item)
            except MessageError as error:
                raise error.under(str(key)) from None
        return types.MappingProxyType(checked)

    return mapping


def _apply_constraint(constraint: Any, value: Any) -> None:
    if isinstance(constraint, _IdMarker):
        if not _ID_PATTERN.match(value):
            raise MessageError(
                "", f"{value[:40]!r} is not an id (1-128 of letters, digits, _ . : -)"
            )
    elif isinstance(constraint, Range):
        if constraint.low is not None and value < constraint.low:
            raise MessageError("", f"{value} is below {constraint.low}")
        if constraint.high is not None and value > constraint.high:
            raise MessageError("", f"{value} is above {constraint.high}")


def _is_scalar(hint: Any) -> bool:
    """True if values of `hint` are str/int/float/bool/None only (no conversion needed)."""
    origin = typing.get_origin(hint)
    if origin is Annotated:
        return _is_scalar(typing.get_args(hint)[0])
    if origin in (Union, types.UnionType):
        return all(_is_scalar(option) for option in typing.get_args(hint))
    return origin is Literal or hint in (str, int, float, bool, type(None))


def _kind(value: Any) -> str:
    return "nil" if value is None else type(value).__name__
