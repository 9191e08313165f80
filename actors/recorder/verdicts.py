"""The report's verdicts on the declared missions, judged on the cloud's global trace.

The recorder keeps the trace the cloud published (`TraceEvent`, cloud/trace) and each
declared mission's formula (`MissionStatus.declared`); at the end every mission is judged
afresh on that trace (planners.ltl.parametric), so report.json shows the trace and, for
each violation, the prefix it was judged on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ltlswarm.planners.ltl.parametric import ParametricMonitor, declare


def judge_missions(declared: Mapping[str, str], trace: Sequence[Mapping[str, Any]],
                   planning: Sequence[Mapping[str, Any]] = (),
                   withdrawn: Mapping[str, int] | None = None) -> dict[str, Any]:
    """Every declared mission judged on the recorded global trace (planners.ltl.parametric):
    verdict, counts per verdict, each violation with its offending prefix, unmet bindings;
    and the batch (planning) missions' violations the cloud reported."""
    problems: dict[str, str] = {}
    monitors: dict[str, ParametricMonitor] = {}
    for name, formula in sorted(declared.items()):
        try:
            monitors[name] = ParametricMonitor([declare(name, formula, source="run")])
        except (ValueError, RecursionError) as error:
            problems[name] = f"{type(error).__name__}: {error}"
            continue
        until = (withdrawn or {}).get(name)  # a withdrawn mission: the trace until then
        for event in trace:
            if until is None or event["seq"] < until:
                monitors[name].record(event["task"], event["type"], event["kind"],
                                      event["time"])
        monitors[name].close()

    def slice_of(events: Any) -> list[dict[str, Any]]:
        return [{"time": e.time, "event": e.letter, "task": e.task_id} for e in events]

    missions: list[dict[str, Any]] = []
    for name, monitor in monitors.items():
        verdict = monitor.verdict(name)
        missions.append({
            "name": name, "formula": verdict.formula, "verdict": verdict.verdict,
            "withdrawn_at_seq": (withdrawn or {}).get(name),
            "bindings": verdict.counts,
            "violations": [{"rule": v.rule, "binding": dict(v.binding), "time": v.time,
                            "task": v.event.task_id, "detail": v.describe(),
                            "prefix": slice_of(v.prefix)} for v in verdict.violations],
            "unmet": [{"rule": u.rule, "binding": dict(u.binding), "slice": slice_of(u.slice)}
                      for u in verdict.unmet],
        })
    violations: list[dict[str, Any]] = [v for m in missions for v in m["violations"]]
    return {
        "violations": len(violations),
        "list": violations,
        "missions": missions,
        "not_judged": problems,
        "trace": [dict(e) for e in trace],
        "planning_violations": {"count": len(planning), "list": [dict(v) for v in planning]},
    }
