"""S1's orders read directly off a global trace, without automata (an independent check).

Rescue operations (tp, poi) precede every other task; alkane flames (af) precede
high-temperature liquid flames (htlf): no task may start while a task it must follow is
known (found before it started) and has neither started nor ended.
"""

from __future__ import annotations

RESCUES = ("tp", "poi")
HAZARDS = ("af", "htlf", "hvf", "h2s", "tank")
S1_PAIRS = {(r, h) for r in RESCUES for h in HAZARDS} | {("af", "htlf")}


def s1_violations(trace: list[dict]) -> set[tuple[str, str]]:
    """(first, then) task pairs where `then` started while `first`, found before, had
    neither started nor ended — S1's orders read directly off the trace."""
    when: dict[str, dict[str, tuple[float, int]]] = {}
    kind_of: dict[str, str] = {}
    for event in trace:
        kind_of[event["task"]] = event["type"]
        when.setdefault(event["task"], {}).setdefault(
            event["kind"], (event["time"], event["seq"]))
    broken = set()
    for first, first_type in kind_of.items():
        for then, then_type in kind_of.items():
            if (first_type, then_type) not in S1_PAIRS or "start" not in when[then]:
                continue
            started = when[then]["start"]
            released = min((when[first][k] for k in ("start", "ended") if k in when[first]),
                           default=(float("inf"), 0))
            if when[first]["found"] < started < released:
                broken.add((first, then))
    return broken


def reported_s1_violations(ltl: dict) -> set[tuple[str, str]]:
    """The (first, then) pairs of the violations report.json lists for the S1 missions."""
    reported = set()
    for mission in ltl["missions"]:
        if mission["name"] not in ("s1_rescue_first", "s1_alkane_first"):
            continue
        for violation in mission["violations"]:
            first = next(t for k, t in violation["binding"].items() if k in RESCUES or (
                mission["name"] == "s1_alkane_first" and k == "af"))
            reported.add((first, violation["task"]))
    return reported
