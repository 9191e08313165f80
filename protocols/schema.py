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
import typing
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, TypeVar, dataclass_transform

from ltlswarm.protocols.validators import (
    MAX_ITEMS,
    MAX_TEXT,
    NESTED_VALIDATORS,
    Fraction,
    Id,
    MessageError,
    Probability,
    Range,
    Seconds,
    Validator,
    _is_scalar,
    _kind,
    check_value,
    validator,
)

__all__ = [
    "MAX_ITEMS",
    "MAX_TEXT",
    "MESSAGE_TYPES",
    "Fraction",
    "Id",
    "Message",
    "MessageError",
    "Probability",
    "Range",
    "Record",
    "Seconds",
    "check_value",
    "from_plain",
    "message",
    "record",
    "validator",
]
_T = TypeVar("_T")


class Record:
    """Base of every schema dataclass (messages and the nested records inside them)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        for name, validate in _plan(type(self)).validators:
            value = getattr(self, name)
            try:
                checked = validate(value)
            except MessageError as error:
                raise error.under(name) from None
            if checked is not value:
                object.__setattr__(self, name, checked)
        self.check()

    def check(self) -> None:
        """Cross-field rules; override and raise MessageError(field, problem)."""

    def to_plain(self) -> dict[str, Any]:
        """Plain dict/list/scalar form, ready for msgpack or JSON."""
        plain = {}
        for name, simple in _plan(type(self)).plain_fields:
            value = getattr(self, name)
            plain[name] = value if simple else _plain(value)
        return plain


class Message(Record):
    """Base of top-level messages (the things put on a key). `TAG` names the type on the wire."""

    __slots__ = ()
    TAG: ClassVar[str] = ""
    DROPPABLE: ClassVar[bool] = False  # True: periodic telemetry the bus may drop when congested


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


@dataclasses.dataclass(frozen=True)
class _Plan:
    """How to check one record type: a validator per field, and the fields' defaults."""

    names: tuple[str, ...]
    field_set: frozenset[str]
    plain_fields: tuple[tuple[str, bool], ...]  # (name, True if its value is already plain)
    validators: tuple[tuple[str, Validator], ...]
    defaults: dict[str, Callable[[], Any]]


_PLANS: dict[type, _Plan] = {}


def _plan(cls: type) -> _Plan:
    plan = _PLANS.get(cls)
    if plan is None:
        hints = typing.get_type_hints(cls, include_extras=True)
        fields = dataclasses.fields(cls)
        defaults: dict[str, Callable[[], Any]] = {}
        for f in fields:
            if f.default is not dataclasses.MISSING:
                defaults[f.name] = _constant(f.default)
            elif f.default_factory is not dataclasses.MISSING:
                defaults[f.name] = f.default_factory
        plan = _Plan(
            names=tuple(f.name for f in fields),
            field_set=frozenset(f.name for f in fields),
            plain_fields=tuple((f.name, _is_scalar(hints[f.name])) for f in fields),
            validators=tuple((f.name, validator(hints[f.name])) for f in fields),
            defaults=defaults,
        )
        _PLANS[cls] = plan
    return plan


def _constant(value: Any) -> Callable[[], Any]:
    return lambda: value


def from_plain(cls: type[_T], data: Any, path: str = "body") -> _T:
    """Build a record of type `cls` from its plain form, validating every field."""
    try:
        return _build(cls, data)
    except MessageError as error:
        raise error.under(path) from None


def _build(cls: type[_T], data: Any) -> _T:
    if not isinstance(data, Mapping):
        raise MessageError("", f"expected a map for {cls.__name__}, got {_kind(data)}")
    plan = _plan(cls)
    for key in data:
        if key not in plan.field_set:
            raise MessageError(str(key), f"unknown field of {cls.__name__}")
    instance = object.__new__(cls)
    for name, validate in plan.validators:
        if name in data:
            try:
                value = validate(data[name])
            except MessageError as error:
                raise error.under(name) from None
        elif name in plan.defaults:
            value = validate(plan.defaults[name]())
        else:
            raise MessageError(name, "missing required field")
        object.__setattr__(instance, name, value)
    instance.check()  # type: ignore[attr-defined]
    return instance


def _plain(value: Any) -> Any:
    if isinstance(value, Record):
        return value.to_plain()
    if isinstance(value, tuple):
        return [_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {key: _plain(item) for key, item in value.items()}
    return value


def _nested_validator(hint: Any) -> Validator | None:
    if not (isinstance(hint, type) and issubclass(hint, Record)):
        return None
    record_type = hint

    def nested(value: Any) -> Any:
        return value if type(value) is record_type else _build(record_type, value)

    return nested


NESTED_VALIDATORS.append(_nested_validator)
