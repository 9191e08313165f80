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
                   planning: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    """Every declared mission judged on the recorded global trace (planners.ltl.parametric):
    verdict, counts per verdict, each violation with its offending prefix, unmet bindings;
    and the batch (planning) missions' violations the cloud reported."""
    monitor = ParametricMonitor()
    problems: dict[str, str] = {}
    for name, formula in sorted(declared.items()):
        try:
            monitor.add(declare(name, formula, source="run"))
        except (ValueError, RecursionError) as error:
            problems[name] = f"{type(error).__name__}: {error}"
    for event in trace:
        monitor.record(event["task"], event["type"], event["kind"], event["time"])
    monitor.close()

    def slice_of(events: Any) -> list[dict[str, Any]]:
        return [{"time": e.time, "event": e.letter, "task": e.task_id} for e in events]

    missions = []
    for name in sorted(monitor.missions):
        verdict = monitor.verdict(name)
        missions.append({
            "name": name, "formula": verdict.formula, "verdict": verdict.verdict,
            "bindings": verdict.counts,
            "violations": [{"rule": v.rule, "binding": dict(v.binding), "time": v.time,
                            "task": v.event.task_id, "detail": v.describe(),
                            "prefix": slice_of(v.prefix)} for v in verdict.violations],
            "unmet": [{"rule": u.rule, "binding": dict(u.binding), "slice": slice_of(u.slice)}
                      for u in verdict.unmet],
        })
    violations = [v for m in missions for v in m["violations"]]
    return {
        "violations": len(violations),
        "list": violations,
        "missions": missions,
        "not_judged": problems,
        "trace": [dict(e) for e in trace],
        "planning_violations": {"count": len(planning), "list": [dict(v) for v in planning]},
    }
