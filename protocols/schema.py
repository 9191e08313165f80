"""Typed message schema: the `@message` decorator, field constraints and validation.

Rules this module keeps:
- A message is a frozen, slotted, keyword-only dataclass registered under a unique tag.
- Every field is checked against its annotation when a message is built (in code or from a
  decoded payload), so a message that exists is valid. Decoding never trusts the wire.
- Supported annotations: str, int, float, bool, None unions, Literal[...], tuple[X, ...],
  dict[str, X] (stored read-only), nested messages/records, and `Annotated[...]` with the
  constraints below (`Id`, `Range`).
- Every problem raises `MessageError` naming the offending field by its dotted path.
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Callable, Mapping
from typing import Annotated, Any, ClassVar, Literal, TypeVar, Union, dataclass_transform

_T = TypeVar("_T")
_ID_PATTERN = re.compile(r"^[A-Za-z0-9_.:\-]{1,128}$")
MAX_TEXT = 65_536  # longest free-text string accepted
MAX_ITEMS = 4_096  # longest tuple/dict accepted


class MessageError(ValueError):
    """A payload or value that is not a valid message; `.field` names where, `.reason` what kind.

    `reason` is a short code used for metrics: not_msgpack, too_large, not_envelope,
    bad_version, unknown_type, bad_field, wrong_message.
    """

    def __init__(self, field: str, problem: str, reason: str = "bad_field") -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem
        self.reason = reason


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


class Record:
    """Base of every schema dataclass (messages and the nested records inside them)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        for field_name, hint in _hints(type(self)).items():
            value = getattr(self, field_name)
            checked = check_value(hint, value, field_name)
            if checked is not value:
                object.__setattr__(self, field_name, checked)
        self.check()

    def check(self) -> None:
        """Cross-field rules; override and raise MessageError(field, problem)."""

    def to_plain(self) -> dict[str, Any]:
        """Plain dict/list/scalar form, ready for msgpack or JSON."""
        return {name: _plain(getattr(self, name)) for name in _hints(type(self))}


class Message(Record):
    """Base of top-level messages (the things put on a key). `TAG` names the type on the wire."""

    __slots__ = ()
    TAG: ClassVar[str] = ""


MESSAGE_TYPES: dict[str, type[Message]] = {}


@dataclass_transform(
    frozen_default=True, kw_only_default=True, field_specifiers=(dataclasses.field,)
)
def record(cls: type[_T]) -> type[_T]:
    """Make `cls` a frozen keyword-only dataclass validated on construction."""
    return dataclasses.dataclass(frozen=True, slots=True, kw_only=True)(cls)


@dataclass_transform(
    frozen_default=True, kw_only_default=True, field_specifiers=(dataclasses.field,)
)
def message(tag: str) -> Callable[[type[_T]], type[_T]]:
    """Register `cls` as the message type sent under `tag` (unique)."""

    def register(cls: type[_T]) -> type[_T]:
        if tag in MESSAGE_TYPES:
            raise ValueError(f"message tag {tag!r} registered twice")
        built = dataclasses.dataclass(frozen=True, slots=True, kw_only=True)(cls)
        built.TAG = tag  # type: ignore[attr-defined]
        MESSAGE_TYPES[tag] = built  # type: ignore[assignment]
        return built

    return register


_HINT_CACHE: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    cached = _HINT_CACHE.get(cls)
    if cached is None:
        all_hints = typing.get_type_hints(cls, include_extras=True)
        cached = {f.name: all_hints[f.name] for f in dataclasses.fields(cls)}
        _HINT_CACHE[cls] = cached
    return cached


def from_plain(cls: type[_T], data: Any, path: str = "body") -> _T:
    """Build a record of type `cls` from its plain form, validating every field."""
    if not isinstance(data, Mapping):
        raise MessageError(path, f"expected a map for {cls.__name__}, got {_kind(data)}")
    hints = _hints(cls)
    for key in data:
        if key not in hints:
            raise MessageError(f"{path}.{key}", f"unknown field of {cls.__name__}")
    kwargs: dict[str, Any] = {}
    for name, hint in hints.items():
        if name in data:
            kwargs[name] = check_value(hint, data[name], f"{path}.{name}")
        elif not _has_default(cls, name):
            raise MessageError(f"{path}.{name}", "missing required field")
    try:
        return cls(**kwargs)
    except MessageError as error:
        raise MessageError(f"{path}.{error.field}", error.problem, error.reason) from None


def _has_default(cls: type, name: str) -> bool:
    field = next(f for f in dataclasses.fields(cls) if f.name == name)
    return (
        field.default is not dataclasses.MISSING or field.default_factory is not dataclasses.MISSING
    )


def check_value(hint: Any, value: Any, path: str) -> Any:
    """Validate `value` against annotation `hint`; return it in canonical form."""
    origin = typing.get_origin(hint)
    if origin is Annotated:
        base, *constraints = typing.get_args(hint)
        checked = check_value(base, value, path)
        for constraint in constraints:
            _apply_constraint(constraint, checked, path)
        return checked
    if origin in (Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return check_value(option, value, path)
            except MessageError as error:
                errors.append(error)
        if len(errors) == 1:
            raise errors[0]
        raise MessageError(path, f"{_kind(value)} matches none of {hint}")
    if origin is Literal:
        allowed = typing.get_args(hint)
        if isinstance(value, str) and value in allowed:
            return value
        raise MessageError(path, f"{value!r} is not one of {list(allowed)}")
    if origin is tuple:
        return _check_tuple(hint, value, path)
    if origin is dict:
        return _check_dict(hint, value, path)
    if isinstance(hint, type) and issubclass(hint, Record):
        if isinstance(value, hint):
            return value
        return from_plain(hint, value, path)
    return _check_scalar(hint, value, path)


def _check_scalar(hint: Any, value: Any, path: str) -> Any:
    if hint is bool:
        if isinstance(value, bool):
            return value
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            if abs(value) > 2**62:
                raise MessageError(path, "integer out of range")
            return value
    elif hint is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            number = float(value)
            if not math.isfinite(number):
                raise MessageError(path, f"{number} is not a finite number")
            return number
    elif hint is str:
        if isinstance(value, str):
            if len(value) > MAX_TEXT:
                raise MessageError(path, f"text longer than {MAX_TEXT} characters")
            return value
    else:
        raise TypeError(f"unsupported annotation {hint!r} at {path}")
    raise MessageError(path, f"expected {hint.__name__}, got {_kind(value)}")


def _check_tuple(hint: Any, value: Any, path: str) -> tuple[Any, ...]:
    if not isinstance(value, list | tuple):
        raise MessageError(path, f"expected a list, got {_kind(value)}")
    if len(value) > MAX_ITEMS:
        raise MessageError(path, f"more than {MAX_ITEMS} items")
    args = typing.get_args(hint)
    if len(args) == 2 and args[1] is Ellipsis:
        items = tuple(check_value(args[0], item, f"{path}[{i}]") for i, item in enumerate(value))
    else:
        if len(value) != len(args):
            raise MessageError(path, f"expected {len(args)} items, got {len(value)}")
        items = tuple(
            check_value(arg, item, f"{path}[{i}]")
            for i, (arg, item) in enumerate(zip(args, value, strict=True))
        )
    if isinstance(value, tuple) and all(a is b for a, b in zip(items, value, strict=True)):
        return value
    return items


def _check_dict(hint: Any, value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise MessageError(path, f"expected a map, got {_kind(value)}")
    if len(value) > MAX_ITEMS:
        raise MessageError(path, f"more than {MAX_ITEMS} entries")
    key_hint, value_hint = typing.get_args(hint)
    checked = {}
    for key, item in value.items():
        checked[check_value(key_hint, key, f"{path}<key>")] = check_value(
            value_hint, item, f"{path}.{key}"
        )
    return types.MappingProxyType(checked)


def _apply_constraint(constraint: Any, value: Any, path: str) -> None:
    if isinstance(constraint, _IdMarker):
        if not _ID_PATTERN.match(value):
            raise MessageError(
                path, f"{value[:40]!r} is not an id (1-128 of letters, digits, _ . : -)"
            )
    elif isinstance(constraint, Range):
        if constraint.low is not None and value < constraint.low:
            raise MessageError(path, f"{value} is below {constraint.low}")
        if constraint.high is not None and value > constraint.high:
            raise MessageError(path, f"{value} is above {constraint.high}")


def _plain(value: Any) -> Any:
    if isinstance(value, Record):
        return value.to_plain()
    if isinstance(value, tuple):
        return [_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {key: _plain(item) for key, item in value.items()}
    return value


def _kind(value: Any) -> str:
    return "nil" if value is None else type(value).__name__
