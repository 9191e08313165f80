"""`ltlswarm bench allocate`: tree-search allocation vs the greedy baseline, one run.

The paper-sized case of a domain (`ltlswarm.planners.allocation.scenarios.bench_instance`,
from the domain's `allocation_bench.toml`): for the plant, 41 task instances of its seven
task types and exploration, 5 groups built from the paper's 20 robots, 6 missions. For each
seed: time to set up (compile missions, explain checks; "setup s"), time to the first
feasible plan and to the final (best) plan, both measured from the start of construction
(module imports excluded: a process pays them once), expansions and nodes, the makespan
beside the greedy baseline's (fewest-tasks rule; with earliest-completion interleaving, and
with the plain witness order) as ratios, and whether the plan passes the mission check
(`plan_problems`); then the bench's online changes on seed 0 (a task, the spec's mission
added, its group removed). `--oracle N` adds the oracle harness: N random small instances
against exhaustive enumeration.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import random
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.planners.allocation.exhaustive import exhaustive_optimum
from ltlswarm.planners.allocation.greedy import greedy_allocation
from ltlswarm.planners.allocation.scenarios import (
    BenchSpec,
    bench_instance,
    bench_spec,
    random_small_instance,
)
from ltlswarm.planners.allocation.search import Allocator
from ltlswarm.planners.allocation.verify import plan_problems
from ltlswarm.planners.subtasks.domain import load_domain


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the allocation benchmark."""
    parser.add_argument("--budget", type=float, default=2.5, help="search budget per case (s)")
    parser.add_argument("--seeds", type=int, default=3, help="paper-sized cases (seeds 0..N-1)")
    parser.add_argument("--oracle", type=int, default=0,
                        help="also run N random small instances against exhaustive search")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument("--domain", default=None,
                        help="domain folder (default: the shipped one; its allocation_bench.toml "
                             "gives the case)")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="measure wall time (default) or this process's CPU time (for "
                             "figures that do not depend on other load on the machine)")
    parser.add_argument("--log-level", default="warning",
                        help="structlog level on stderr (default warning)")


def _paper_case(spec: BenchSpec, seed: int, budget: float, clock: Callable[[], float]
                ) -> dict[str, Any]:
    instance = bench_instance(spec, seed)
    started = clock()
    allocator = Allocator(instance, clock=clock)
    built = clock() - started
    result = allocator.solve(budget=budget)
    stats = result.stats
    greedy = greedy_allocation(instance, allocator.sync)
    witness = greedy_allocation(instance, allocator.sync, ordering="witness")
    problems = plan_problems(instance, result, allocator.sync) if result.feasible else ["no plan"]
    return {
        "seed": seed, "tasks": len(instance.tasks), "groups": len(instance.groups),
        "missions": len(instance.missions), "status": result.status,
        "build_s": built,
        "first_feasible_s": None if stats.first_feasible_s is None
        else built + stats.first_feasible_s,
        "final_s": None if stats.best_found_s is None else built + stats.best_found_s,
        "elapsed_s": built + stats.elapsed_s,
        "expansions": stats.expansions, "nodes": stats.nodes, "improvements": stats.improvements,
        "makespan": result.makespan, "greedy_makespan": greedy.makespan,
        "greedy_witness_makespan": witness.makespan,
        "ratio_vs_greedy": None if not (result.makespan and greedy.makespan)
        else result.makespan / greedy.makespan,
        "monitor_ok": not problems,
    }


def _incremental(spec: BenchSpec, seed: int, budget: float, clock: Callable[[], float]
                 ) -> dict[str, Any]:
    """Time to a new feasible plan after each online change, on the paper-sized case."""
    full = bench_instance(spec, seed)
    allocator = Allocator(replace(full, tasks=full.tasks[:-1]), clock=clock)
    allocator.solve(budget=budget)
    figures: dict[str, Any] = {"seed": seed}
    changes = [
        ("add_task", lambda: allocator.add_task(full.tasks[-1])),
        ("add_mission", lambda: allocator.add_mission(spec.added_mission)),
        ("remove_group", lambda: allocator.remove_group(spec.removed_group)),
    ]
    for name, change in changes:
        started = clock()
        change()
        result = allocator.solve(max_expansions=0)
        figures[f"{name}_s"] = clock() - started
        figures[f"{name}_feasible"] = result.feasible
        allocator.solve(budget=budget)
    return figures


def _oracle(count: int, budget: float) -> dict[str, Any]:
    feasible = optimal = within = infeasible_agree = disagree = monitor_bad = 0
    gaps = []
    greedy_ratios = []
    for seed in range(count):
        instance = random_small_instance(random.Random(seed))
        allocator = Allocator(instance)
        result = allocator.solve(budget=budget)
        oracle = exhaustive_optimum(instance, allocator.sync)
        if oracle.makespan is None:
            infeasible_agree += result.status == "infeasible"
            disagree += result.status != "infeasible"
            continue
        feasible += 1
        if not result.feasible:
            disagree += 1
            continue
        monitor_bad += bool(plan_problems(instance, result, allocator.sync))
        assert result.makespan is not None
        gap = result.makespan / oracle.makespan - 1 if oracle.makespan else 0.0
        gaps.append(gap)
        optimal += gap <= 1e-9
        within += gap <= 0.05
        greedy = greedy_allocation(instance, allocator.sync)
        if greedy.makespan and oracle.makespan:
            greedy_ratios.append(greedy.makespan / oracle.makespan)
    return {"instances": count, "feasible": feasible, "optimal": optimal,
            "within_5_percent": within, "infeasible_agreed": infeasible_agree,
            "verdict_disagreements": disagree, "monitor_failures": monitor_bad,
            "max_gap": max(gaps, default=0.0),
            "greedy_over_optimum_mean": statistics.fmean(greedy_ratios) if greedy_ratios else None}


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def run(args: argparse.Namespace) -> int:
    """Run the cases and print the table."""
    configure_logging(args.log_level)
    if not args.budget >= 0 or args.seeds < 1 or args.oracle < 0:  # `not >=` refuses nan
        print(f"ltlswarm bench allocate: need --budget >= 0 (got {args.budget}), --seeds >= 1 "
              f"(got {args.seeds}) and --oracle >= 0 (got {args.oracle})", file=sys.stderr)
        return 2
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    started = clock()
    importlib.import_module("ltlswarm.planners.ltl")  # paid once per process, not per allocation
    imported = clock() - started
    domain = load_domain(args.domain)
    spec = bench_spec(domain)
    rows = [_paper_case(spec, seed, args.budget, clock) for seed in range(args.seeds)]
    print(f"paper-sized case of {domain.name}: {rows[0]['tasks']} tasks, {rows[0]['groups']} "
          f"groups, {rows[0]['missions']} missions; budget {args.budget} s "
          f"({args.clock} clock; load average {os.getloadavg()[0]:.1f}; importing "
          f"ltlswarm.planners.ltl once: {imported:.3f} s, not counted below)")
    print(f"{'seed':>4} {'status':>9} {'setup s':>8} {'first s':>8} {'final s':>8} "
          f"{'exp':>6} {'nodes':>7} {'makespan':>9} {'greedy':>8} {'ratio':>6} "
          f"{'greedy(w)':>9} {'checked':>7}")
    for row in rows:
        print(f"{row['seed']:>4} {row['status']:>9} {_fmt(row['build_s']):>8} "
              f"{_fmt(row['first_feasible_s']):>8} {_fmt(row['final_s']):>8} "
              f"{row['expansions']:>6} {row['nodes']:>7} {_fmt(row['makespan'], 1):>9} "
              f"{_fmt(row['greedy_makespan'], 1):>8} {_fmt(row['ratio_vs_greedy']):>6} "
              f"{_fmt(row['greedy_witness_makespan'], 1):>9} "
              f"{'ok' if row['monitor_ok'] else 'FAIL':>7}")
    changes = _incremental(spec, 0, min(args.budget, 1.0), clock)
    print("online changes (seed 0; change + first feasible plan, s): " + ", ".join(
        f"{name} {changes[name + '_s']:.3f}{'' if changes[name + '_feasible'] else ' (none)'}"
        for name in ("add_task", "add_mission", "remove_group")))
    ratios = [r["ratio_vs_greedy"] for r in rows if r["ratio_vs_greedy"]]
    if ratios:
        print(f"mean makespan ratio search/greedy: {statistics.fmean(ratios):.3f}")
    report: dict[str, Any] = {"clock": args.clock, "load_average": os.getloadavg()[0],
                              "import_s": imported,
                              "paper_cases": rows, "incremental": changes}
    if args.oracle:
        summary = _oracle(args.oracle, max(args.budget, 5.0))
        report["oracle"] = summary
        print(f"oracle harness: {summary['instances']} random instances, "
              f"{summary['feasible']} feasible: optimal {summary['optimal']}, within 5% "
              f"{summary['within_5_percent']}, max gap {summary['max_gap']:.4f}; infeasible "
              f"agreed {summary['infeasible_agreed']}, disagreements "
              f"{summary['verdict_disagreements']}, plans failing the check "
              f"{summary['monitor_failures']}; greedy/optimum mean "
              f"{_fmt(summary['greedy_over_optimum_mean'])}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    ok = all(r["monitor_ok"] for r in rows)
    return 0 if ok else 1
