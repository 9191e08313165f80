"""The run report: recorder semantics, report.json contents, PNG and HTML files written."""

from __future__ import annotations

import json
import math
import re

import pytest

from ltlswarm.actors.recorder.report import (
    PICTURES,
    RunRecorder,
    progress_line,
    summarize,
    write_report,
)
from ltlswarm.planners.world import World

from helpers.world_helpers import SCENARIOS, domain

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _small_run() -> RunRecorder:
    """A short scripted run against the real easy world: robots fly, perceive and act."""
    world = World.from_config(SCENARIOS / "plant_easy.toml", domain())
    world.scenario = type(world.scenario)(
        **{**world.scenario.__dict__, "enforce_robot_counts": False}
    )
    rec = RunRecorder()
    rec.set_meta(scenario="plant_easy", difficulty="easy", seed=world.seed, duration_s=660.0)
    rec.robot("g1_uheli1", "uheli", "g1")
    rec.robot("g1_dog1", "dog", "g1")
    rec.robot("g2_uav1", "uav", "g2")
    for t in range(0, 120, 5):
        rec.position("g1_uheli1", float(t), 100.0 + 6 * t, 100.0 + 6 * t)
        rec.position("g2_uav1", float(t), 900.0 - 3 * t, 200.0)
        for d in world.perceive("g1_uheli1", (100 + 6 * t, 100 + 6 * t), "uheli", float(t)):
            if world.features[d.feature_id].kind == "task":
                rec.task_found(d.feature_id, d.type_guess, None, float(t), d.feature_id)
        rec.message_sent("observation", 3)
    found = [s.task_id for s in rec.data().tasks]
    assert found, "the helicopter sweep finds tasks"
    for i, task_id in enumerate(found):
        rec.task_assigned(task_id, "g1" if i % 2 else "g2", 30.0 + i)
        rec.subtask_started(f"{task_id}.1", task_id, "g1_dog1", "inspection", 40.0 + i)
        rec.subtask_finished(f"{task_id}.1", "g1_dog1", 60.0 + i)
        if i == 0:
            rec.task_failed(task_id, 70.0, "robot g1_dog1 failed")
        else:
            rec.task_completed(task_id, 90.0 + i)
    rec.subtask_started("x.1", found[0], "g2_uav1", "liquid_spray", 50.0)
    rec.subtask_finished("x.1", "g2_uav1", 55.0, ok=False, cause="refused: water conducts")
    for kind in ("new_task_type", "new_task_instance", "new_task_instance", "robot_failure"):
        rec.event(kind, 33.0, "edge/g1", task=found[0])
    for duration in (0.2, 0.4):
        rec.module_invocation("subtask_generation", duration)
    rec.module_invocation("task_allocation", 1.5)
    rec.operator_interaction("scheme_confirmation", 44.0, "operator", "accept", 4.0, "g1")
    rec.operator_interaction("exploration_failure", 80.0, "default", "backup_scheme", 20.0, "g2")
    rec.violation("m2", 95.0, found[-1], "tp before af")
    rec.message_rejected("bad schema version")
    rec.automaton("m1", 0.0, 3.0, "pending")
    rec.automaton("m1", 60.0, 1.0, "pending")
    rec.automaton("m1", 100.0, 0.0, "satisfied")
    rec.automaton("m2", 95.0, math.inf, "violated")
    rec.world_snapshot(world.snapshot(120.0))
    return rec


def test_report_files_are_written_and_valid(tmp_path) -> None:
    """report.json parses with the issue's fields; four PNGs; one self-contained HTML page."""
    rec = _small_run()
    paths = write_report(rec.data(), tmp_path / "out")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    found = report["tasks"]["found"]
    assert report["tasks"]["completed"] == found - 1 and report["tasks"]["failed"] == 1
    assert report["tasks"]["success_rate"] == pytest.approx((found - 1) / found, abs=1e-4)
    assert report["tasks"]["failed_causes"] == {"robot g1_dog1 failed": 1}
    assert report["subtasks"]["total"] == found + 1 and report["subtasks"]["failed"] == 1
    assert report["events"]["by_kind"] == {
        "new_task_type": 1,
        "new_task_instance": 2,
        "robot_failure": 1,
    }
    sub = report["modules"]["subtask_generation"]
    assert sub["invocations"] == 2 and sub["mean_s"] == pytest.approx(0.3)
    assert report["operator"]["by"] == {"operator": 1, "default": 1}
    assert report["ltl"]["planning_violations"]["count"] == 1
    assert report["ltl"]["violations"] == 0 and report["ltl"]["missions"] == []
    assert report["messages"] == {
        "sent": 72,
        "sent_by_kind": {"observation": 72},
        "rejected": 1,
        "rejected_by_reason": {"bad schema version": 1},
    }
    assert report["automata"]["m2"][0][1] is None  # infinite distance -> null, valid JSON
    for name in PICTURES:
        data = (tmp_path / "out" / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 5000, name
    page = paths["html"].read_text()
    assert page.count("data:image/png;base64,") == 4
    assert not re.search(r"(src|href)=['\"]https?:", page), "the page needs nothing external"
    assert "success rate" in page and "plant_easy" in page


def test_empty_run_still_writes_a_report(tmp_path) -> None:
    """A run that found nothing writes valid files with a null success rate."""
    paths = write_report(RunRecorder().data(), tmp_path)
    report = json.loads(paths["json"].read_text())
    assert report["tasks"]["found"] == 0 and report["tasks"]["success_rate"] is None
    assert all((tmp_path / name).read_bytes().startswith(PNG_MAGIC) for name in PICTURES)


def test_recorder_keeps_first_discovery_and_final_outcome() -> None:
    """A re-detected task keeps its first time; a completed task is not failed later."""
    rec = RunRecorder()
    rec.task_found("t1", "water", None, 5.0)
    rec.task_found("t1", "water", "g3", 9.0)
    rec.task_completed("t1", 20.0)
    rec.task_failed("t1", 25.0, "late failure report")
    [span] = rec.data().tasks
    assert (span.found_at, span.group, span.status, span.cause) == (5.0, "g3", "completed", "")
    assert span.started_at == 20.0


def test_positions_are_thinned() -> None:
    """Positions closer than the minimum step within the interval are dropped."""
    rec = RunRecorder(min_step_m=2.0, min_interval_s=5.0)
    for t in range(10):
        rec.position("r", t * 0.5, 100.0 + t * 0.1, 0.0)
    rec.position("r", 6.0, 100.5, 0.0)
    rec.position("r", 6.5, 120.0, 0.0)
    assert [p[0] for p in rec.data().trajectories["r"]] == [0.0, 6.0, 6.5]


def test_data_is_a_frozen_copy() -> None:
    """Changing the recorder after data() does not change the copy."""
    rec = RunRecorder()
    rec.task_found("t1", "water", None, 1.0)
    snapshot = rec.data()
    rec.task_completed("t1", 2.0)
    assert snapshot.tasks[0].status == "found"
    assert summarize(snapshot)["tasks"]["completed"] == 0


def test_progress_line() -> None:
    """The progress line shows the share of the mission and the task count."""
    line = progress_line(330.0, 660.0, found=10, completed=4, width=10)
    assert line.startswith("[#####.....]") and "330/660 s" in line and "4/10" in line
    assert progress_line(-5, 660, 0, 0, width=4).startswith("[....]")
    assert progress_line(900, 660, 0, 0, width=4).startswith("[####]")


def test_cancelled_subtasks_are_counted_apart_from_failures(tmp_path) -> None:
    """A subtask its edge took back is cancelled, not failed, in report.json."""
    rec = RunRecorder()
    rec.subtask_started("t.s1", "t", "r1", "monitoring", 1.0)
    rec.subtask_finished("t.s1", "r1", 2.0, ok=False, cause="task t withdrawn", cancelled=True)
    rec.subtask_started("t.s2", "t", "r2", "rescue", 1.0)
    rec.subtask_finished("t.s2", "r2", 3.0, ok=False, cause="robot lost")
    write_report(rec.data(), tmp_path / "out")
    subtasks = json.loads((tmp_path / "out" / "report.json").read_text())["subtasks"]
    assert (subtasks["total"], subtasks["failed"], subtasks["cancelled"]) == (2, 1, 1)
