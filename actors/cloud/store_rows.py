"""The repository's SQLite schema (versioned migrations), errors and row <-> value helpers.

Used by `actors.cloud.store.Store`: `MIGRATIONS[n]` upgrades a file from version n-1 to n;
the helpers turn typed values into columns (JSON, checked choices, positions) and rows back
into `protocols.records` records.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from ltlswarm.protocols.records import MissionRecord, ResourceRecord, TaskRecord

SCHEMA_VERSION = 1
MIGRATIONS: Mapping[int, Sequence[str]] = {
    1: (
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
        """CREATE TABLE tasks (task_id TEXT PRIMARY KEY, type TEXT NOT NULL, state TEXT NOT NULL,
            group_id TEXT, feature_id TEXT, x REAL, y REAL, proposition TEXT,
            created_at REAL NOT NULL, updated_at REAL NOT NULL, cause TEXT NOT NULL,
            data TEXT NOT NULL)""",
        "CREATE INDEX tasks_by_state ON tasks (state)",
        """CREATE TABLE resources (resource_id TEXT PRIMARY KEY, type TEXT NOT NULL,
            state TEXT NOT NULL, x REAL, y REAL, found_at REAL NOT NULL, group_id TEXT,
            data TEXT NOT NULL)""",
        """CREATE TABLE schemes (scheme_id TEXT PRIMARY KEY, task_id TEXT NOT NULL,
            group_id TEXT, rank INTEGER NOT NULL, chosen INTEGER NOT NULL, source TEXT NOT NULL,
            created_at REAL NOT NULL, steps TEXT NOT NULL)""",
        "CREATE INDEX schemes_by_task ON schemes (task_id, rank)",
        """CREATE TABLE missions (mission_id TEXT PRIMARY KEY, formula TEXT NOT NULL,
            automaton_state TEXT NOT NULL, status TEXT NOT NULL, distance REAL,
            completed_tasks TEXT NOT NULL, updated_at REAL NOT NULL)""",
        """CREATE TABLE events (seq INTEGER PRIMARY KEY AUTOINCREMENT, time REAL NOT NULL,
            kind TEXT NOT NULL, source TEXT NOT NULL, data TEXT NOT NULL)""",
        "CREATE INDEX events_by_kind ON events (kind, seq)",
    ),
}


class StoreError(RuntimeError):
    """The store cannot do what was asked; the message says which file, table or field."""


class StoreVersionError(StoreError):
    """The file's schema version is newer than this code understands."""


def to_json(value: Any, name: str) -> str:
    try:
        return json.dumps(value, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise StoreError(f"field {name!r} is not JSON-serialisable: {exc}") from None


def checked_choice(value: str, allowed: Sequence[str], name: str) -> str:
    if value not in allowed:
        raise StoreError(f"field {name!r} must be one of {list(allowed)}, got {value!r}")
    return value


def columns_xy(position: Sequence[float] | None, name: str) -> tuple[float | None, float | None]:
    if position is None:
        return None, None
    try:
        x, y = float(position[0]), float(position[1])
    except (TypeError, ValueError, IndexError):
        raise StoreError(f"field {name!r} must be (x, y), got {position!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise StoreError(f"field {name!r} must be finite, got {position!r}")
    return x, y


def position_of(x: float | None, y: float | None) -> tuple[float, float] | None:
    return None if x is None or y is None else (x, y)



def task_row(r: tuple) -> TaskRecord:
    """A tasks row as a record."""
    return TaskRecord(r[0], r[1], r[2], r[3], r[4], position_of(r[5], r[6]), r[7], r[8], r[9],
                      r[10], json.loads(r[11]))


def resource_row(r: tuple) -> ResourceRecord:
    """A resources row as a record."""
    return ResourceRecord(r[0], r[1], r[2], position_of(r[3], r[4]), r[5], r[6], json.loads(r[7]))


def mission_row(r: tuple) -> MissionRecord:
    """A missions row as a record (an infinite distance survives the round trip)."""
    distance = r[4]
    if distance is not None and distance >= 1e308:
        distance = math.inf
    return MissionRecord(
        r[0],
        r[1],
        tuple(tuple(s) for s in json.loads(r[2])),
        r[3],
        distance,
        tuple(json.loads(r[5])),
        r[6],
    )
