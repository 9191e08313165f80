"""The plant's declared missions over a whole hard demo, checked independently.

The demo runs in lockstep (the same events however loaded the machine is). The check
below is written from S1's text and Fig. S2 — rescue operations (tp, poi) precede every
other task, alkane flames (af) precede high-temperature liquid flames (htlf): no task may
start while a task it must follow is known and has neither started nor ended — over the
global trace in report.json, without automata. It must find exactly the violations the
report lists, no more and no fewer.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.tools import demo_cmd

from helpers.s1_check import reported_s1_violations, s1_violations

SCENARIO = Path(demo_cmd.__file__).resolve().parents[1] / "configs" / "scenarios"


@pytest.mark.slow
async def test_the_hard_demo_reports_every_s1_violation_an_independent_check_finds(
    tmp_path,
) -> None:
    setup = MissionSetup.load(SCENARIO / "plant_hard.toml", operator_policy="scripted")
    assert await demo_cmd.main(setup, tmp_path, quiet=True, lockstep=True) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    ltl = report["ltl"]
    assert {m["name"] for m in ltl["missions"]} == {
        "s1_response", "s1_rescue_first", "s1_alkane_first"}
    assert all(m["verdict"] in ("satisfied", "unmet", "violated") for m in ltl["missions"])
    found = {e["task"] for e in ltl["trace"] if e["kind"] == "found"}
    assert len(found) == report["tasks"]["found"] - sum(
        1 for t in report["tasks"]["list"] if t["type"] in ("exploration", "search_area"))
    reported = reported_s1_violations(ltl)
    assert reported == s1_violations(ltl["trace"])
    assert ltl["violations"] == len(ltl["list"]) >= len(reported)
    # how much gets done is `bench mission`'s business (the solvers' wall-time limits make
    # it load-dependent even in lockstep); here: the response rule counts what was done
    assert report["tasks"]["completed"] > 0
    response = next(m for m in ltl["missions"] if m["name"] == "s1_response")
    completed = {e["task"] for e in ltl["trace"] if e["kind"] == "done"}
    assert response["bindings"]["satisfied"] == len(completed & found)


def test_the_independent_check_itself() -> None:
    """The check finds a flame started while a known rescue waits, and nothing else."""
    trace = [
        {"task": "r", "type": "tp", "kind": "found", "time": 1.0, "seq": 0},
        {"task": "h", "type": "af", "kind": "found", "time": 2.0, "seq": 1},
        {"task": "h", "type": "af", "kind": "start", "time": 3.0, "seq": 2},
        {"task": "l", "type": "htlf", "kind": "found", "time": 4.0, "seq": 3},
        {"task": "r", "type": "tp", "kind": "start", "time": 5.0, "seq": 4},
        {"task": "l", "type": "htlf", "kind": "start", "time": 6.0, "seq": 5},
        {"task": "e", "type": "hvf", "kind": "found", "time": 0.5, "seq": 6},
        {"task": "e", "type": "hvf", "kind": "start", "time": 0.8, "seq": 7},
    ]
    assert s1_violations(trace) == {("r", "h")}
