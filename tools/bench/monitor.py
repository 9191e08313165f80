"""`ltlswarm bench monitor`: the declared missions' live monitor per task event.

A domain's declared missions (`--domain`; default the plant's S1,
configs/domain/chemical_plant/missions.toml) watch `--instances` live task instances of
its task types (found first, types drawn evenly);
then `--events` task events (start, done or ended of an open instance, seeded) are
recorded one by one, each timed: the live monitor (planners.ltl.parametric, one memoised
look-up per binding the event touches) against re-running the monitor from scratch on the
trace so far (a fresh monitor fed every event again), the baseline, measured in the same
run on `--baseline-events` of them (it is slow). Two orders of events: `kept`, the order
the missions ask for (`type_order`: first the events of the types that wait for none —
S1's rescues —, then of those that wait for these only, and so on: what the running system
produces), and `random` (many events break hundreds of bindings at once, each
violation storing its slice: the worst case). Also: the bindings kept, the time to find
one more instance (new bindings), `blockers` of a waiting task, and peak memory.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any

from ltlswarm.planners.ltl.parametric import (
    DeclaredMission,
    EventKind,
    ParametricMonitor,
    type_order,
)
from ltlswarm.planners.subtasks.domain import load_domain


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--instances", type=int, default=1000,
                        help="live task instances (default 1000)")
    parser.add_argument("--events", type=int, default=1000,
                        help="task events timed per order (default 1000; at most 2 per instance)")
    parser.add_argument("--baseline-events", type=int, default=3,
                        help="events also timed by re-running from scratch (default 3)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", type=Path, default=None, help="also write results here")
    parser.add_argument("--domain", default=None,
                        help="domain folder (default: the shipped one)")


def ranks(missions: list[DeclaredMission] | tuple[DeclaredMission, ...], types: list[str]
          ) -> dict[str, int]:
    """Each type's depth in the missions' type order: 0 waits for no type, k + 1 for types
    of depth k at most (a type in no order is 0)."""
    order = type_order(missions, types)
    depth = dict.fromkeys(types, 0)
    for _ in types:  # longest paths of a DAG: at most len(types) rounds
        for first, later in order:
            depth[later] = max(depth[later], depth[first] + 1)
    return depth


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _measure(args: argparse.Namespace, order: str) -> dict[str, Any]:
    domain = load_domain(args.domain)
    missions = domain.missions
    types = sorted(domain.task_propositions())
    rank = ranks(missions, types)
    rng = random.Random(args.seed)
    tracemalloc.start()
    monitor = ParametricMonitor(missions)
    trace: list[tuple[str, str, EventKind, float]] = []
    now = 0.0
    for n in range(args.instances):
        task_type = types[n % len(types)]
        trace.append((f"{task_type}_{n}", task_type, "found", now))
        monitor.record(*trace[-1])
        now += 0.01
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    open_tasks = [task for task, _, _, _ in trace]
    started: set[str] = set()
    live: list[float] = []
    quiet: list[float] = []  # events that broke nothing
    baseline: list[float] = []
    baseline_at = set(rng.sample(range(args.events), min(args.baseline_events, args.events)))
    violations = 0
    for index in range(args.events):
        if not open_tasks:
            break
        pool = open_tasks
        if order == "kept":
            first = min(rank[t.rsplit("_", 1)[0]] for t in open_tasks)
            pool = [t for t in open_tasks if rank[t.rsplit("_", 1)[0]] == first]
        task = rng.choice(pool)
        task_type = task.rsplit("_", 1)[0]
        kind: EventKind = "start" if task not in started else rng.choice(("done", "ended"))
        if kind == "start":
            started.add(task)
        else:
            open_tasks.remove(task)
        now += 0.5
        trace.append((task, task_type, kind, now))
        began = time.perf_counter()
        broken = monitor.record(task, task_type, kind, now)
        live.append(time.perf_counter() - began)
        violations += len(broken)
        if not broken:
            quiet.append(live[-1])
        if index in baseline_at:
            began = time.perf_counter()
            fresh = ParametricMonitor(missions)
            for event in trace:
                fresh.record(*event)
            baseline.append(time.perf_counter() - began)
    waits = [t for t in open_tasks if t not in started and rank[t.rsplit("_", 1)[0]] > 0]
    waiting = (waits or open_tasks or [trace[0][0]])[0]
    began = time.perf_counter()
    blocked = monitor.blockers(waiting)
    blockers_s = time.perf_counter() - began
    began = time.perf_counter()
    first_type = min(types, key=rank.__getitem__)
    monitor.record(f"{first_type}_{args.instances}", first_type, "found", now + 1.0)
    found_s = time.perf_counter() - began
    return {
        "order": order, "domain": domain.name, "types": len(types),
        "rules": sum(len(m.rules) for m in missions),
        "instances": args.instances, "events": len(live),
        "bindings": monitor.binding_count(), "violations_raised": violations,
        "live_ms": {"p50": statistics.median(live) * 1e3, "p99": _percentile(live, 0.99) * 1e3,
                    "mean": statistics.fmean(live) * 1e3},
        "live_ms_breaking_nothing": {
            "events": len(quiet), "mean": statistics.fmean(quiet) * 1e3 if quiet else None},
        "from_scratch_ms": {"mean": statistics.fmean(baseline) * 1e3, "runs": len(baseline)},
        "speedup_vs_scratch": statistics.fmean(baseline) / statistics.fmean(live),
        "blockers_ms": blockers_s * 1e3, "blockers_of": waiting,
        "waits_for": len(blocked.predecessors), "new_instance_ms": found_s * 1e3,
        "peak_mb_after_found": peak / 1e6,
    }


def run(args: argparse.Namespace) -> int:
    if args.instances < 2 or args.events < 1 or args.baseline_events < 1:
        print("ltlswarm bench monitor: need --instances >= 2, --events >= 1 and "
              "--baseline-events >= 1", file=sys.stderr)
        return 2
    results = [_measure(args, order) for order in ("kept", "random")]
    first = results[0]
    print(f"{first['instances']} live instances of the {first['types']} task types of "
          f"{first['domain']}, {first['bindings']} bindings of its declared missions' "
          f"{first['rules']} rules; peak memory {first['peak_mb_after_found']:.0f} MB")
    print(f"{'order':<7} {'events':>6} {'broke':>6} {'p50 ms':>7} {'p99 ms':>7} {'mean ms':>8} "
          f"{'scratch ms':>11} {'x faster':>9}")
    for r in results:
        print(f"{r['order']:<7} {r['events']:>6} {r['violations_raised']:>6} "
              f"{r['live_ms']['p50']:>7.3f} {r['live_ms']['p99']:>7.3f} "
              f"{r['live_ms']['mean']:>8.3f} {r['from_scratch_ms']['mean']:>11.1f} "
              f"{r['speedup_vs_scratch']:>9.0f}")
    print(f"(scratch: a fresh ParametricMonitor fed the trace so far, on "
          f"{first['from_scratch_ms']['runs']} events of each order; 'broke': bindings broken "
          f"in all)")
    print(f"blockers of {first['blockers_of']}: {first['blockers_ms']:.3f} ms "
          f"({first['waits_for']} tasks); one more instance found: "
          f"{first['new_instance_ms']:.2f} ms")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    _parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(_parser)
    sys.exit(run(_parser.parse_args()))
