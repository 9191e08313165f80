"""`ltlswarm bench mission`: the whole mission, run again and again, beside the paper's figures.

Runs `ltlswarm demo` as a fresh subprocess per run (difficulty x run; `--seed-step` moves the
world seed between runs, 0 keeps the scenario's), reads each run's `report.json` and prints,
per difficulty: tasks found / completed, success rate (mean ± sd over the runs), subtasks,
LTL violations, operator interactions per task, events by kind, module invocations (the
paper's table S4 columns where a module of ours matches one of theirs) and wall time.

The baseline measured in the same run is the mission with nobody answering the operator
requests (`--baseline absent`, the safe defaults apply at each deadline: the paper's
"without human verification" ablation); `--baseline none` skips it. The paper's figures are
quoted from its text (success 96 ± 0.9 % in the comparison study; 41 tasks, 155 subtasks in
the 11-minute hard mission; table S4 module invocations); they are the paper's, measured on
its simulator, not ours — the table shows ours beside them, never in their place.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# The paper's figures (quoted, not measured here): table S4 and the main text.
PAPER_SUCCESS = (0.96, 0.009)  # mean, sd — comparison study (Fig. 1C(i))
PAPER_HARD_TASKS, PAPER_HARD_SUBTASKS = 41, 155
PAPER_S4 = {  # difficulty -> column -> invocations
    "easy": {
        "task_comprehension": 1,
        "data_management": 42,
        "detection": 34,
        "context_analysis": 15,
        "task_reasoning": 8,
        "subtask_scheduling": 40,
    },
    "medium": {
        "task_comprehension": 11,
        "data_management": 53,
        "detection": 45,
        "context_analysis": 18,
        "task_reasoning": 15,
        "subtask_scheduling": 49,
    },
    "hard": {
        "task_comprehension": 15,
        "data_management": 66,
        "detection": 60,
        "context_analysis": 27,
        "task_reasoning": 25,
        "subtask_scheduling": 60,
    },
}
# our module names for the paper's S4 columns (the paper's "task coordination" has no
# single counterpart here and is left out)
OUR_MODULE = {
    "task_comprehension": "task_comprehension",
    "data_management": "data_management",
    "detection": "detection",
    "context_analysis": "context_analysis",
    "task_reasoning": "task_reasoning",
    "subtask_scheduling": "subtask_assignment",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--difficulty",
        default="easy,medium,hard",
        help="comma-separated difficulties (default: easy,medium,hard)",
    )
    parser.add_argument("--runs", type=int, default=2, help="runs per difficulty (default 2)")
    parser.add_argument(
        "--seed-step",
        type=int,
        default=0,
        help="add run_index * STEP to the scenario's seed (default 0: same world)",
    )
    parser.add_argument("--speedup", type=float, help="simulated s per wall s (default: scenario)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: scenario)")
    parser.add_argument(
        "--baseline",
        choices=("absent", "none"),
        default="absent",
        help="also run each difficulty once with nobody answering (default)",
    )
    parser.add_argument("--out", help="keep the run directories here (default: a temp dir)")
    parser.add_argument("--json", help="write the results as JSON to this file")


def run(args: argparse.Namespace) -> int:
    difficulties = [d.strip() for d in args.difficulty.split(",") if d.strip()]
    unknown = [d for d in difficulties if d not in PAPER_S4]
    if unknown or args.runs < 1:
        print(f"bench mission: bad --difficulty {unknown} or --runs {args.runs}", file=sys.stderr)
        return 2
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ltlswarm-bench-"))
    results: dict[str, Any] = {}
    for difficulty in difficulties:
        runs = [_one_run(args, difficulty, i, root, "scripted") for i in range(args.runs)]
        baseline = (
            [_one_run(args, difficulty, 0, root, "absent")] if args.baseline == "absent" else []
        )
        results[difficulty] = {"runs": runs, "baseline_absent": baseline}
        _print_difficulty(difficulty, runs, baseline)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    failed = [r for d in results.values() for r in d["runs"] + d["baseline_absent"] if r["exit"]]
    return 1 if failed else 0


def _one_run(
    args: argparse.Namespace, difficulty: str, index: int, root: Path, operator: str
) -> dict[str, Any]:
    out = root / f"{difficulty}-{operator}-{index}"
    argv = [
        sys.executable,
        "-m",
        "ltlswarm.tools.cli",
        "demo",
        "--difficulty",
        difficulty,
        "--quiet",
        "--report",
        str(out),
        "--operator",
        operator,
    ]
    if args.seed_step:
        seed = _scenario_seed(difficulty) + index * args.seed_step
        argv += ["--seed", str(seed)]
    if args.speedup:
        argv += ["--speedup", repr(args.speedup)]
    if args.duration:
        argv += ["--duration", repr(args.duration)]
    started = time.monotonic()
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall = time.monotonic() - started
    report_path = out / "report.json"
    if done.returncode or not report_path.exists():
        tail = (done.stderr or "").strip().splitlines()[-3:]
        print(
            f"bench mission: {difficulty} run {index} exit {done.returncode}: {tail}",
            file=sys.stderr,
        )
        return {"exit": done.returncode or 1, "wall_s": wall, "dir": str(out)}
    return summarise(json.loads(report_path.read_text()), wall, str(out))


def _scenario_seed(difficulty: str) -> int:
    import tomllib

    from ltlswarm.actors.deploy.builder import SCENARIOS

    with open(SCENARIOS / f"plant_{difficulty}.toml", "rb") as handle:
        return int(tomllib.load(handle)["scenario"]["seed"])


def summarise(report: dict[str, Any], wall_s: float, where: str = "") -> dict[str, Any]:
    """The figures of one run's report.json that the table shows."""
    tasks = report.get("tasks", {})
    found = int(tasks.get("found", 0))
    modules = report.get("modules", {})
    return {
        "exit": 0,
        "dir": where,
        "wall_s": round(wall_s, 1),
        "found": found,
        "completed": int(tasks.get("completed", 0)),
        "failed": int(tasks.get("failed", 0)),
        "success_rate": float(tasks.get("success_rate", 0.0)),
        "world_tasks": int(report.get("world", {}).get("tasks_total", 0)),
        "subtasks": int(report.get("subtasks", {}).get("total", 0)),
        "violations": int(report.get("ltl", {}).get("violations", 0)),
        "operator_interactions": int(report.get("operator", {}).get("interactions", 0)),
        "operator_by": dict(report.get("operator", {}).get("by", {})),
        "events": dict(report.get("events", {}).get("by_kind", {})),
        "modules": {name: int(m.get("invocations", 0)) for name, m in modules.items()},
    }


def _mean_sd(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def _print_difficulty(difficulty: str, runs: list[dict[str, Any]], base: list[dict]) -> None:
    ok = [r for r in runs if not r["exit"]]
    print(f"\n== {difficulty}: {len(ok)} of {len(runs)} runs finished ==")
    if not ok:
        return
    rate, sd = _mean_sd([r["success_rate"] for r in ok])
    per_task = [r["operator_interactions"] / max(r["found"], 1) for r in ok]
    rows = [
        (
            "tasks found / in world",
            " ".join(f"{r['found']}/{r['world_tasks']}" for r in ok),
            f"{PAPER_HARD_TASKS} (hard)" if difficulty == "hard" else "-",
        ),
        ("tasks completed", " ".join(str(r["completed"]) for r in ok), "-"),
        (
            "success rate",
            f"{100 * rate:.1f} ± {100 * sd:.1f} %",
            f"{100 * PAPER_SUCCESS[0]:.0f} ± {100 * PAPER_SUCCESS[1]:.1f} %",
        ),
        (
            "subtasks",
            " ".join(str(r["subtasks"]) for r in ok),
            f"{PAPER_HARD_SUBTASKS} (hard)" if difficulty == "hard" else "-",
        ),
        ("LTL violations", " ".join(str(r["violations"]) for r in ok), "0"),
        ("operator interactions / task", " ".join(f"{x:.2f}" for x in per_task), "-"),
        ("wall s", " ".join(f"{r['wall_s']:.0f}" for r in ok), "-"),
    ]
    for column, ours in OUR_MODULE.items():
        counts = " ".join(str(r["modules"].get(ours, 0)) for r in ok)
        rows.append((f"S4 {column} ({ours})", counts, str(PAPER_S4[difficulty][column])))
    kinds = sorted({k for r in ok for k in r["events"]})
    for kind in kinds:
        rows.append((f"events {kind}", " ".join(str(r["events"].get(kind, 0)) for r in ok), "-"))
    width = max(len(r[0]) for r in rows)
    print(f"{'figure':<{width}}  {'ours (per run)':<28}  paper")
    for name, ours, paper in rows:
        print(f"{name:<{width}}  {ours:<28}  {paper}")
    for b in base:
        if b["exit"]:
            print(f"baseline (operator absent): exit {b['exit']}")
            continue
        ratio = rate / b["success_rate"] if b["success_rate"] else float("inf")
        print(
            f"baseline (operator absent): {b['completed']}/{b['found']} "
            f"({100 * b['success_rate']:.1f} %), violations {b['violations']}; "
            f"success ratio scripted/absent {ratio:.3f}"
        )
