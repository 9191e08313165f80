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


def test_the_kept_order_is_read_off_the_declared_missions() -> None:
    """Ranks are depths of the missions' type order: the plant's rescues first, then the
    hazards that wait for them, then the one that waits for an alkane flame too."""
    from ltlswarm.planners.subtasks.domain import load_domain
    from ltlswarm.tools.bench.monitor import ranks

    plant = load_domain()
    depth = ranks(plant.missions, sorted(plant.task_propositions()))
    by_depth = {d: {t for t, k in depth.items() if k == d} for d in set(depth.values())}
    assert [len(by_depth[d]) for d in sorted(by_depth)] == [2, 4, 1]


def test_bench_monitor_runs_on_another_domain(tmp_path, capsys) -> None:
    """`--domain`: a made-up domain's missions, kept in the order they ask for."""
    (tmp_path / "domain.toml").write_text(
        '[skills.sniff]\n[robot_types.crawler]\nskills = ["sniff"]\n'
        + "".join(f'[tasks.{name}]\nproposition = "{p}"\nrequired_skills = {{ sniff = 1 }}\n'
                  for name, p in (("blight", "bl"), ("windfall", "wf"), ("overgrowth", "og"))))
    (tmp_path / "missions.toml").write_text(
        '[[missions]]\nname = "chain"\nformula = "G(found_bl -> (!start_og W (start_bl | '
        'ended_bl))) & G(found_og -> (!start_wf W (start_og | ended_og)))"\n')
    out = tmp_path / "monitor.json"
    assert main(["bench", "monitor", "--domain", str(tmp_path), "--instances", "30",
                 "--events", "40", "--baseline-events", "1", "--json", str(out)]) == 0
    kept, scrambled = json.loads(out.read_text())
    assert kept["violations_raised"] == 0 and kept["rules"] == 2 and kept["types"] == 3
    assert scrambled["violations_raised"] > 0
    assert "3 task types" in capsys.readouterr().out
