"""`ltlswarm subtasks` and `ltlswarm bench llm` end to end (keyword retriever, fake server)."""

from __future__ import annotations

import json

import pytest

from ltlswarm.tools.cli import main

from helpers.reference_data import REFERENCE, needs_reference


def test_subtasks_text_output(capsys):
    """The command prints schemes, layers and says no LLM was used."""
    rc = main(["subtasks", "high-voltage electrical flame", "--group", "alpha",
               "--retriever", "keyword", "--seen", "switch@1,2"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "no LLM used" in out and "scheme_1" in out and "operation resource=switch" in out
    assert "explore_foam" in out


def test_subtasks_json_output(capsys):
    """--json prints one JSON document with schemes and events."""
    rc = main(["subtasks", "gas flame at a pipe", "--group", "uav:2,dog:2", "--retriever",
               "keyword", "--task-type", "alkane_gas_flame", "--candidates", "water=5,5",
               "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["used_llm"] is False and len(data["schemes"]) == 2
    explore = [s for sc in data["schemes"] for s in sc["steps"] if s["kind"] == "exploration"]
    assert {"resource": "water", "loc": [[5.0, 5.0]]} in [
        {"resource": s["resource"], "loc": s["candidate_locations"]} for s in explore]


def test_subtasks_bad_arguments(capsys):
    """Unknown groups and resources are refused with a message and exit code 2."""
    assert main(["subtasks", "fire", "--group", "robocop:2", "--retriever", "keyword"]) == 2
    assert "not a robot type" in capsys.readouterr().err
    assert main(["subtasks", "fire", "--seen", "lava", "--retriever", "keyword"]) == 2
    assert "unknown resource" in capsys.readouterr().err
    assert main(["subtasks"]) == 2


@pytest.mark.parametrize(("extra", "message"), [
    (["--candidates", "lava=1,2"], "--candidates 'lava=1,2': unknown resource"),
    (["--candidates", "water=1"], "expected x,y"),
    (["--top-k", "0"], "top_k must be at least 1"),
    (["--max-repairs", "-1"], "max_repairs must be at least 0"),
    (["--endpoint", "http://127.0.0.1:9", "--llm-model", "m", "--timeout", "0"],
     "timeout must be positive"),
])
def test_subtasks_out_of_range_options(extra, message, capsys):
    """Unknown candidate resources and out-of-range numbers exit 2 naming the problem."""
    assert main(["subtasks", "fire", "--retriever", "keyword", *extra]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("extra", "message"), [
    (["--repeats", "0"], "--repeats must be at least 1"),
    (["--max-repairs", "-2"], "--max-repairs must be at least 0"),
    (["--endpoint", "http://127.0.0.1:9", "--timeout", "-1"], "timeout must be positive"),
    (["--group", "robocop:2"], "not a robot type"),
])
def test_bench_llm_bad_options(extra, message, capsys, monkeypatch):
    """bench llm refuses bad options with exit code 2 before measuring anything."""
    monkeypatch.delenv("LTLSWARM_LLM_ENDPOINT", raising=False)
    assert main(["bench", "llm", "--retriever", "keyword", *extra]) == 2
    assert message in capsys.readouterr().err


def test_subtasks_group_that_cannot_do_it_exits_1(capsys):
    """No feasible scheme: exit code 1 and the reason."""
    rc = main(["subtasks", "trapped person", "--group", "air", "--retriever", "keyword",
               "--task-type", "trapped_person"])
    assert rc == 1 and "no_feasible_scheme" in capsys.readouterr().out


def test_subtasks_against_fake_llm(capsys):
    """--endpoint uses the HTTP backend (here the scripted fake server)."""
    from ltlswarm.drivers.llm.fake_server import FakeLlmServer, FakeReply, by_stage

    answer = json.dumps({"schemes": [{"steps": [
        {"id": "s1", "required_skill": "inspection", "resource": "", "dependency": []}]}]})
    with FakeLlmServer(by_stage("a", "g", [FakeReply(content=answer)])).in_thread() as server:
        rc = main(["subtasks", "gas flame", "--retriever", "keyword", "--endpoint", server.url,
                   "--llm-model", "fake", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0 and data["used_llm"] is True and data["reasoner"] == "ollama:fake"


def test_bench_llm_harness_without_endpoint(tmp_path, capsys, monkeypatch):
    """The bench runs the offline baseline and the fake server, and writes JSON figures."""
    monkeypatch.delenv("LTLSWARM_LLM_ENDPOINT", raising=False)
    out = tmp_path / "bench.json"
    rc = main(["bench", "llm", "--retriever", "keyword", "--tasks",
               "alkane_gas_flame,trapped_person,damaged_tank", "--json", str(out)])
    assert rc == 0
    report = json.loads(out.read_text())
    offline, fake = report["rows"]
    assert offline["config"].startswith("offline") and offline["runs"] == 3
    assert fake["config"].startswith("fake-expert")
    # the fake returns the expert schemes, except every 3rd first answer is a fault
    assert fake["valid_after_repairs"] == 1.0 and fake["first_answer_valid"] < 1.0
    assert fake["quality_0_10"] == 10.0 and fake["length_gap"] == 0.0
    assert {"analysis", "guide", "sequencing"} <= set(fake["time_s"])
    assert "PQ" in capsys.readouterr().out


def test_bench_llm_ablation_flags(tmp_path, monkeypatch):
    """--no-rag and --single-stage change the run and are labelled."""
    monkeypatch.delenv("LTLSWARM_LLM_ENDPOINT", raising=False)
    out = tmp_path / "b.json"
    assert main(["bench", "llm", "--retriever", "keyword", "--tasks", "poisoned_person",
                 "--no-rag", "--single-stage", "--json", str(out)]) == 0
    fake = json.loads(out.read_text())["rows"][1]
    assert "[no-rag, single-stage]" in fake["config"]
    assert "analysis" not in fake["time_s"] and "retrieval" not in fake["time_s"]


@needs_reference
def test_import_dexter_command(tmp_path, capsys):
    """--import-dexter prints the quirks and writes a loadable domain."""
    from ltlswarm.planners.subtasks import load_domain

    reference = REFERENCE
    domain_file = tmp_path / "dexter.json"
    assert main(["subtasks", "--import-dexter", str(reference), "--write-domain",
                 str(domain_file)]) == 0
    out = capsys.readouterr().out
    assert "quirk(s)" in out and "mental_net" in out
    assert len(load_domain(domain_file).plans) == 7
