"""`ltlswarm demo` end to end on a small plant with the real cloud, operator and recorder;
bad input it must survive (nonsense LLM, absent operator); the fault schedule parser.

The mission outcomes are checked on the lockstep loop (in-memory bus, virtual time), where
they do not depend on the machine's load; one run over real Zenoh on the wall clock checks
the demo's own path (session, progress, report) without counting on its timing."""

from __future__ import annotations

import asyncio
import json

import pytest

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.faults import fault_schedule
from ltlswarm.tools import demo_cmd

from helpers.edge_rig import edge_rig
from helpers.mission_helpers import SWARM_TWO, feature, small_scenario

FEATURES = (
    feature("f001", "alkane_gas_flame", 150, 150)
    + feature("f002", "water", 170, 150)
    + feature("f003", "trapped_person", 320, 300, appear=20.0)
    + feature("f004", "damaged_tank", 120, 60, appear=40.0)
)
FAULTS = """
[faults]
malformed_observation_at_s = 10.0
kill_busy_robot_at_s = 50.0
kill_busy_robot_types = ["uav", "ugv", "tugv"]
kill_robot = [{ id = "g2_uav2", at_s = 60.0 }]
"""


@pytest.mark.virtual_time
@pytest.mark.parametrize("operator", ["scripted", "absent"])
async def test_demo_runs_a_small_mission_and_writes_the_report(tmp_path, operator) -> None:
    """Every task done, no violation, report files written; faults applied and reported
    (lockstep: the same outcome however loaded the machine is)."""
    scenario = small_scenario(tmp_path, FEATURES, swarm=SWARM_TWO, duration=330.0, extra=FAULTS)
    setup = MissionSetup.load(scenario, operator_policy=operator)
    out = tmp_path / "out"
    out.mkdir()
    status = await demo_cmd.main(setup, out, quiet=True, lockstep=True)
    assert status == 0
    summary = json.loads((out / "run_summary.json").read_text())
    assert summary["found"] == 3 and summary["completed"] == 3, summary
    assert summary["violations"] == 0
    assert summary["events"].get("robot_failure", 0) >= 1
    report = json.loads((out / "report.json").read_text())
    assert report["tasks"]["success_rate"] == 1.0
    assert report["messages"]["rejected"], "the malformed observations were counted"
    for name in ("report.html", "tasks_gantt.png", "subtasks_gantt.png", "trajectories.png"):
        assert (out / name).stat().st_size > 0
    if operator == "absent":
        assert all(i["by"] == "default" for i in report["operator"]["list"])


@pytest.mark.virtual_time
async def test_the_demo_takes_the_missions_of_the_domain_it_is_given(tmp_path) -> None:
    """A copy of the plant's domain folder with missions of its own: the demo runs with it
    (`--domain`), and what the report judges are those missions, not the plant's."""
    import shutil

    from ltlswarm.planners.subtasks.domain import DEFAULT_DOMAIN_DIR

    domain = tmp_path / "my_domain"
    shutil.copytree(DEFAULT_DOMAIN_DIR, domain)
    (domain / "missions.toml").write_text(
        '[[missions]]\nname = "tank_after_flames"\n'
        'formula = "G(found_af -> (!start_tank W (start_af | ended_af)))"\n')
    scenario = small_scenario(tmp_path, FEATURES, swarm=SWARM_TWO, duration=200.0)
    setup = MissionSetup.load(scenario, domain_path=domain)
    assert [m.name for m in setup.domain.missions] == ["tank_after_flames"]
    out = tmp_path / "out"
    out.mkdir()
    assert await demo_cmd.main(setup, out, quiet=True, lockstep=True) == 0
    report = json.loads((out / "report.json").read_text())
    assert [m["name"] for m in report["ltl"]["missions"]] == ["tank_after_flames"]


def test_a_domain_with_a_bad_mission_stops_the_demo_with_the_reason(tmp_path, capsys) -> None:
    import shutil

    from ltlswarm.planners.subtasks.domain import DEFAULT_DOMAIN_DIR

    domain = tmp_path / "bad_domain"
    shutil.copytree(DEFAULT_DOMAIN_DIR, domain)
    (domain / "missions.toml").write_text(
        '[[missions]]\nname = "oops"\nformula = "G(found_tp -> F(done_tp"\n')
    from ltlswarm.tools.cli import main

    assert main(["demo", "--domain", str(domain), "--quiet", "--report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "missions[0] (oops)" in err and "column" in err


@pytest.mark.slow
@pytest.mark.zenoh
async def test_demo_over_zenoh_on_the_wall_clock_writes_its_report(tmp_path) -> None:
    """The demo's own path: a loopback Zenoh session, the wall clock, faults, the report
    (its counts depend on the machine's load and are not checked here)."""
    scenario = small_scenario(tmp_path, FEATURES, swarm=SWARM_TWO, duration=120.0, extra=FAULTS)
    setup = MissionSetup.load(scenario, speedup=25.0)
    out = tmp_path / "out"
    out.mkdir()
    assert await demo_cmd.main(setup, out, quiet=True) == 0
    summary = json.loads((out / "run_summary.json").read_text())
    report = json.loads((out / "report.json").read_text())
    assert summary["found"] == report["tasks"]["found"] >= 1
    assert summary["violations"] == report["ltl"]["violations"]
    assert report["messages"]["rejected"], "the malformed observations were counted"


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.zenoh
async def test_missions_are_submitted_listed_and_withdrawn_on_a_running_demo(tmp_path) -> None:
    """`ltlswarm mission` against the demo's loopback port: a new rule is accepted and
    listed, a bad one refused with the reason, the new one withdrawn; the report lists it."""
    import io

    from ltlswarm.actors.runtime.bus_types import client_of
    from ltlswarm.protocols.keys import KeySpace
    from ltlswarm.tools import mission_cmd

    scenario = small_scenario(tmp_path, FEATURES, swarm=SWARM_TWO, duration=150.0)
    setup = MissionSetup.load(scenario, speedup=15.0)
    out = tmp_path / "out"
    out.mkdir()
    port = _free_port()
    settings = client_of(f"tcp/127.0.0.1:{port}")
    keys = KeySpace(setup.roster.keys.prefix.split("/")[-1])
    printed = io.StringIO()

    async def operator() -> list[int]:
        await asyncio.sleep(2.0)
        rule = "G(found_hvf -> (!start_tank W (start_hvf | ended_hvf)))"
        codes = [await mission_cmd.exchange(settings, keys, mission_cmd.missions_to_submit(
            rule, "hvf_first", ""), 10.0, printed)]
        codes.append(await mission_cmd.exchange(settings, keys, mission_cmd.missions_to_submit(
            "G(found_dragon -> F done_dragon)", "dragons", ""), 10.0, printed))
        codes.append(await mission_cmd.listing(settings, keys, setup.roster.cloud_id, 5.0,
                                               printed))
        codes.append(await mission_cmd.exchange(settings, keys, [mission_cmd.MissionSpec(
            mission_id="hvf_first", formula="true", withdraw=True)], 10.0, printed))
        return codes

    status, codes = await asyncio.gather(
        demo_cmd.main(setup, out, quiet=True, listen_port=port), operator())
    assert status == 0 and codes == [0, 1, 0, 0], printed.getvalue()
    lines = printed.getvalue().splitlines()
    assert lines[0].startswith("hvf_first: accepted")
    assert lines[1].startswith("dragons: rejected:") and "unknown task type 'dragon'" in lines[1]
    assert any(line.startswith("hvf_first: pending") for line in lines)
    assert lines[-1] == "hvf_first: withdrawn by operator"
    report = json.loads((out / "report.json").read_text())
    (listed,) = [m for m in report["ltl"]["missions"] if m["name"] == "hvf_first"]
    assert listed["withdrawn_at_seq"] is not None


async def test_an_llm_answering_nonsense_falls_back_to_the_offline_reasoner(tmp_path) -> None:
    """The LLM endpoint returns garbage: schemes come from the offline plan reader and the
    task still gets done (a real HTTP server: the ordinary loop)."""
    from ltlswarm.drivers.llm.fake_server import FakeLlmServer, FakeReply, scripted

    nonsense = scripted([FakeReply(content="the fire is sad {{{ not json")] * 50)
    async with FakeLlmServer(nonsense) as server:
        scenario = small_scenario(tmp_path, FEATURES)
        async with edge_rig(scenario, llm_endpoint=server.url + "/v1", llm_model="fake") as rig:
            rig.see("g1_uav1", "f001", "alkane_gas_flame", 150, 150)
            await rig.until(lambda: rig.cloud.states().get("f001") == "completed", within=20.0)
        assert server.requests, "the LLM was asked"


def test_fault_schedule_checks_its_table() -> None:
    """Faults come out sorted by time; unknown keys and bad times are named."""
    schedule = fault_schedule(
        {
            "malformed_observation_at_s": 30,
            "kill_busy_robot_at_s": 5,
            "kill_robot": [{"id": "g1_uav1", "at_s": 10}],
        },
        run=None,
    )
    assert [(at, name) for at, name, _ in schedule] == [
        (5.0, "kill_busy_robot"),
        (10.0, "kill_robot g1_uav1"),
        (30.0, "malformed_observation"),
    ]
    with pytest.raises(ValueError, match="unknown fields"):
        fault_schedule({"meteor_at_s": 3}, run=None)
    with pytest.raises(ValueError, match="kill_busy_robot_at_s"):
        fault_schedule({"kill_busy_robot_at_s": -1}, run=None)


def test_demo_refuses_bad_arguments(tmp_path, capsys) -> None:
    """A missing scenario file and a non-positive speed-up exit 2 with a message."""
    import argparse

    parser = argparse.ArgumentParser()
    demo_cmd.add_arguments(parser)
    args = parser.parse_args(["--scenario", str(tmp_path / "nope.toml"), "--quiet"])
    assert demo_cmd.run(args) == 2
    args = parser.parse_args(["--speedup", "0"])
    assert demo_cmd.run(args) == 2
    assert "speedup" in capsys.readouterr().err


def test_setup_builds_the_papers_swarm() -> None:
    """The hard scenario: 5 edges, 40 robots, aircraft patrol loops inside the plant."""
    setup = MissionSetup.load("configs/scenarios/plant_hard.toml")
    assert len(setup.roster.edges) == 5 and len(setup.roster.robots) == 40
    for spec in setup.roster.robots:
        route = setup.patrol_route(spec)
        if spec.robot_type in ("uheli", "uav"):
            assert len(route) == 4 and all(0 <= x <= 1000 and 0 <= y <= 1000 for x, y in route)
        else:
            assert route == ()
    asyncio.get_event_loop_policy()  # nothing started


def test_the_printed_summary_counts_what_the_report_counts(tmp_path) -> None:
    """Completions seen after the mission's end (while the report is written) do not
    inflate the summary: its counts are the report's; the late count is kept aside."""
    import json as _json

    from ltlswarm.actors.recorder.observer import as_reported

    report = tmp_path / "report.json"
    report.write_text(
        _json.dumps(
            {
                "tasks": {"found": 37, "completed": 27, "failed": 10, "success_rate": 27 / 37},
                "ltl": {"violations": 0},
                "events": {"by_kind": {"robot_failure": 1}},
            }
        )
    )
    observed = {
        "found": 37,
        "completed": 34,
        "failed": 3,
        "success_rate": 34 / 37,
        "violations": 0,
        "events": {},
    }
    summary = as_reported(dict(observed), report)
    assert (summary["completed"], summary["failed"]) == (27, 10)
    assert summary["counted_after_end"] == {"found": 37, "completed": 34}
    assert summary["events"] == {"robot_failure": 1}
    assert as_reported(dict(observed), tmp_path / "missing.json") == observed
