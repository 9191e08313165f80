"""The records of the cloud's repository: tasks, resources, schemes, missions, events.

Pure data shared by the cloud's core (`ltlswarm.planners.cloud`), which makes and reads
them, and the SQLite store (`ltlswarm.actors.cloud.store`), which keeps them. Structured
values are plain JSON-ready mappings; a mission's monitor state is the reachable automaton
states per conjunct (`MissionRecord.automaton_state`, sorted tuples; `state()` gives the
LTL engine's frozensets back).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

TASK_STATES = ("found", "allocated", "scheduled", "executing", "completed", "failed", "cancelled")
RESOURCE_STATES = ("available", "reserved", "used_up")
MISSION_STATUSES = ("pending", "satisfied", "violated")


@dataclass(frozen=True)
class TaskRecord:
    """A task instance the cloud knows about."""

    task_id: str
    type: str
    state: str = "found"
    group: str | None = None
    feature_id: str | None = None
    position: tuple[float, float] | None = None
    proposition: str | None = None
    created_at: float = 0.0
    updated_at: float = 0.0
    cause: str = ""
    """Why it failed or was cancelled (empty otherwise)."""
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ResourceRecord:
    """A resource instance found in the plant."""

    resource_id: str
    type: str
    state: str = "available"
    position: tuple[float, float] | None = None
    found_at: float = 0.0
    group: str | None = None
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SchemeRecord:
    """A candidate subtask scheme of a task (steps as JSON-ready data)."""

    scheme_id: str
    task_id: str
    steps: Sequence[Any]
    group: str | None = None
    rank: int = 0
    chosen: bool = False
    source: str = ""
    created_at: float = 0.0


@dataclass(frozen=True)
class MissionRecord:
    """The monitor's state of one mission: reachable automaton states per conjunct."""

    mission_id: str
    formula: str
    automaton_state: tuple[tuple[int, ...], ...]
    status: str = "pending"
    distance: float | None = None
    completed_tasks: tuple[str, ...] = ()
    updated_at: float = 0.0

    def state(self) -> tuple[frozenset[int], ...]:
        """The stored state as the LTL engine's `MissionState` (a tuple of frozensets)."""
        return tuple(frozenset(states) for states in self.automaton_state)

    @staticmethod
    def encode_state(state: Sequence[Iterable[int]]) -> tuple[tuple[int, ...], ...]:
        """A `MissionState` as storable sorted tuples (inverse of `state()`)."""
        return tuple(tuple(sorted(states)) for states in state)


@dataclass(frozen=True)
class EventRecord:
    """One logged event (adaptation trigger, violation, failure, ...)."""

    seq: int
    time: float
    kind: str
    source: str
    data: Mapping[str, Any]
