"""`ltlswarm bench assign`: CP-SAT assignment beside the paper's literal MILP, one run.

(a) the paper's hard case, 3 tasks x 5 subtasks on 5 robots: time to proven optimality;
(b) the rolling-horizon case, about 16 subtasks per cycle on 8 robots (4 tasks x 4), over
    many instances (every other one with 2 schemes per task, so 32 candidates): time to a
    plan within 5% of the optimum and to the proof, p50 and p95, cold and warm-started (the
    next cycle, after the first subtask ends, with the previous plan as hint);
(c) growth up to 60 subtasks x 20 robots: time to first plan, to within 5% of the best
    known, to proof, within a bound.
Instances are drawn from the shipped domain (tables S2 and S3) by planners.assignment.
generate. Every plan is validated by the independent checker; a failed check aborts.
The MILP (SCIP, one thread) gets the same instances, bounded by --milp-seconds.
--baseline runs (b) also with cpsat_model.BASELINE (the setup before the tuning) on the
same instances, interleaved, and prints baseline/ours ratios; --bound S also solves each
(b) instance cold with an S-second bound and counts the plans within 5% of the optimum.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import time
from pathlib import Path
from typing import Any

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.cpsat_model import BASELINE, SolverOptions, solve
from ltlswarm.planners.assignment.generate import realistic_instance
from ltlswarm.planners.assignment.instance import TICKS_PER_SECOND, Instance, Result, parse_instance
from ltlswarm.planners.assignment.milp_literal import solve_literal


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--instances", type=int, default=20, help="instances of case (b)")
    parser.add_argument("--hard", type=int, default=5, help="instances of case (a)")
    parser.add_argument("--seconds", type=float, default=30.0, help="CP-SAT bound per solve")
    parser.add_argument("--milp-seconds", type=float, default=60.0, help="MILP bound, (a)")
    parser.add_argument("--milp-rolling-seconds", type=float, default=10.0, help="MILP, (b)")
    parser.add_argument("--milp-growth-seconds", type=float, default=30.0, help="MILP, (c)")
    parser.add_argument("--sizes", default="15x5,30x10,45x15,60x20",
                        help="case (c) sizes as SUBTASKSxROBOTS")
    parser.add_argument("--cases", default="abc", help="which cases to run (a, b, c)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--baseline", action="store_true",
                        help="case (b): also run the earlier solver setup (cpsat_model.BASELINE) "
                             "on the same instances, interleaved, and report the ratios")
    parser.add_argument("--bound", type=float, default=0.1,
                        help="case (b): also solve cold with this time bound and count plans "
                             "within 5%% of the optimum")
    parser.add_argument("--json", type=Path, help="also write all measurements here")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def _checked(raw: dict[str, Any], result: Result) -> Result:
    problems = check(raw, result.to_json())
    if problems:
        raise SystemExit(f"checker rejected a {result.solver} plan: {problems}")
    return result


def _cpsat(raw: dict[str, Any], seconds: float, previous: Result | None = None,
           options: SolverOptions | None = None) -> tuple[Result, list[tuple[float, int]]]:
    trail: list[tuple[float, int]] = []
    result = solve(parse_instance(raw), seconds=seconds, workers=2, seed=0, previous=previous,
                   progress=lambda t, v: trail.append((t, v)), options=options or SolverOptions())
    return _checked(raw, result), trail


def _ticks(result: Result, instance: Instance) -> int:
    return round((result.makespan - instance.time) * TICKS_PER_SECOND)


def _time_to_within(trail: list[tuple[float, int]], target: float, total: float) -> float:
    """First time a solution within 5% of `target` (ticks) appeared."""
    for moment, value in trail:
        if value <= 1.05 * target + 1e-9:
            return moment
    return total


def _milp(raw: dict[str, Any], seconds: float) -> Result:
    return _checked(raw, solve_literal(parse_instance(raw), seconds=seconds))


def case_hard(args: argparse.Namespace) -> dict[str, Any]:
    rows = []
    for k in range(args.hard):
        raw = realistic_instance(random.Random(args.seed + k), tasks=3, robots=5, steps=5)
        ours, _ = _cpsat(raw, args.seconds)
        milp = _milp(raw, args.milp_seconds)
        rows.append({"cpsat_s": ours.solve_seconds, "cpsat_proven": ours.proven,
                     "makespan": ours.makespan, "milp_s": milp.solve_seconds,
                     "milp_proven": milp.proven, "milp_makespan": milp.makespan})
    return {"rows": rows}


def _setups(args: argparse.Namespace) -> dict[str, SolverOptions]:
    return {"ours": SolverOptions(), **({"baseline": BASELINE} if args.baseline else {})}


def _reference(runs: dict[str, tuple[Result, list[tuple[float, int]]]], instance: Instance
               ) -> int:
    """The optimum (ticks) from the proven runs, which must agree; else the best found."""
    proven = {_ticks(r, instance) for r, _ in runs.values() if r.proven}
    if len(proven) > 1:
        raise SystemExit(f"setups proved different optima: {sorted(proven)}")
    if proven:
        return proven.pop()
    return min(v for _, trail in runs.values() for _, v in trail)


def case_rolling(args: argparse.Namespace) -> dict[str, Any]:
    setups = _setups(args)
    measured: dict[str, dict[str, list[float]]] = {
        name: {"within5_s": [], "proof_s": [], "warm_within5_s": [], "warm_proof_s": [],
               "bound_wall_s": [], "bound_gap": []} for name in setups}
    milp_times, milp_proven, milp_gap = [], 0, []
    for k in range(args.instances):
        raw = realistic_instance(random.Random(1000 + args.seed + k), tasks=4, robots=8, steps=4,
                                 schemes=1 + k % 2)
        instance = parse_instance(raw)
        cold = {name: _cpsat(raw, args.seconds, options=o) for name, o in setups.items()}
        optimum = _reference(cold, instance)
        for name, (result, trail) in cold.items():
            row = measured[name]
            row["within5_s"].append(_time_to_within(trail, optimum, result.solve_seconds))
            row["proof_s"].append(result.solve_seconds if result.proven else float("inf"))
            bounded, _ = _cpsat(raw, args.bound, options=setups[name])
            row["bound_wall_s"].append(bounded.solve_seconds)
            row["bound_gap"].append(_ticks(bounded, instance) / max(1, optimum) - 1)
        shifted = _next_cycle(raw, cold["ours"][0])
        if shifted is not None:
            warm = {name: _cpsat(shifted, args.seconds, previous=cold["ours"][0], options=o)
                    for name, o in setups.items()}
            best = _reference(warm, parse_instance(shifted))
            for name, (again, trail2) in warm.items():
                measured[name]["warm_within5_s"].append(
                    _time_to_within(trail2, best, again.solve_seconds))
                measured[name]["warm_proof_s"].append(
                    again.solve_seconds if again.proven else float("inf"))
        milp = _milp(raw, args.milp_rolling_seconds)
        milp_times.append(milp.solve_seconds)
        milp_proven += milp.proven
        if milp.schedule:
            milp_gap.append(_ticks(milp, instance) / max(1, optimum) - 1)
    return {"schemes": [1 + k % 2 for k in range(args.instances)], "setups": measured,
            **measured["ours"], "milp_s": milp_times, "milp_proven": milp_proven,
            "milp_gap": milp_gap}


def _next_cycle(raw: dict[str, Any], plan: Result) -> dict[str, Any] | None:
    """The instance one event later: the earliest-ending subtask is done, the others that
    started are fixed (their robots busy until their end), the rest is re-planned."""
    if not plan.schedule:
        return None
    first = min(plan.schedule, key=lambda e: e.end)
    now = first.end
    started = {e.subtask: e for e in plan.schedule if e.start < now}
    sites = {s["id"]: s["location"] for s in raw["subtasks"]}
    robots = []
    for robot in raw["robots"]:
        busy = [e for e in started.values() if robot["id"] in e.robots]
        if busy:
            last = max(busy, key=lambda e: e.end)
            robots.append({**robot, "position": sites[last.subtask],
                           "available": max(now, last.end)})
        else:
            robots.append(robot)
    subtasks = []
    for s in raw["subtasks"]:
        if s["id"] in started:
            continue
        ends = [started[a].end for a in s["after"] if a in started]
        subtasks.append({**s, "after": [a for a in s["after"] if a not in started],
                         "release": max([now, *ends])})
    return {**raw, "time": now, "robots": robots, "subtasks": subtasks} if subtasks else None


def case_growth(args: argparse.Namespace) -> dict[str, Any]:
    rows = []
    for size in args.sizes.split(","):
        subtasks, robots = (int(v) for v in size.split("x"))
        raw = realistic_instance(random.Random(args.seed + subtasks), tasks=subtasks // 5,
                                 robots=robots, steps=5, area=400.0)
        instance = parse_instance(raw)
        started = time.monotonic()
        ours, trail = _cpsat(raw, args.seconds)
        best = _ticks(ours, instance)
        milp = _milp(raw, args.milp_growth_seconds)
        rows.append({
            "size": size, "first_s": trail[0][0] if trail else float("nan"),
            "within5_s": _time_to_within(trail, best, ours.solve_seconds),
            "cpsat_s": ours.solve_seconds, "proven": ours.proven, "makespan": ours.makespan,
            "milp_s": milp.solve_seconds, "milp_proven": milp.proven,
            "milp_makespan": milp.makespan if milp.schedule else None,
            "wall_s": time.monotonic() - started,
        })
    return {"rows": rows}


def _stats(values: list[float]) -> str:
    finite = [v for v in values if v != float("inf")]
    unproven = len(values) - len(finite)
    text = f"p50 {_percentile(values, 0.5):.3f} s, p95 {_percentile(values, 0.95):.3f} s"
    return text + (f" ({unproven} not proven in the bound)" if unproven else "")


def run(args: argparse.Namespace) -> int:
    configure_logging("warning")
    measured: dict[str, Any] = {}
    if "a" in args.cases:
        measured["hard"] = _report_hard(case_hard(args))
    if "b" in args.cases:
        measured["rolling"] = _report_rolling(case_rolling(args), args)
    if "c" in args.cases:
        measured["growth"] = _report_growth(case_growth(args), args)
    if args.json:
        args.json.write_text(json.dumps(measured, indent=1))
    return 0


def _report_hard(hard: dict[str, Any]) -> dict[str, Any]:
    print("(a) 3 tasks x 5 subtasks, 5 robots (paper: Gurobi > 600 s)")
    print("    inst  cp-sat s  proven  makespan | milp s  proven  makespan")
    for k, row in enumerate(hard["rows"]):
        print(f"    {k:4d}  {row['cpsat_s']:8.3f}  {row['cpsat_proven']!s:6}  "
              f"{row['makespan']:8.1f} | {row['milp_s']:6.1f}  {row['milp_proven']!s:6}  "
              f"{row['milp_makespan']:8.1f}")
    times = [r["cpsat_s"] for r in hard["rows"]]
    print(f"    cp-sat proof: median {statistics.median(times):.3f} s, max {max(times):.3f} s")
    return hard


def _report_rolling(rolling: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    n = args.instances
    print(f"\n(b) rolling horizon, 16 subtasks per cycle, 8 robots, {n} instances")
    for setup, values_of in rolling["setups"].items():
        for label, key in (("cold, within 5%", "within5_s"), ("cold, proven", "proof_s"),
                           ("warm, within 5%", "warm_within5_s"),
                           ("warm, proven", "warm_proof_s")):
            values = values_of[key]
            one = [v for v, s in zip(values, rolling["schemes"], strict=False) if s == 1]
            two = [v for v, s in zip(values, rolling["schemes"], strict=False) if s == 2]
            print(f"    {setup:8} {label:16} all: {_stats(values)}")
            print(f"    {'':25} 1 scheme/task (16 candidates): {_stats(one)}")
            print(f"    {'':25} 2 schemes/task (32 candidates): {_stats(two)}")
        gaps = values_of["bound_gap"]
        print(f"    {setup:8} cold, bound {args.bound} s: within 5% in "
              f"{sum(g <= 0.05 + 1e-9 for g in gaps)}/{len(gaps)}, gap p50 "
              f"{100 * _percentile(gaps, 0.5):.1f}%, max {100 * max(gaps):.1f}%; wall "
              f"{_stats(values_of['bound_wall_s'])}")
    if "baseline" in rolling["setups"]:
        ours, base = rolling["setups"]["ours"], rolling["setups"]["baseline"]
        for key in ("within5_s", "proof_s", "warm_within5_s", "warm_proof_s"):
            ratios = [f"{_percentile(base[key], q) / _percentile(ours[key], q):.2f}"
                      if _percentile(ours[key], q) not in (0.0, float("inf")) else "-"
                      for q in (0.5, 0.95)]
            print(f"    baseline/ours {key:15} p50 x{ratios[0]}, p95 x{ratios[1]}")
    gaps = rolling["milp_gap"]
    print(f"    milp: proven {rolling['milp_proven']}/{n} within {args.milp_rolling_seconds} s, "
          f"time {_stats(rolling['milp_s'])}; {n - len(gaps)} without any plan")
    if gaps:
        print(f"    milp makespan over the optimum at the bound: p50 "
              f"{100 * _percentile(gaps, 0.5):.1f}%, max {100 * max(gaps):.1f}%")
    return rolling


def _report_growth(growth: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    print(f"\n(c) growth (cp-sat bound {args.seconds} s, milp bound {args.milp_growth_seconds} s)")
    print("    size      first s  within5 s  cp-sat s  proven  makespan | milp s  proven  "
          "makespan")
    for row in growth["rows"]:
        milp_span = f"{row['milp_makespan']:8.1f}" if row["milp_makespan"] else "    none"
        print(f"    {row['size']:8}  {row['first_s']:7.3f}  {row['within5_s']:9.3f}  "
              f"{row['cpsat_s']:8.3f}  {row['proven']!s:6}  {row['makespan']:8.1f} | "
              f"{row['milp_s']:6.1f}  {row['milp_proven']!s:6}  {milp_span}")
    return growth
