"""`ltlswarm bench monitor` runs, compares against its baseline and writes its figures."""

from __future__ import annotations

import json

from ltlswarm.tools.cli import main


def test_bench_monitor_measures_both_orders_against_re_running(tmp_path, capsys) -> None:
    out = tmp_path / "monitor.json"
    assert main(["bench", "monitor", "--instances", "40", "--events", "30",
                 "--baseline-events", "2", "--json", str(out)]) == 0
    kept, scrambled = json.loads(out.read_text())
    assert (kept["order"], scrambled["order"]) == ("kept", "random")
    assert kept["violations_raised"] == 0  # S1's orders break nothing
    assert kept["bindings"] > 40 and kept["from_scratch_ms"]["runs"] == 2
    assert "x faster" in capsys.readouterr().out


def test_bench_monitor_refuses_nonsense(capsys) -> None:
    assert main(["bench", "monitor", "--instances", "1"]) == 2
    assert "--instances >= 2" in capsys.readouterr().err
