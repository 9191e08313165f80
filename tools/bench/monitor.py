"""`ltlswarm bench monitor`: the declared missions' live monitor per task event.

The plant's declared missions (S1, configs/domain/chemical_plant/missions.toml) watch
`--instances` live task instances of its seven types (found first, types drawn evenly,
seeded); then `--events` task events (start, done or ended of a random open instance) are
recorded one by one, each timed: the live monitor (planners.ltl.parametric, one memoised
look-up per binding the event touches) against re-running the monitor from scratch on the
trace so far (a fresh monitor fed every event again), the baseline, measured in the same
run on `--baseline-events` of them (it is slow). Also: the bindings kept, the time to
find one more instance (new bindings), `blockers` of a waiting task, and peak memory of
the live monitor (tracemalloc).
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

from ltlswarm.planners.ltl.parametric import EventKind, ParametricMonitor
from ltlswarm.planners.subtasks.domain import load_domain


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--instances", type=int, default=1000,
                        help="live task instances (default 1000)")
    parser.add_argument("--events", type=int, default=1000,
                        help="task events timed (default 1000; at most 2 per instance)")
    parser.add_argument("--baseline-events", type=int, default=3,
                        help="events also timed by re-running from scratch (default 3)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", type=Path, default=None, help="also write results here")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def run(args: argparse.Namespace) -> int:
    if args.instances < 2 or args.events < 1 or args.baseline_events < 1:
        print("ltlswarm bench monitor: need --instances >= 2, --events >= 1 and "
              "--baseline-events >= 1", file=sys.stderr)
        return 2
    domain = load_domain()
    missions = domain.missions
    types = sorted(domain.task_propositions())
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
    found_bytes = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    open_tasks = [task for task, _, _, _ in trace]
    started: set[str] = set()
    live: list[float] = []
    baseline: list[float] = []
    baseline_at = set(rng.sample(range(args.events), min(args.baseline_events, args.events)))
    violations = 0
    quiet: list[float] = []  # events that broke nothing
    for index in range(args.events):
        if not open_tasks:
            break
        task = rng.choice(open_tasks)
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
    hazards = [t for t in open_tasks if t not in started and not t.startswith(("tp_", "poi_"))]
    waiting = (hazards or open_tasks or [trace[0][0]])[0]
    began = time.perf_counter()
    blocked = monitor.blockers(waiting)
    blockers_s = time.perf_counter() - began
    newcomer = f"tp_{args.instances}"
    began = time.perf_counter()
    monitor.record(newcomer, "tp", "found", now + 1.0)
    found_s = time.perf_counter() - began
    result: dict[str, Any] = {
        "instances": args.instances, "events": len(live), "bindings": monitor.binding_count(),
        "violations_raised": violations,
        "live_ms": {"p50": statistics.median(live) * 1e3, "p99": _percentile(live, 0.99) * 1e3,
                    "mean": statistics.fmean(live) * 1e3},
        "live_ms_breaking_nothing": {"p50": statistics.median(quiet) * 1e3 if quiet else None,
                                     "mean": statistics.fmean(quiet) * 1e3 if quiet else None,
                                     "events": len(quiet)},
        "from_scratch_ms": {"mean": statistics.fmean(baseline) * 1e3, "runs": len(baseline)},
        "speedup_vs_scratch": statistics.fmean(baseline) / statistics.fmean(live),
        "blockers_ms": blockers_s * 1e3, "blockers_of": waiting,
        "waits_for": len(blocked.predecessors),
        "new_instance_ms": found_s * 1e3,
        "peak_mb_after_found": found_bytes / 1e6,
    }
    live_ms, scratch = result["live_ms"], result["from_scratch_ms"]
    print(f"{args.instances} live instances, {result['bindings']} bindings of "
          f"{sum(len(m.rules) for m in missions)} rules; {len(live)} task events")
    print(f"live monitor per event: p50 {live_ms['p50']:.3f} ms, p99 {live_ms['p99']:.3f} ms, "
          f"mean {live_ms['mean']:.3f} ms")
    if quiet:
        print(f"  of which {len(quiet)} broke nothing: p50 "
              f"{statistics.median(quiet) * 1e3:.3f} ms, "
              f"mean {statistics.fmean(quiet) * 1e3:.3f} ms (a violation stores its slice)")
    print(f"re-run from scratch per event (baseline, {scratch['runs']} events): "
          f"mean {scratch['mean']:.1f} ms -> live is {result['speedup_vs_scratch']:.0f}x faster")
    print(f"blockers of {waiting}: {result['blockers_ms']:.3f} ms ({result['waits_for']} "
          f"tasks); one more instance found: {result['new_instance_ms']:.2f} ms; peak memory "
          f"after {args.instances} found {result['peak_mb_after_found']:.0f} MB")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    _parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(_parser)
    sys.exit(run(_parser.parse_args()))
