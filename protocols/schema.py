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


Validator = Callable[[Any], Any]


@dataclasses.dataclass(frozen=True)
class _Plan:
    """How to check one record type: a validator per field, and the fields' defaults."""

    names: tuple[str, ...]
    field_set: frozenset[str]
    plain_fields: tuple[tuple[str, bool], ...]  # (name, True if its value is already plain)
    validators: tuple[tuple[str, Validator], ...]
    defaults: dict[str, Callable[[], Any]]


_PLANS: dict[type, _Plan] = {}
_VALIDATORS: dict[Any, Validator] = {}


def _plan(cls: type) -> _Plan:
    plan = _PLANS.get(cls)
    if plan is None:
        hints = typing.get_type_hints(cls, include_extras=True)
        fields = dataclasses.fields(cls)
        defaults: dict[str, Callable[[], Any]] = {}
        for f in fields:
            if f.default is not dataclasses.MISSING:
                defaults[f.name] = lambda value=f.default: value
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
    if isinstance(hint, type) and issubclass(hint, Record):
        record_type = hint

        def nested(value: Any) -> Any:
            return value if type(value) is record_type else _build(record_type, value)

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
