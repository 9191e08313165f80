"""A domain's ordering rules read directly off a global trace, without automata.

An independent check of the monitor (planners.ltl.parametric): every conjunct of the form
`G(found_a -> (!start_b W (start_a | ended_a)))` (or `done_a` for `start_a`) in a domain's
missions.toml says that no `b` task may start while an `a` task found before it has
neither started (done) nor ended. The check takes each such rule from the file's text and
every pair of task instances from the trace, and compares times; nothing is shared with
the monitor but the trace.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

RULE = re.compile(r"G\s*\(\s*found_(\w+)\s*->\s*\(\s*!\s*start_(\w+)\s+W\s+\(\s*(start|done)_(\w+)"
                  r"\s*\|\s*ended_(\w+)\s*\)\s*\)\s*\)")


def order_rules(domain_dir: Path) -> dict[str, set[tuple[str, str, str]]]:
    """mission name -> {(first type, then type, what releases: start | done)}."""
    data = tomllib.loads((domain_dir / "missions.toml").read_text())
    rules: dict[str, set[tuple[str, str, str]]] = {}
    for mission in data["missions"]:
        for first, then, release, again, last in RULE.findall(mission["formula"]):
            assert first == again == last, mission["name"]
            rules.setdefault(mission["name"], set()).add((first, then, release))
    return rules


def order_violations(trace: list[dict], rules: set[tuple[str, str, str]]
                     ) -> set[tuple[str, str]]:
    """(first, then) task pairs where `then` started while `first`, found before it, had
    not been released (started or done, as the rule says, or ended)."""
    when: dict[str, dict[str, float]] = {}
    kind_of: dict[str, str] = {}
    for event in trace:
        kind_of[event["task"]] = event["type"]
        when.setdefault(event["task"], {}).setdefault(event["kind"], event["time"])
    broken = set()
    for first_type, then_type, release in rules:
        for first, a in kind_of.items():
            for then, b in kind_of.items():
                if (a, b) != (first_type, then_type) or first == then \
                        or "start" not in when[then] or "found" not in when[first]:
                    continue
                started = when[then]["start"]
                freed = min((when[first][k] for k in (release, "ended") if k in when[first]),
                            default=float("inf"))
                if when[first]["found"] < started < freed:
                    broken.add((first, then))
    return broken


def reported_violations(ltl: dict, name: str, rules: set[tuple[str, str, str]]
                        ) -> set[tuple[str, str]]:
    """The (first, then) pairs of the violations report.json lists for mission `name`."""
    firsts = {first for first, _, _ in rules}
    reported = set()
    for mission in ltl["missions"]:
        if mission["name"] != name:
            continue
        for violation in mission["violations"]:
            then = violation["task"]
            for kind, task in violation["binding"].items():
                if kind in firsts and task != then:
                    reported.add((task, then))
    return reported
