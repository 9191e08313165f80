"""`ltlswarm assign INSTANCE.json [--seconds S] [--json]`: solve one assignment instance.

Reads the instance JSON (docs/assignment.md), solves it with the CP-SAT model (or the
paper's literal MILP with --solver milp), checks the answer with the independent checker,
and prints a table or, with --json, the result object. Exit status: 0 when something was
dispatched (or there was nothing to do), 1 when nothing could be dispatched, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.planners.assignment.checker import check
from ltlswarm.planners.assignment.instance import InstanceError, parse_instance


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("instance", help="instance JSON file ('-' reads stdin)")
    parser.add_argument("--seconds", type=float, default=10.0, help="solve time bound")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--solver", choices=("cpsat", "milp"), default="cpsat",
                        help="cpsat (ours) or milp (the paper's S18-S27 via SCIP)")
    parser.add_argument("--workers", type=int, default=2, help="CP-SAT worker threads")
    parser.add_argument("--seed", type=int, default=0, help="CP-SAT random seed")
    parser.add_argument("--log-level", default="warning", help="JSON logs to stderr at this level")


def _option_problem(args: argparse.Namespace) -> str | None:
    """What is wrong with the numeric options (None: nothing)."""
    if not args.seconds >= 0:  # also refuses nan
        return f"--seconds must be a number >= 0, got {args.seconds}"
    if args.workers < 0:
        return f"--workers must be >= 0 (0: CP-SAT's default), got {args.workers}"
    return None


def run(args: argparse.Namespace) -> int:
    configure_logging(args.log_level)
    problem = _option_problem(args)
    if problem is not None:
        print(f"ltlswarm assign: {problem}", file=sys.stderr)
        return 2
    try:
        text = sys.stdin.read() if args.instance == "-" else Path(args.instance).read_text()
        raw = json.loads(text)
        instance = parse_instance(raw)
    except OSError as error:
        print(f"ltlswarm assign: cannot read {args.instance}: {error}", file=sys.stderr)
        return 2
    except json.JSONDecodeError as error:
        print(f"ltlswarm assign: {args.instance} is not JSON: {error}", file=sys.stderr)
        return 2
    except InstanceError as error:
        print(f"ltlswarm assign: invalid instance: {error}", file=sys.stderr)
        return 2
    if args.solver == "milp":
        from ltlswarm.planners.assignment.milp_literal import solve_literal

        result = solve_literal(instance, seconds=args.seconds)
    else:
        from ltlswarm.planners.assignment.cpsat_model import solve

        result = solve(instance, seconds=args.seconds, workers=args.workers, seed=args.seed)
    payload = result.to_json()
    problems = check(raw, payload)
    if args.json:
        print(json.dumps({**payload, "check": problems}, indent=2))
    else:
        _print_table(payload, problems)
    return 1 if payload["status"] == "infeasible" and instance.subtasks else 0


def _print_table(payload: dict, problems: list[str]) -> None:
    proof = "proven" if payload["proven"] else "not proven"
    print(f"status {payload['status']} ({proof}), makespan {payload['makespan']:.1f} s, "
          f"{payload['solver']} in {payload['solve_seconds']:.3f} s")
    if payload["schedule"]:
        width = max(len(e["subtask"]) for e in payload["schedule"])
        print(f"\n  {'subtask':<{width}}  {'start':>8}  {'end':>8}  robots")
        for entry in payload["schedule"]:
            print(f"  {entry['subtask']:<{width}}  {entry['start']:8.1f}  {entry['end']:8.1f}  "
                  f"{', '.join(entry['robots'])}")
    if payload["unassigned"]:
        print("\nunassigned:")
        for entry in payload["unassigned"]:
            print(f"  {entry['subtask']}: {entry['reason']}")
    print("\ncheck: " + ("valid" if not problems else "; ".join(problems)))
