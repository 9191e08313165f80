"""The key space: one prefix per deployment, safe chunks, parsers that invert the builders."""

from __future__ import annotations

import pathlib

import pytest

from ltlswarm.protocols.keys import CATALOGUE, KeySpace, KeySpaceError, catalogue_markdown

KEYS = KeySpace("demo")


def test_every_key_is_under_the_deployment_prefix() -> None:
    """All builders produce keys under ltlswarm/<deployment>/."""
    built = [
        KEYS.missions(),
        KEYS.tasks(),
        KEYS.group_plan("alpha"),
        KEYS.group_status("alpha"),
        KEYS.group_schemes("alpha"),
        KEYS.dispatch("alpha", "uav-1"),
        KEYS.dispatch_to("uav-1"),
        KEYS.robot_state("uav-1"),
        KEYS.robot_observation("uav-1"),
        KEYS.robot_progress("uav-1"),
        KEYS.event("robot_failure"),
        KEYS.operator_requests("alpha"),
        KEYS.operator_responses("alpha"),
        KEYS.heartbeat("edge", "edge-a"),
        KEYS.alive("robot", "uav-1"),
        KEYS.rpc("cloud"),
        KEYS.robot_state_query("uav-1"),
    ]
    assert all(key.startswith("ltlswarm/demo/") for key in built)
    assert len(set(built)) == len(built)
    assert KeySpace("other").robot_state("uav-1") != KEYS.robot_state("uav-1")


@pytest.mark.parametrize("bad", ["", "a/b", "*", "a*", "$x", "a b", "ü", "x" * 129, "a?b", "a#b"])
def test_ids_that_would_break_a_key_are_refused(bad: str) -> None:
    """Chunks with separators, wildcards or odd characters raise KeySpaceError."""
    with pytest.raises(KeySpaceError):
        KEYS.robot_state(bad) if bad not in ("*",) else KEYS.group_plan(bad)
    with pytest.raises(KeySpaceError):
        KeySpace(bad)


def test_wildcards_where_patterns_are_meant() -> None:
    """Default arguments give key expressions over all ids."""
    assert KEYS.robot_state() == "ltlswarm/demo/robot/*/state"
    assert KEYS.alive() == "ltlswarm/demo/alive/*/*"
    assert KEYS.event() == "ltlswarm/demo/events/*"
    assert KEYS.everything == "ltlswarm/demo/**"


def test_parsers_invert_builders() -> None:
    """parse_alive and robot_of recover the ids; foreign keys are refused."""
    assert KEYS.parse_alive(KEYS.alive("robot", "uav-1")) == ("robot", "uav-1")
    assert KEYS.robot_of(KEYS.robot_state("ugv-2")) == "ugv-2"
    assert KEYS.robot_of(KEYS.dispatch("alpha", "ugv-2")) == "ugv-2"
    for foreign in (
        "ltlswarm/other/alive/robot/x",
        "ltlswarm/demo/alive/robot",
        "x/y",
        "ltlswarm/demo/alive/pirate/x",
    ):
        with pytest.raises(KeySpaceError):
            KEYS.parse_alive(foreign)
    with pytest.raises(KeySpaceError):
        KEYS.robot_of(KEYS.missions())


def test_readme_table_matches_catalogue() -> None:
    """The README's keyspace section lists every key family of the catalogue."""
    readme = (pathlib.Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme.split("<!-- BEGIN keyspace -->")[1].split("<!-- END keyspace -->")[0]
    assert catalogue_markdown() in section, (
        "README keyspace table is out of date: replace it (between the keyspace markers) with "
        "the output of: .venv/bin/python -c 'from protocols import catalogue_markdown as c; "
        "print(c())'"
    )
    assert len(CATALOGUE) >= 15
