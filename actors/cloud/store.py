"""The cloud's global repository: tasks, resources, schemes, mission state and events in SQLite.

A restarted cloud reopens the same file and resumes where it stopped: every write is one
committed transaction (or part of an explicit `transaction()`), so a killed process leaves
the last committed state behind and nothing half-written. Rules this module keeps:

- WAL journal mode: any number of readers (`Store(path, readonly=True)`, other processes)
  read while one writer writes; `busy_timeout` waits instead of failing on a lock.
- The schema is versioned with `PRAGMA user_version`; `MIGRATIONS[n]` upgrades n-1 -> n.
  A file written by a newer version is refused (`StoreVersionError`), never altered.
- Typed records in, typed records out; structured values are JSON columns. Bad values
  (unknown task state, non-JSON data) raise `StoreError` naming the field.
- No asyncio here: an actor calls it through `asyncio.to_thread` (one connection, guarded
  by a lock, usable from any one thread at a time).
"""

from __future__ import annotations

import json
import math
import sqlite3
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from dataclasses import replace
from pathlib import Path
from typing import Any

from ltlswarm.actors.cloud.store_rows import (
    MIGRATIONS,
    SCHEMA_VERSION,
    StoreError,
    StoreVersionError,
    checked_choice,
    columns_xy,
    mission_row,
    resource_row,
    task_row,
    to_json,
)
from ltlswarm.protocols.records import (
    MISSION_STATUSES,
    RESOURCE_STATES,
    TASK_STATES,
    EventRecord,
    MissionRecord,
    ResourceRecord,
    SchemeRecord,
    TaskRecord,
)


class Store:
    """One connection to the repository file (see module docstring)."""

    def __init__(self, path: str | Path, *, readonly: bool = False, timeout_s: float = 10.0):
        self.path = Path(path)
        self.readonly = readonly
        self._lock = threading.RLock()
        try:
            if readonly:
                uri = f"file:{self.path.resolve()}?mode=ro"
                self._db = sqlite3.connect(
                    uri, uri=True, timeout=timeout_s, check_same_thread=False, isolation_level=None
                )
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._db = sqlite3.connect(
                    self.path, timeout=timeout_s, check_same_thread=False, isolation_level=None
                )
            self._db.execute(f"PRAGMA busy_timeout = {int(timeout_s * 1000)}")
            if not readonly:
                self._db.execute("PRAGMA journal_mode = WAL")
                self._db.execute("PRAGMA synchronous = NORMAL")
            self._migrate()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: not a usable store: {exc}") from exc
        self._in_transaction = False

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._lock:
            self._db.close()

    # ------------------------------------------------------------------ schema
    def schema_version(self) -> int:
        """The file's schema version."""
        return int(self._db.execute("PRAGMA user_version").fetchone()[0])

    def _migrate(self) -> None:
        version = self.schema_version()
        if version > SCHEMA_VERSION:
            raise StoreVersionError(
                f"{self.path}: schema version {version} is newer than "
                f"{SCHEMA_VERSION}; upgrade ltlswarm to read it"
            )
        if version == SCHEMA_VERSION:
            return
        if self.readonly:
            raise StoreError(
                f"{self.path}: schema version {version}, needs migration; open it writable once"
            )
        self._db.execute("BEGIN IMMEDIATE")
        try:
            current = self.schema_version()  # another writer may have migrated meanwhile
            for target in range(current + 1, SCHEMA_VERSION + 1):
                for statement in MIGRATIONS[target]:
                    self._db.execute(statement)
                self._db.execute(f"PRAGMA user_version = {target}")
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            raise

    # ------------------------------------------------------------------ writes
    @contextmanager
    def transaction(self) -> Iterator[Store]:
        """Group writes into one atomic commit (all or nothing, even if the process dies)."""
        with self._lock:
            if self._in_transaction:
                yield self
                return
            self._require_writable()
            try:
                self._db.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as exc:  # locked past the timeout, disk I/O, ...
                raise StoreError(f"{self.path}: cannot begin a write: {exc}") from exc
            self._in_transaction = True
            try:
                yield self
            except BaseException:
                with suppress(sqlite3.Error):  # the error to report is the one raised
                    self._db.execute("ROLLBACK")
                raise
            else:
                try:
                    self._db.execute("COMMIT")
                except sqlite3.Error as exc:  # disk full, ...: nothing of it was kept
                    with suppress(sqlite3.Error):
                        self._db.execute("ROLLBACK")
                    raise StoreError(f"{self.path}: commit failed: {exc}") from exc
            finally:
                self._in_transaction = False

    def _write(self, sql: str, params: Sequence[Any]) -> sqlite3.Cursor:
        with self.transaction():
            try:
                return self._db.execute(sql, params)
            except sqlite3.Error as exc:
                raise StoreError(f"{self.path}: write failed: {exc}") from exc

    def _require_writable(self) -> None:
        if self.readonly:
            raise StoreError(f"{self.path}: opened read-only")

    def upsert_task(self, task: TaskRecord) -> None:
        """Insert or replace a task."""
        checked_choice(task.state, TASK_STATES, "state")
        x, y = columns_xy(task.position, "position")
        self._write(
            "INSERT OR REPLACE INTO tasks VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                task.task_id,
                task.type,
                task.state,
                task.group,
                task.feature_id,
                x,
                y,
                task.proposition,
                task.created_at,
                task.updated_at,
                task.cause,
                to_json(dict(task.data), "data"),
            ),
        )

    def set_task_state(
        self, task_id: str, state: str, now: float, *, cause: str = "", group: str | None = None
    ) -> TaskRecord:
        """Move a task to `state` (and group), returning the updated record."""
        with self.transaction():
            task = self.task(task_id)
            if task is None:
                raise StoreError(f"unknown task {task_id!r}")
            updated = replace(
                task,
                state=checked_choice(state, TASK_STATES, "state"),
                updated_at=now,
                cause=cause or task.cause,
                group=group or task.group,
            )
            self.upsert_task(updated)
            return updated

    def upsert_resource(self, resource: ResourceRecord) -> None:
        """Insert or replace a resource."""
        checked_choice(resource.state, RESOURCE_STATES, "state")
        x, y = columns_xy(resource.position, "position")
        self._write(
            "INSERT OR REPLACE INTO resources VALUES (?,?,?,?,?,?,?,?)",
            (
                resource.resource_id,
                resource.type,
                resource.state,
                x,
                y,
                resource.found_at,
                resource.group,
                to_json(dict(resource.data), "data"),
            ),
        )

    def put_scheme(self, scheme: SchemeRecord) -> None:
        """Insert or replace a candidate scheme."""
        self._write(
            "INSERT OR REPLACE INTO schemes VALUES (?,?,?,?,?,?,?,?)",
            (
                scheme.scheme_id,
                scheme.task_id,
                scheme.group,
                scheme.rank,
                int(scheme.chosen),
                scheme.source,
                scheme.created_at,
                to_json(list(scheme.steps), "steps"),
            ),
        )

    def choose_scheme(self, task_id: str, scheme_id: str) -> None:
        """Mark `scheme_id` as the chosen scheme of its task (and no other)."""
        with self.transaction():
            if not any(s.scheme_id == scheme_id for s in self.schemes(task_id)):
                raise StoreError(f"task {task_id!r} has no scheme {scheme_id!r}")
            self._write(
                "UPDATE schemes SET chosen = (scheme_id = ?) WHERE task_id = ?",
                (scheme_id, task_id),
            )

    def save_mission(self, mission: MissionRecord) -> None:
        """Insert or replace a mission's monitor state."""
        checked_choice(mission.status, MISSION_STATUSES, "status")
        distance = mission.distance
        if distance is not None and math.isinf(distance):
            distance = None if distance < 0 else 1e308  # JSON/SQLite-safe infinity
        self._write(
            "INSERT OR REPLACE INTO missions VALUES (?,?,?,?,?,?,?)",
            (
                mission.mission_id,
                mission.formula,
                to_json([sorted(s) for s in mission.automaton_state], "automaton_state"),
                mission.status,
                distance,
                to_json(list(mission.completed_tasks), "completed_tasks"),
                mission.updated_at,
            ),
        )

    def append_event(
        self, time: float, kind: str, source: str, data: Mapping[str, Any] | None = None
    ) -> int:
        """Log an event; returns its sequence number (strictly increasing)."""
        cursor = self._write(
            "INSERT INTO events (time, kind, source, data) VALUES (?,?,?,?)",
            (time, kind, source, to_json(dict(data or {}), "data")),
        )
        return int(cursor.lastrowid or 0)

    def put_meta(self, key: str, value: Any) -> None:
        """Store a JSON value under `key` (clock, allocation checkpoint, ...)."""
        self._write("INSERT OR REPLACE INTO meta VALUES (?,?)", (key, to_json(value, key)))

    # ------------------------------------------------------------------ reads
    def _rows(self, sql: str, params: Sequence[Any] = ()) -> list[tuple]:
        with self._lock:
            try:
                return self._db.execute(sql, params).fetchall()
            except sqlite3.Error as exc:
                raise StoreError(f"{self.path}: read failed: {exc}") from exc

    def task(self, task_id: str) -> TaskRecord | None:
        """One task, or None."""
        rows = self._rows("SELECT * FROM tasks WHERE task_id = ?", (task_id,))
        return task_row(rows[0]) if rows else None

    def tasks(self, state: str | None = None, group: str | None = None) -> list[TaskRecord]:
        """Tasks, optionally of one state and/or group, by creation time."""
        sql, params = "SELECT * FROM tasks WHERE 1=1", list[Any]()
        if state is not None:
            wanted = checked_choice(state, TASK_STATES, "state")
            sql, params = sql + " AND state = ?", [*params, wanted]
        if group is not None:
            sql, params = sql + " AND group_id = ?", [*params, group]
        return [task_row(r) for r in self._rows(sql + " ORDER BY created_at, task_id", params)]

    def resource(self, resource_id: str) -> ResourceRecord | None:
        """One resource, or None."""
        rows = self._rows("SELECT * FROM resources WHERE resource_id = ?", (resource_id,))
        return resource_row(rows[0]) if rows else None

    def resources(self, type: str | None = None) -> list[ResourceRecord]:
        """Resources, optionally of one type, by discovery time."""
        if type is None:
            rows = self._rows("SELECT * FROM resources ORDER BY found_at, resource_id")
        else:
            rows = self._rows(
                "SELECT * FROM resources WHERE type = ? ORDER BY found_at, resource_id", (type,)
            )
        return [resource_row(r) for r in rows]

    def schemes(self, task_id: str) -> list[SchemeRecord]:
        """Candidate schemes of a task, best rank first."""
        rows = self._rows(
            "SELECT * FROM schemes WHERE task_id = ? ORDER BY rank, scheme_id", (task_id,)
        )
        return [
            SchemeRecord(r[0], r[1], json.loads(r[7]), r[2], r[3], bool(r[4]), r[5], r[6])
            for r in rows
        ]

    def chosen_scheme(self, task_id: str) -> SchemeRecord | None:
        """The chosen scheme of a task, or None."""
        return next((s for s in self.schemes(task_id) if s.chosen), None)

    def mission(self, mission_id: str) -> MissionRecord | None:
        """One mission's state, or None."""
        rows = self._rows("SELECT * FROM missions WHERE mission_id = ?", (mission_id,))
        return mission_row(rows[0]) if rows else None

    def missions(self) -> list[MissionRecord]:
        """All missions, by id."""
        return [mission_row(r) for r in self._rows("SELECT * FROM missions ORDER BY mission_id")]

    def events(
        self, since: int = 0, kind: str | None = None, limit: int | None = None
    ) -> list[EventRecord]:
        """Events with sequence number > `since`, oldest first."""
        sql, params = "SELECT * FROM events WHERE seq > ?", list[Any]([since])
        if kind is not None:
            sql, params = sql + " AND kind = ?", [*params, kind]
        sql += " ORDER BY seq"
        if limit is not None:
            sql, params = sql + " LIMIT ?", [*params, int(limit)]
        return [
            EventRecord(r[0], r[1], r[2], r[3], json.loads(r[4])) for r in self._rows(sql, params)
        ]

    def meta(self, key: str, default: Any = None) -> Any:
        """The JSON value under `key`, or `default`."""
        rows = self._rows("SELECT value FROM meta WHERE key = ?", (key,))
        return json.loads(rows[0][0]) if rows else default

    def counts(self) -> dict[str, int]:
        """Rows per table (for status lines and tests)."""
        return {
            table: int(self._rows(f"SELECT COUNT(*) FROM {table}")[0][0])
            for table in ("tasks", "resources", "schemes", "missions", "events")
        }
