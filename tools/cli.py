"""The `ltlswarm` command line: one entry point, one module per command.

Each command lives in its own module under `tools/` that defines
`add_arguments(parser: argparse.ArgumentParser) -> None` and `run(args) -> int`.
Modules are imported only when their command runs, so `ltlswarm ltl ...` never pays
for torch or OR-Tools imports it does not use.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("demo_cmd", "run a scenario's mission in one process and write a report"),
    "swarm": ("swarm_cmd", "start cloud, edges and robots in one process (peer sessions)"),
    "deploy": ("deploy_cmd", "start every actor of a deployment config as its own process"),
    "router": ("router_cmd", "run an embedded Zenoh router (zenoh-python in router mode)"),
    "actor": ("actor_cmd", "run one actor process (used by deploy)"),
    "watch": ("watch_cmd", "print decoded messages on a key expression, one JSON line each"),
    "operator": ("operator_cmd", "answer operator requests of a group from the terminal"),
    "mission": ("mission_cmd", "submit, withdraw or list the declared missions of a running swarm"),
    "ltl": ("ltl_cmd", "parse, translate, decompose and query LTL formulas"),
    "allocate": ("allocate_cmd", "allocate tasks to robot groups (automaton-guided search)"),
    "subtasks": ("subtasks_cmd", "generate candidate subtask schemes for a task"),
    "assign": ("assign_cmd", "assign subtasks to robots (CP-SAT scheduling model)"),
    "sitl": ("sitl_cmd", "run a simulated MAVLink vehicle (ArduPilot-SITL-like)"),
    "quadruped-sim": ("quadruped_sim_cmd", "run a simulated quadruped behind the TCP bridge"),
    "bench": ("bench.cli", "benchmarks, each beside a baseline (ltlswarm bench --help)"),
}


def _usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = ["usage: ltlswarm COMMAND [options]   (ltlswarm COMMAND --help for details)", ""]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch `ltlswarm COMMAND ...` to the command's module."""
    if argv is None:  # a process of its own (a child of deploy, maybe)
        from ltlswarm.tools.stop_signals import die_with_parent_if_asked

        die_with_parent_if_asked()
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in {"-h", "--help", "help"}:
        print(_usage())
        return 0
    name = args[0]
    if name not in COMMANDS:
        print(f"ltlswarm: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    module_name, help_ = COMMANDS[name]
    module = importlib.import_module(f"ltlswarm.tools.{module_name}")
    parser = argparse.ArgumentParser(prog=f"ltlswarm {name}", description=help_)
    module.add_arguments(parser)
    parsed = parser.parse_args(args[1:])
    try:
        return int(module.run(parsed) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
