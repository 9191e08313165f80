"""Operator request/response protocol: a state-machine table, with no I/O and no clock.

An edge asks its operator at five trigger points (`RequestKind`). Each request is
PENDING until the operator answers (ANSWERED) or its deadline passes (TIMED_OUT); a
timed-out request then gets the kind's safe default applied (DEFAULTED). Rules this
file keeps (h11 style — the table is the protocol):

- `TRANSITIONS[(state, event)]` is defined for EVERY state × event pair; an event that
  makes no sense in a state maps to a transition that keeps the state and says why.
- Time is explicit: callers pass `now` (simulated seconds); `OperatorFlow.tick(now)`
  fires the deadlines. A late answer never overrides a default already applied.
- Every kind has a timeout and a safe default in `KIND_SPECS`; an answer whose choice is
  not one of the kind's options is rejected and the request stays pending.

The scripted operator policy for demos and tests is `ltlswarm.protocols.operator_script`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any


class RequestKind(enum.StrEnum):
    """The trigger points at which an edge asks its operator."""

    LOW_CONFIDENCE_DETECTION = "low_confidence_detection"
    NEW_TASK_TYPE = "new_task_type"
    SCHEME_CONFIRMATION = "scheme_confirmation"
    INFEASIBLE_ASSIGNMENT = "infeasible_assignment"
    EXPLORATION_FAILURE = "exploration_failure"


class RequestState(enum.StrEnum):
    """Lifecycle of one request."""

    PENDING = "pending"
    ANSWERED = "answered"
    TIMED_OUT = "timed_out"
    DEFAULTED = "defaulted"


class FlowEvent(enum.StrEnum):
    """What can happen to a request."""

    VALID_ANSWER = "valid_answer"
    INVALID_ANSWER = "invalid_answer"
    DEADLINE = "deadline"
    APPLY_DEFAULT = "apply_default"


@dataclass(frozen=True)
class Transition:
    """One cell of the table: where the request goes and what the caller is told."""

    next_state: RequestState
    accepted: bool
    """True when the event changed the request (its effect must be acted upon)."""
    note: str


_S, _E = RequestState, FlowEvent
TRANSITIONS: Mapping[tuple[RequestState, FlowEvent], Transition] = MappingProxyType(
    {
        (_S.PENDING, _E.VALID_ANSWER): Transition(_S.ANSWERED, True, "operator answered"),
        (_S.PENDING, _E.INVALID_ANSWER): Transition(_S.PENDING, False, "answer refused; pending"),
        (_S.PENDING, _E.DEADLINE): Transition(_S.TIMED_OUT, True, "deadline passed"),
        (_S.PENDING, _E.APPLY_DEFAULT): Transition(_S.PENDING, False, "no default before deadline"),
        (_S.ANSWERED, _E.VALID_ANSWER): Transition(_S.ANSWERED, False, "already answered; ignored"),
        (_S.ANSWERED, _E.INVALID_ANSWER): Transition(
            _S.ANSWERED, False, "already answered; ignored"
        ),
        (_S.ANSWERED, _E.DEADLINE): Transition(_S.ANSWERED, False, "answered in time; no timeout"),
        (_S.ANSWERED, _E.APPLY_DEFAULT): Transition(_S.ANSWERED, False, "answered; no default"),
        (_S.TIMED_OUT, _E.VALID_ANSWER): Transition(
            _S.TIMED_OUT, False, "late answer; default wins"
        ),
        (_S.TIMED_OUT, _E.INVALID_ANSWER): Transition(
            _S.TIMED_OUT, False, "late answer; default wins"
        ),
        (_S.TIMED_OUT, _E.DEADLINE): Transition(_S.TIMED_OUT, False, "already timed out"),
        (_S.TIMED_OUT, _E.APPLY_DEFAULT): Transition(_S.DEFAULTED, True, "safe default applied"),
        (_S.DEFAULTED, _E.VALID_ANSWER): Transition(
            _S.DEFAULTED, False, "late answer; default stays"
        ),
        (_S.DEFAULTED, _E.INVALID_ANSWER): Transition(_S.DEFAULTED, False, "late; default stays"),
        (_S.DEFAULTED, _E.DEADLINE): Transition(_S.DEFAULTED, False, "already defaulted"),
        (_S.DEFAULTED, _E.APPLY_DEFAULT): Transition(_S.DEFAULTED, False, "already defaulted"),
    }
)
FINAL_STATES = frozenset({RequestState.ANSWERED, RequestState.DEFAULTED})


@dataclass(frozen=True)
class KindSpec:
    """Options, timeout and safe default of one request kind."""

    options: tuple[str, ...]
    default: str
    timeout_s: float
    why_default_is_safe: str


KIND_SPECS: Mapping[RequestKind, KindSpec] = MappingProxyType(
    {
        RequestKind.LOW_CONFIDENCE_DETECTION: KindSpec(
            ("confirm", "reclassify", "reject"),
            "confirm",
            20.0,
            "a suspected hazard is treated as real until a human rules it out",
        ),
        RequestKind.NEW_TASK_TYPE: KindSpec(
            ("approve", "edit", "reject"),
            "approve",
            30.0,
            "the new task joins the mission under the standard response rule G(obs -> F rep)",
        ),
        RequestKind.SCHEME_CONFIRMATION: KindSpec(
            ("accept", "choose", "reject"),
            "accept",
            15.0,
            "the top-ranked scheme has passed validation (skills, resources, acyclicity)",
        ),
        RequestKind.INFEASIBLE_ASSIGNMENT: KindSpec(
            ("escalate", "wait", "drop"),
            "escalate",
            20.0,
            "the cloud re-allocates the task to a group that has the capability",
        ),
        RequestKind.EXPLORATION_FAILURE: KindSpec(
            ("backup_scheme", "extend", "abandon"),
            "backup_scheme",
            20.0,
            "the validated backup scheme needs no missing resource",
        ),
    }
)


@dataclass(frozen=True)
class OperatorRequest:
    """A question to the operator of one group."""

    request_id: str
    kind: RequestKind
    group: str
    created_at: float
    deadline: float
    payload: Mapping[str, Any] = field(default_factory=dict)
    options: tuple[str, ...] = ()


@dataclass(frozen=True)
class Resolution:
    """How a request ended: the operator's answer or the safe default."""

    request_id: str
    kind: RequestKind
    state: RequestState
    choice: str
    value: Any
    by: str
    """"operator" or "default"."""
    resolved_at: float
    latency_s: float


@dataclass(frozen=True)
class AnswerOutcome:
    """What happened to one answer (accepted or why not)."""

    request_id: str
    accepted: bool
    state: RequestState
    note: str
    resolution: Resolution | None = None
    """The operator's resolution when `accepted`."""
    applied_default: Resolution | None = None
    """Set when this late answer was the first to notice the deadline: the default it applied
    (act on it exactly as on a default returned by `tick`)."""


class OperatorFlowError(ValueError):
    """Misuse of the flow: unknown request id, duplicate id, bad time or timeout."""


@dataclass
class _Entry:
    request: OperatorRequest
    state: RequestState = RequestState.PENDING
    resolution: Resolution | None = None


class OperatorFlow:
    """All requests of one edge, driven by explicit events and times (no clock inside)."""

    def __init__(self, timeouts: Mapping[str, float] | None = None) -> None:
        self._timeouts = {kind: spec.timeout_s for kind, spec in KIND_SPECS.items()}
        for name, seconds in (timeouts or {}).items():
            kind = parse_kind(name)
            if (
                isinstance(seconds, bool)
                or not isinstance(seconds, int | float)
                or not (math.isfinite(seconds) and seconds > 0)
            ):
                raise OperatorFlowError(f"timeout for {name!r} must be a positive number")
            self._timeouts[kind] = float(seconds)
        self._entries: dict[str, _Entry] = {}

    def open(
        self,
        request_id: str,
        kind: str | RequestKind,
        group: str,
        now: float,
        payload: Mapping[str, Any] | None = None,
    ) -> OperatorRequest:
        """Open a request; its deadline is `now` + the kind's timeout."""
        if request_id in self._entries:
            raise OperatorFlowError(f"request id {request_id!r} is already open")
        _check_time(now)
        kind = parse_kind(kind)
        request = OperatorRequest(
            request_id,
            kind,
            group,
            now,
            now + self._timeouts[kind],
            dict(payload or {}),
            KIND_SPECS[kind].options,
        )
        self._entries[request_id] = _Entry(request)
        return request

    def answer(self, request_id: str, choice: str, now: float, value: Any = None) -> AnswerOutcome:
        """Apply an operator answer; invalid choices and late answers are refused with a note."""
        entry = self._entry(request_id)
        _check_time(now)
        applied_default = None
        if entry.state is RequestState.PENDING and now >= entry.request.deadline:
            self._fire(entry, FlowEvent.DEADLINE, now)
            self._fire(entry, FlowEvent.APPLY_DEFAULT, now)
            applied_default = entry.resolution
        valid = choice in entry.request.options
        event = FlowEvent.VALID_ANSWER if valid else FlowEvent.INVALID_ANSWER
        transition = TRANSITIONS[(entry.state, event)]
        note = transition.note
        if not valid and entry.state is RequestState.PENDING:
            note = f"{note}: {choice!r} is not one of {list(entry.request.options)}"
        if transition.accepted:
            entry.resolution = _resolve(
                entry.request, transition.next_state, choice, value, "operator", now
            )
        entry.state = transition.next_state
        return AnswerOutcome(
            request_id,
            transition.accepted,
            entry.state,
            note,
            entry.resolution if transition.accepted else None,
            applied_default,
        )

    def tick(self, now: float) -> list[Resolution]:
        """Fire every passed deadline and apply the safe defaults; returns the new defaults."""
        _check_time(now)
        resolved = []
        for entry in self._entries.values():
            if entry.state is RequestState.PENDING and now >= entry.request.deadline:
                self._fire(entry, FlowEvent.DEADLINE, now)
                self._fire(entry, FlowEvent.APPLY_DEFAULT, now)
                assert entry.resolution is not None
                resolved.append(entry.resolution)
        return resolved

    def state(self, request_id: str) -> RequestState:
        """Current state of a request."""
        return self._entry(request_id).state

    def resolution(self, request_id: str) -> Resolution | None:
        """The answer or default of a resolved request, else None."""
        return self._entry(request_id).resolution

    def pending(self) -> list[OperatorRequest]:
        """Requests still waiting, oldest first."""
        return [e.request for e in self._entries.values() if e.state is RequestState.PENDING]

    def next_deadline(self) -> float | None:
        """Earliest deadline among pending requests (when the caller should tick next)."""
        return min((r.deadline for r in self.pending()), default=None)

    def resolutions(self) -> list[Resolution]:
        """Every resolution so far, in opening order (for the report)."""
        return [e.resolution for e in self._entries.values() if e.resolution is not None]

    def request(self, request_id: str) -> OperatorRequest:
        """The request opened as `request_id` (OperatorFlowError if unknown)."""
        return self._entry(request_id).request

    def _entry(self, request_id: str) -> _Entry:
        try:
            return self._entries[request_id]
        except KeyError:
            raise OperatorFlowError(f"unknown request id {request_id!r}") from None

    def _fire(self, entry: _Entry, event: FlowEvent, now: float) -> None:
        transition = TRANSITIONS[(entry.state, event)]
        if transition.accepted and transition.next_state is RequestState.DEFAULTED:
            spec = KIND_SPECS[entry.request.kind]
            entry.resolution = _resolve(
                entry.request, RequestState.DEFAULTED, spec.default, None, "default", now
            )
        entry.state = transition.next_state


def _resolve(
    request: OperatorRequest, state: RequestState, choice: str, value: Any, by: str, now: float
) -> Resolution:
    return Resolution(
        request.request_id,
        request.kind,
        state,
        choice,
        value,
        by,
        now,
        max(0.0, now - request.created_at),
    )


def parse_kind(name: str | RequestKind) -> RequestKind:
    """The RequestKind named `name`; OperatorFlowError listing the known kinds if none."""
    try:
        return RequestKind(name)
    except ValueError:
        raise OperatorFlowError(
            f"unknown request kind {name!r}; known: {[k.value for k in RequestKind]}"
        ) from None


def _check_time(now: float) -> None:
    if isinstance(now, bool) or not isinstance(now, int | float) or not math.isfinite(now):
        raise OperatorFlowError(f"time must be a finite number, got {now!r}")


# ---------------------------------------------------------------- bridge to protocols.messages
# OperatorRequest / OperatorResponse messages carry the same `kind` names (their Literal
# includes every RequestKind) and an accept / edit / reject `decision`. Every kind's options
# are ordered (accept-like, edit-like, reject-like), so a decision maps to an option and back.
MESSAGE_KINDS: Mapping[RequestKind, str] = MappingProxyType(
    {kind: kind.value for kind in RequestKind}
)
DECISIONS = ("accept", "edit", "reject")


def choice_for_decision(kind: str | RequestKind, decision: str) -> str:
    """The option of `kind` that an accept / edit / reject decision stands for."""
    if decision not in DECISIONS:
        raise OperatorFlowError(f"decision must be one of {DECISIONS}, got {decision!r}")
    return KIND_SPECS[parse_kind(kind)].options[DECISIONS.index(decision)]


def decision_for_choice(kind: str | RequestKind, choice: str) -> str:
    """The accept / edit / reject decision an option of `kind` belongs to."""
    options = KIND_SPECS[parse_kind(kind)].options
    if choice not in options:
        raise OperatorFlowError(f"{choice!r} is not one of {list(options)}")
    return DECISIONS[options.index(choice)]
