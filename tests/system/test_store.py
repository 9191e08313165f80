"""The cloud's SQLite repository: typed round trips, resume after a kill, concurrent readers."""

from __future__ import annotations

import math
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ltlswarm.actors.cloud.store import (
    SCHEMA_VERSION,
    MissionRecord,
    ResourceRecord,
    SchemeRecord,
    Store,
    StoreError,
    StoreVersionError,
    TaskRecord,
)

ROOT = Path(__file__).resolve().parents[2]


def test_records_round_trip(tmp_path) -> None:
    """Tasks, resources, schemes, missions, events and meta come back as they went in."""
    with Store(tmp_path / "cloud.db") as store:
        task = TaskRecord(
            "t1",
            "alkane_gas_flame",
            "allocated",
            "g1",
            "f003",
            (10.5, 20.0),
            "af",
            1.0,
            2.0,
            "",
            {"priority": 2},
        )
        store.upsert_task(task)
        resource = ResourceRecord("r1", "water", "available", (3.0, 4.0), 5.0, "g2", {"n": 1})
        store.upsert_resource(resource)
        scheme = SchemeRecord(
            "s1", "t1", [{"skill": "inspection", "deps": []}], "g1", 0, False, "offline", 6.0
        )
        store.put_scheme(scheme)
        mission = MissionRecord(
            "m1", "F af & G(!tp U af)", ((0, 2), (1,)), "pending", 3.0, ("t1",), 7.0
        )
        store.save_mission(mission)
        seq = store.append_event(8.0, "new_task_instance", "edge/g1", {"task": "t1"})
        store.put_meta("clock", {"wall_start": 1.0, "speedup": 20.0})
        assert store.task("t1") == task
        assert store.resource("r1") == resource
        assert store.schemes("t1") == [scheme]
        assert store.mission("m1") == mission
        [event] = store.events()
        assert (event.seq, event.kind, event.data) == (seq, "new_task_instance", {"task": "t1"})
        assert store.meta("clock")["speedup"] == 20.0
        assert store.meta("missing", 42) == 42
        assert store.task("nope") is None and store.mission("nope") is None


def test_queries_filter_and_order(tmp_path) -> None:
    """tasks() filters by state and group; events() pages by sequence and kind."""
    with Store(tmp_path / "cloud.db") as store:
        for i, (state, group) in enumerate(
            [("found", "g1"), ("completed", "g1"), ("completed", "g2")]
        ):
            store.upsert_task(TaskRecord(f"t{i}", "damaged_tank", state, group, created_at=i))
        assert [t.task_id for t in store.tasks(state="completed")] == ["t1", "t2"]
        assert [t.task_id for t in store.tasks(group="g1")] == ["t0", "t1"]
        updated = store.set_task_state("t0", "failed", 9.0, cause="robot died")
        assert (updated.state, updated.cause, updated.updated_at) == ("failed", "robot died", 9.0)
        for i in range(10):
            store.append_event(float(i), "tick" if i % 2 else "tock", "world")
        assert [e.seq for e in store.events(since=7)] == [8, 9, 10]
        assert len(store.events(kind="tick")) == 5
        assert len(store.events(limit=3)) == 3


def test_choose_scheme_keeps_exactly_one_chosen(tmp_path) -> None:
    """Choosing a scheme un-chooses the others of the same task."""
    with Store(tmp_path / "cloud.db") as store:
        for rank in range(3):
            store.put_scheme(SchemeRecord(f"s{rank}", "t1", [], rank=rank))
        store.choose_scheme("t1", "s1")
        store.choose_scheme("t1", "s2")
        assert [s.scheme_id for s in store.schemes("t1") if s.chosen] == ["s2"]
        assert store.chosen_scheme("t1").scheme_id == "s2"
        with pytest.raises(StoreError, match="no scheme"):
            store.choose_scheme("t1", "s9")


def test_infinite_distance_survives(tmp_path) -> None:
    """A violated mission's infinite distance is stored and read back as inf."""
    with Store(tmp_path / "cloud.db") as store:
        store.save_mission(MissionRecord("m", "G !a", ((),), "violated", math.inf))
        assert store.mission("m").distance == math.inf


def test_transaction_is_all_or_nothing(tmp_path) -> None:
    """An exception inside transaction() leaves no partial write."""
    with Store(tmp_path / "cloud.db") as store:
        with pytest.raises(RuntimeError), store.transaction():
            store.upsert_task(TaskRecord("t1", "damaged_tank"))
            store.append_event(0.0, "x", "y")
            raise RuntimeError("boom")
        assert store.counts()["tasks"] == 0 and store.counts()["events"] == 0


def test_a_locked_database_is_a_store_error_and_the_store_works_after(tmp_path) -> None:
    """Another writer holding the database past the timeout gives a StoreError (which the
    cloud logs and carries on from), never a raw sqlite3 error; once it lets go, the same
    write goes through."""
    path = tmp_path / "cloud.db"
    with Store(path, timeout_s=0.05) as store:
        other = sqlite3.connect(path, isolation_level=None)
        try:
            other.execute("BEGIN IMMEDIATE")
            with pytest.raises(StoreError, match=r"cannot begin a write.*locked"):
                store.upsert_task(TaskRecord("t1", "damaged_tank"))
            other.execute("ROLLBACK")
        finally:
            other.close()
        store.upsert_task(TaskRecord("t1", "damaged_tank"))
        assert store.counts()["tasks"] == 1


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda s: s.upsert_task(TaskRecord("t", "x", state="sleeping")), "state"),
        (lambda s: s.upsert_task(TaskRecord("t", "x", data={"f": object()})), "data"),
        (lambda s: s.upsert_task(TaskRecord("t", "x", position=(math.nan, 1.0))), "position"),
        (lambda s: s.upsert_resource(ResourceRecord("r", "water", state="gone")), "state"),
        (lambda s: s.save_mission(MissionRecord("m", "a", (), status="maybe")), "status"),
        (lambda s: s.set_task_state("ghost", "completed", 1.0), "unknown task"),
        (lambda s: s.append_event(0.0, "k", "s", {"nan": math.nan}), "data"),
    ],
)
def test_bad_values_are_refused_with_the_field_named(tmp_path, call, message: str) -> None:
    """Invalid states, non-JSON data and non-finite positions raise StoreError."""
    with Store(tmp_path / "cloud.db") as store, pytest.raises(StoreError, match=message):
        call(store)


def test_newer_schema_is_refused_and_garbage_is_named(tmp_path) -> None:
    """A file from a newer version is not touched; a non-database file gives a clear error."""
    newer = tmp_path / "newer.db"
    db = sqlite3.connect(newer)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 5}")
    db.close()
    with pytest.raises(StoreVersionError, match="newer"):
        Store(newer)
    garbage = tmp_path / "garbage.db"
    garbage.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a usable store"):
        Store(garbage)


def test_readonly_store_reads_but_refuses_writes(tmp_path) -> None:
    """A read-only handle sees committed data and refuses to write."""
    path = tmp_path / "cloud.db"
    with Store(path) as writer:
        writer.upsert_task(TaskRecord("t1", "damaged_tank"))
        with Store(path, readonly=True) as reader:
            assert reader.task("t1") is not None
            with pytest.raises(StoreError, match="read-only"):
                reader.upsert_task(TaskRecord("t2", "damaged_tank"))
    with Store(path) as again:
        assert again.schema_version() == SCHEMA_VERSION


def test_wal_lets_readers_read_during_a_write_transaction(tmp_path) -> None:
    """While the writer holds an open transaction, a reader sees the last committed state."""
    path = tmp_path / "cloud.db"
    with Store(path) as writer, Store(path, readonly=True) as reader:
        writer.upsert_task(TaskRecord("t1", "damaged_tank"))
        with writer.transaction():
            writer.upsert_task(TaskRecord("t2", "damaged_tank"))
            assert [t.task_id for t in reader.tasks()] == ["t1"]
        assert [t.task_id for t in reader.tasks()] == ["t1", "t2"]
        journal = sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0]
        assert journal == "wal"


_KILLED_WRITER = """
import os, signal, sys
sys.path.insert(0, {root!r})
from ltlswarm.actors.cloud.store import Store, TaskRecord, MissionRecord
store = Store({path!r})
for i in range(50):
    store.upsert_task(TaskRecord(f"t{{i}}", "damaged_tank", "found", created_at=float(i)))
    store.append_event(float(i), "new_task_instance", "cloud", {{"task": f"t{{i}}"}})
store.save_mission(MissionRecord("m1", "F tank", ((1,),), "pending", 1.0, ("t3",), 50.0))
store.put_meta("mission_time", 50.0)
with store.transaction():
    store.upsert_task(TaskRecord("half", "damaged_tank"))
    print("ready", flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
"""


def test_kill_and_reopen_resumes(tmp_path) -> None:
    """A cloud killed with SIGKILL leaves every committed write and no half-done transaction."""
    path = tmp_path / "cloud.db"
    script = _KILLED_WRITER.format(root=str(ROOT), path=str(path))
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == -9 and "ready" in proc.stdout, proc.stderr
    with Store(path) as store:
        assert len(store.tasks()) == 50
        assert store.task("half") is None
        assert len(store.events(kind="new_task_instance")) == 50
        assert store.mission("m1").completed_tasks == ("t3",)
        assert store.meta("mission_time") == 50.0
        store.append_event(51.0, "resumed", "cloud")
        assert store.events()[-1].seq == 51


_READER = """
import sys, time
sys.path.insert(0, {root!r})
from ltlswarm.actors.cloud.store import Store
store = Store({path!r}, readonly=True)
last = -1
reads = 0
deadline = time.monotonic() + 20
while time.monotonic() < deadline:
    n = store.counts()["events"]
    assert n >= last, (n, last)
    last = n
    reads += 1
    if n >= {total}:
        break
print(reads, last)
"""


def test_concurrent_reader_process_never_sees_a_locked_or_shrinking_store(tmp_path) -> None:
    """Another process reading in a loop while this one writes gets no error and monotone counts."""
    path = tmp_path / "cloud.db"
    total = 300
    with Store(path) as writer:
        reader = subprocess.Popen(
            [sys.executable, "-c", _READER.format(root=str(ROOT), path=str(path), total=total)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(total):
            writer.append_event(float(i), "tick", "test")
        out, err = reader.communicate(timeout=60)
    assert reader.returncode == 0, err
    reads, last = map(int, out.split())
    assert last == total and reads >= 1


def test_mission_monitor_resumes_from_the_store(tmp_path) -> None:
    """A real LTL mission advanced halfway, stored, reopened and continued ends in the same
    state as the uninterrupted run."""
    from ltlswarm.planners.ltl import MissionAutomata

    formula = "F af & G(tp -> F af) & (!poi U af) & F tank"
    mission = MissionAutomata.from_formula(formula)
    letters = ["tp", "af", "tank", "poi"]
    straight = mission.initial()
    for letter in letters:
        straight = mission.advance(straight, letter)
    path = tmp_path / "cloud.db"
    with Store(path) as store:
        state = mission.initial()
        for letter in letters[:2]:
            state = mission.advance(state, letter)
        store.save_mission(
            MissionRecord(
                "m1",
                formula,
                MissionRecord.encode_state(state),
                "pending",
                mission.distance(state),
                ("tp", "af"),
            )
        )
    with Store(path) as store:
        record = store.mission("m1")
        resumed = MissionAutomata.from_formula(record.formula)
        state = record.state()
        for letter in letters[len(record.completed_tasks) :]:
            state = resumed.advance(state, letter)
    assert state == straight
    assert resumed.is_satisfied(state) == mission.is_satisfied(straight)


async def test_store_is_safe_from_asyncio_to_thread_callers(tmp_path) -> None:
    """Concurrent asyncio.to_thread writers and readers on one Store lose nothing."""
    import asyncio

    with Store(tmp_path / "cloud.db") as store:

        async def writer(n: int) -> None:
            for i in range(50):
                await asyncio.to_thread(store.append_event, float(i), "tick", f"w{n}")

        async def reader() -> None:
            for _ in range(50):
                await asyncio.to_thread(store.counts)

        await asyncio.gather(*(writer(n) for n in range(4)), reader())
        events = store.events()
        assert len(events) == 200
        assert [e.seq for e in events] == list(range(1, 201))
