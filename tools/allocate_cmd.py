"""`ltlswarm allocate INSTANCE.json [--budget SECONDS] [--json]`: allocate tasks to groups.

Reads an allocation instance (format: README section "allocation"), runs the automaton-
guided tree search for at most `--budget` seconds and prints each group's ordered tasks
with start and end times, or the explanation when the instance is infeasible. `--json`
prints the result document instead. Exit status: 0 with a plan, 1 when infeasible or no
plan was found in the budget, 2 for a malformed instance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.planners.allocation.instance import InstanceError, load_instance
from ltlswarm.planners.allocation.result import AllocationResult
from ltlswarm.planners.allocation.search import Allocator


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Command-line options of `ltlswarm allocate`."""
    parser.add_argument("instance", help="instance JSON file ('-' reads standard input)")
    parser.add_argument("--budget", type=float, default=2.0,
                        help="search time budget in seconds (default 2)")
    parser.add_argument("--max-expansions", type=int, default=None,
                        help="stop after this many node expansions")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--log-level", default="warning",
                        help="structlog level on stderr (default warning)")


def _text(result: AllocationResult) -> str:
    lines = [f"status: {result.status}"]
    if result.makespan is not None:
        lines.append(f"makespan: {result.makespan:.1f} s   objective (chi): "
                     f"{result.objective:.2f}")
    for plan in result.groups:
        lines.append(f"group {plan.group_id}: {len(plan.tasks)} task(s), ends "
                     f"{plan.end:.1f} s")
        for item in plan.tasks:
            lines.append(f"  {item.task_id:<16} start {item.start:8.1f}  end {item.end:8.1f}"
                         f"  (travel {item.travel:.1f})")
    if result.trace:
        lines.append("completion order: " + " ".join(result.trace))
    for verdict in result.missions:
        state = "satisfied" if verdict.satisfied else f"distance {verdict.distance}"
        lines.append(f"mission {verdict.mission_id}: {state}")
    for explanation in result.explanations:
        lines.append(f"infeasible [{explanation.kind}] {explanation.message}")
    stats = result.stats
    first = "-" if stats.first_feasible_s is None else f"{stats.first_feasible_s:.3f} s"
    lines.append(f"search: {stats.expansions} expansions, {stats.nodes} nodes, first plan "
                 f"{first}, {stats.elapsed_s:.2f} s in all"
                 f"{' (frontier exhausted)' if stats.exhausted else ''}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Load, solve, print."""
    configure_logging(args.log_level)
    try:
        text = sys.stdin.read() if args.instance == "-" else Path(args.instance).read_text()
    except OSError as error:
        print(f"ltlswarm allocate: cannot read {args.instance}: {error.strerror}",
              file=sys.stderr)
        return 2
    try:
        instance = load_instance(text)
    except InstanceError as error:
        print(f"ltlswarm allocate: invalid instance: {error}", file=sys.stderr)
        return 2
    if args.budget is not None and not args.budget >= 0:  # also refuses nan
        print(f"ltlswarm allocate: --budget must be a number >= 0, got {args.budget}",
              file=sys.stderr)
        return 2
    if args.max_expansions is not None and args.max_expansions < 0:
        print(f"ltlswarm allocate: --max-expansions must be >= 0, got {args.max_expansions}",
              file=sys.stderr)
        return 2
    result = Allocator(instance).solve(budget=args.budget, max_expansions=args.max_expansions)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    else:
        print(_text(result))
    return 0 if result.feasible else 1
