"""`ltlswarm bench ltl`: our translator beside Debian's lbt, in the same run.

Formula sets: the 300 seeded random formulas and the 55 Dwyer pattern formulas of the
oracle test, and the 8 conjuncts of the paper's S1. For each formula both translators
run (ours in process, lbt as a subprocess: its time includes process start-up, which
the table states); we report total states, edges and time per set and the ratios
ours/lbt (lower is better for us), plus the median per-formula state ratio. Formulas on
which lbt fails (crash, timeout, state cap) are counted and left out of the ratios.
Finally S1 is parsed, decomposed and translated end to end from cold caches.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from ltlswarm.planners.ltl import MissionAutomata, decompose, parse, translate
from ltlswarm.planners.ltl.examples import paper_example
from ltlswarm.planners.ltl.syntax import Formula
from ltlswarm.planners.ltl.translate import clear_caches
from ltlswarm.tools.lbt_oracle import LbtFailure, run_lbt


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=300, help="random formulas (default 300)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--timeout", type=float, default=10.0, help="lbt timeout per formula")
    parser.add_argument("--json", type=Path, default=None, help="also write results here")


def _formula_sets(count: int, seed: int) -> dict[str, list[Formula]]:
    from ltlswarm.planners.ltl.patterns import DAC_PATTERNS
    from ltlswarm.planners.ltl.random_formulas import random_formulas

    return {
        "random": random_formulas(count, seed=seed),
        "dwyer": [parse(text) for text in DAC_PATTERNS],
        "S1 conjuncts": decompose(paper_example().formula),
    }


def _measure(formulas: list[Formula], timeout: float) -> dict:
    ours = {"states": 0, "edges": 0, "seconds": 0.0}
    lbt = {"states": 0, "edges": 0, "seconds": 0.0}
    ratios: list[float] = []
    failures = 0
    for formula in formulas:
        started = time.perf_counter()
        automaton = translate(formula)
        elapsed = time.perf_counter() - started
        try:
            theirs = run_lbt(formula, timeout=timeout, state_cap=20000)
        except LbtFailure:
            failures += 1
            continue
        ours["states"] += len(automaton.states)
        ours["edges"] += len(automaton.edges)
        ours["seconds"] += elapsed
        lbt["states"] += theirs.state_count
        lbt["edges"] += theirs.edge_count
        lbt["seconds"] += theirs.seconds
        ratios.append(len(automaton.states) / max(theirs.state_count, 1))
    return {
        "formulas": len(formulas), "lbt_failures": failures, "ours": ours, "lbt": lbt,
        "state_ratio": ours["states"] / max(lbt["states"], 1),
        "edge_ratio": ours["edges"] / max(lbt["edges"], 1),
        "time_ratio": ours["seconds"] / max(lbt["seconds"], 1e-9),
        "median_state_ratio": statistics.median(ratios) if ratios else None,
    }


def _s1_end_to_end() -> dict:
    formula = paper_example().formula  # read before the clock starts
    clear_caches()
    started = time.perf_counter()
    mission = MissionAutomata.from_formula(formula)
    seconds = time.perf_counter() - started
    return {"seconds": seconds, "automata": len(mission.automata),
            "states": [len(a.states) for a in mission.automata]}


def run(args: argparse.Namespace) -> int:
    if args.count < 0 or not args.timeout > 0:  # `not >` refuses nan
        print(f"ltlswarm bench ltl: need --count >= 0 (got {args.count}) and --timeout > 0 "
              f"(got {args.timeout})", file=sys.stderr)
        return 2
    try:
        startup = statistics.median(run_lbt(parse("a")).seconds for _ in range(5))
    except LbtFailure as error:
        print(f"ltlswarm bench ltl: {error} (Debian's lbt: tools/bootstrap.sh)", file=sys.stderr)
        return 2
    results = {name: _measure(formulas, args.timeout)
               for name, formulas in _formula_sets(args.count, args.seed).items()}
    end_to_end = _s1_end_to_end()
    header = (f"{'set':<13} {'n':>4} {'lbt fail':>8} {'states ours/lbt':>17} "
              f"{'edges ours/lbt':>17} {'time ms ours/lbt':>19} "
              f"{'state':>6} {'edge':>6} {'time':>6} {'med st':>6}")
    print(header)
    print("-" * len(header))
    for name, r in results.items():
        o, t = r["ours"], r["lbt"]
        median = r["median_state_ratio"]
        print(f"{name:<13} {r['formulas']:>4} {r['lbt_failures']:>8} "
              f"{o['states']:>8}/{t['states']:<8} {o['edges']:>8}/{t['edges']:<8} "
              f"{o['seconds'] * 1e3:>9.1f}/{t['seconds'] * 1e3:<9.1f} "
              f"{r['state_ratio']:>6.3f} {r['edge_ratio']:>6.3f} {r['time_ratio']:>6.3f} "
              f"{median if median is None else round(median, 3)!s:>6}")
    print(f"(ratios are ours/lbt; lbt times include its process start-up, "
          f"{startup * 1e3:.1f} ms per call measured on the formula 'a')")
    print(f"S1 parsed, decomposed and translated end to end (cold caches): "
          f"{end_to_end['seconds'] * 1e3:.1f} ms, {end_to_end['automata']} automata with "
          f"{end_to_end['states']} states")
    if args.json:
        args.json.write_text(json.dumps(
            {"sets": results, "s1": end_to_end, "lbt_startup_seconds": startup}, indent=2))
    return 0


if __name__ == "__main__":
    _parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(_parser)
    sys.exit(run(_parser.parse_args()))
