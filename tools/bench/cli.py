"""`ltlswarm bench NAME`: dispatch to one benchmark module in tools/bench/.

Each benchmark module defines `add_arguments(parser)` and `run(args) -> int`, and prints
its table (and writes JSON with --json) with every figure beside a baseline measured in
the same run.
"""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS: dict[str, tuple[str, str]] = {
    "bus": ("bus", "actor request/reply latency and publish rate vs plain zenoh"),
    "ltl": ("ltl", "automaton sizes and translation times vs Debian's lbt"),
    "monitor": ("monitor", "declared missions' live verdicts per event vs re-running them"),
    "allocate": ("allocate", "tree-search allocation vs the greedy baseline"),
    "llm": ("llm", "scheme validity and stage times of an LLM endpoint (Table 1)"),
    "assign": ("assign", "CP-SAT assignment vs the paper's literal MILP"),
    "mission": ("mission", "whole demo missions beside the paper's figures (S4)"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    names = ", ".join(f"{name} ({help_})" for name, (_, help_) in BENCHMARKS.items())
    parser.add_argument("benchmark", choices=sorted(BENCHMARKS), help=f"one of: {names}")
    parser.add_argument("options", nargs=argparse.REMAINDER, help="the benchmark's own options")


def run(args: argparse.Namespace) -> int:
    module_name, help_ = BENCHMARKS[args.benchmark]
    module = importlib.import_module(f"ltlswarm.tools.bench.{module_name}")
    parser = argparse.ArgumentParser(prog=f"ltlswarm bench {args.benchmark}", description=help_)
    module.add_arguments(parser)
    return int(module.run(parser.parse_args(args.options)) or 0)
