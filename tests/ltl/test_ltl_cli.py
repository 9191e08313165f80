"""`ltlswarm ltl` subcommands: translate --hoa/--dot, poset --json, accepts, check, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ltlswarm.planners.ltl.examples import paper_example
from ltlswarm.tools.cli import main
from ltlswarm.tools.ltl_cmd import parse_word

S1, S1_TASKS = paper_example().formula, paper_example().tasks


def test_translate_hoa_prints_one_automaton_per_conjunct(capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    """S1 --hoa prints eight HOA automata one after another."""
    assert main(["ltl", "translate", S1, "--hoa"]) == 0
    out = capsys.readouterr().out
    assert out.count("HOA: v1") == 8 and out.count("--END--") == 8


def test_translate_whole_and_dot(capsys: pytest.CaptureFixture[str]) -> None:
    """--whole gives one automaton; --dot gives a digraph."""
    assert main(["ltl", "translate", "G(a -> F b) & G F c", "--whole", "--hoa"]) == 0
    assert capsys.readouterr().out.count("HOA: v1") == 1
    assert main(["ltl", "translate", "a U b", "--dot"]) == 0
    assert capsys.readouterr().out.startswith("digraph")


def test_poset_json_matches_fig_s2(capsys: pytest.CaptureFixture[str]) -> None:
    """poset --json prints tasks, precedence and exclusion pairs."""
    assert main(["ltl", "poset", S1, "--tasks", ",".join(sorted(S1_TASKS)), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["precedence"]) == 11 and len(data["exclusion"]) == 10
    assert ["af", "htlf"] in data["precedence"]


def test_accepts_lasso_words(capsys: pytest.CaptureFixture[str]) -> None:
    """accepts answers for prefix;cycle words and sets the exit status."""
    assert main(["ltl", "accepts", "G F a", "--prefix", "b;", "--cycle", "a,b;"]) == 0
    assert capsys.readouterr().out.strip() == "accepted"
    assert main(["ltl", "accepts", "F G a", "--cycle", "a;"]) == 1
    assert capsys.readouterr().out.strip() == "rejected"


def test_word_syntax() -> None:
    """'a,b;;c' is three letters with an empty one in the middle."""
    assert parse_word("a,b;;c", False) == [{"a", "b"}, set(), {"c"}]
    assert parse_word("", False) == []
    assert parse_word("", True) == [set()]


def test_syntax_error_shows_the_column(capsys: pytest.CaptureFixture[str]) -> None:
    """A bad formula exits 2 and points at the column."""
    assert main(["ltl", "translate", "a U (b"]) == 2
    err = capsys.readouterr().err
    assert "column 7" in err and "^" in err


def test_product_limit_and_check(capsys: pytest.CaptureFixture[str]) -> None:
    """--product past --state-limit exits 3; check names undefined propositions."""
    assert main(["ltl", "translate", S1, "--product", "--state-limit", "50"]) == 3
    assert "50" in capsys.readouterr().err
    assert main(["ltl", "check", "G(a -> F b)", "--known", "a"]) == 1
    assert "b" in capsys.readouterr().out


def test_bad_letters_and_state_limit_are_usage_errors(capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """A letter name that is no proposition, or a state limit < 1, exits 2 naming it."""
    assert main(["ltl", "accepts", "F a", "--prefix", "a;3x", "--cycle", "a"]) == 2
    assert "'3x' is not a proposition name" in capsys.readouterr().err
    assert main(["ltl", "accepts", "F a", "--cycle", "a b"]) == 2
    assert "'a b'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="letter 2"):
        parse_word("a;G", True)
    assert parse_word("insp_1,Tank;h2s", False) == [{"insp_1", "Tank"}, {"h2s"}]
    with pytest.raises(SystemExit) as stop:
        main(["ltl", "translate", "F a", "--state-limit", "0"])
    assert stop.value.code == 2 and "--state-limit" in capsys.readouterr().err


def test_poset_warns_when_precedence_has_a_cycle(capsys: pytest.CaptureFixture[str]) -> None:
    """S1 with htlf read as a response action gives af < poi < af: stderr says so."""
    assert main(["ltl", "poset", S1, "--tasks", "tp,poi,af", "--json"]) == 0
    captured = capsys.readouterr()
    assert ["af", "poi"] in json.loads(captured.out)["precedence"]
    assert "cycle" in captured.err
    assert main(["ltl", "poset", S1, "--tasks", ",".join(sorted(S1_TASKS)), "--json"]) == 0
    assert capsys.readouterr().err == ""


@pytest.mark.skipif(shutil.which("lbt") is None, reason="Debian's lbt is not installed")
def test_bench_ltl_runs_at_a_small_size(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    """bench ltl --count 3 prints the table and writes every set's figures (no speed asserted)."""
    target = tmp_path / "ltl.json"
    assert main(["bench", "ltl", "--count", "3", "--json", str(target)]) == 0
    data = json.loads(target.read_text())
    assert set(data["sets"]) == {"random", "dwyer", "S1 conjuncts"}
    assert data["sets"]["random"]["formulas"] == 3 and data["sets"]["dwyer"]["formulas"] == 55
    assert data["s1"]["automata"] == 8 and max(data["s1"]["states"]) <= 14
    assert "S1 parsed, decomposed and translated" in capsys.readouterr().out


def test_bench_ltl_without_lbt_exits_2(monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """No lbt binary: a one-line reason and exit 2, not a traceback."""
    import ltlswarm.tools.bench.ltl as bench
    from ltlswarm.tools.lbt_oracle import run_lbt

    monkeypatch.setattr(bench, "run_lbt",
                        lambda formula, **kw: run_lbt(formula, binary="/nonexistent/lbt"))
    assert main(["bench", "ltl", "--count", "1"]) == 2
    assert "cannot run lbt" in capsys.readouterr().err


@pytest.mark.parametrize("extra", [["--count", "-1"], ["--timeout", "0"], ["--timeout", "nan"]])
def test_bench_ltl_refuses_bad_options(extra: list[str], capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    """A negative count or a non-positive/NaN lbt timeout exits 2 naming the option."""
    assert main(["bench", "ltl", *extra]) == 2
    assert extra[0] in capsys.readouterr().err
