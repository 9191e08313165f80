"""`ltlswarm demo`: a scenario's mission (default: the chemical plant's) in one process.

Builds every actor with the one builder (`actors.deploy`): world, cloud, one edge per group,
every robot, operator, recorder, on one loopback peer session (multicast scouting off; with
`--lockstep` on an in-memory bus in virtual time instead), runs the scenario's mission
at `--speedup`, applies the scenario's `[faults]`, shows a progress bar on stderr and writes
report.json, the PNGs and report.html into `--report`. Exit 0 when the run reached its end
and the report was written; 1 when actors crashed for good or no report could be written; 2
on bad arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import faulthandler
import json
import sys
import time
from pathlib import Path
from typing import Any

from ltlswarm.actors.deploy.builder import SCENARIOS, MissionSetup

DIFFICULTIES = ("easy", "medium", "hard")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--difficulty", choices=DIFFICULTIES, default="hard")
    parser.add_argument("--scenario", help="scenario TOML (default: plant_<difficulty>.toml)")
    parser.add_argument("--swarm", help="swarm TOML (default: the scenario's)")
    parser.add_argument("--domain", help="domain folder: skills, robot types, task types, "
                        "plans, missions (default: the scenario's, else the chemical plant)")
    parser.add_argument("--report", default="out", help="directory for report.json, PNGs, HTML")
    parser.add_argument(
        "--speedup", type=float, help="simulated s per wall s (default: the scenario's, 12)"
    )
    parser.add_argument("--seed", type=int, help="world seed (default: the scenario's)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: scenario)")
    parser.add_argument("--llm-endpoint", help="LLM endpoint for subtask generation")
    parser.add_argument("--llm-model", help="LLM model name")
    parser.add_argument(
        "--faults", choices=("on", "off"), default="on", help="apply the scenario's [faults]"
    )
    parser.add_argument(
        "--operator",
        choices=("scripted", "absent"),
        default="scripted",
        help="scripted operator of the scenario, or nobody answers",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="run on virtual time over an in-memory bus: as fast as the CPUs allow, the "
        "same events whatever the machine's load (nothing to watch with zenoh tools)",
    )
    parser.add_argument(
        "--listen-port", type=int, default=7447,
        help="loopback TCP port the demo's Zenoh peer listens on, for `ltlswarm mission`, "
        "`watch` and `operator` (default 7447; 0: any free port; not with --lockstep)")
    parser.add_argument("--log-level", default="error", help="JSON log level on stderr")


def run(args: argparse.Namespace) -> int:
    from ltlswarm.actors.runtime.logs import configure_logging

    configure_logging(args.log_level)
    scenario = Path(args.scenario) if args.scenario else SCENARIOS / f"plant_{args.difficulty}.toml"
    if args.speedup is not None and not args.speedup > 0:
        print("demo: --speedup must be > 0", file=sys.stderr)
        return 2
    try:
        setup = MissionSetup.load(
            scenario,
            swarm_path=args.swarm,
            speedup=args.speedup,
            seed=args.seed,
            llm_endpoint=args.llm_endpoint,
            llm_model=args.llm_model,
            duration_s=args.duration,
            operator_policy=args.operator,
            domain_path=args.domain,
        )
    except (ValueError, OSError) as error:
        print(f"demo: {error}", file=sys.stderr)
        return 2
    out = Path(args.report)
    out.mkdir(parents=True, exist_ok=True)
    if not 0 <= args.listen_port <= 65535:
        print("demo: --listen-port must be 0..65535", file=sys.stderr)
        return 2
    work = main(setup, out, faults=args.faults == "on", quiet=args.quiet, lockstep=args.lockstep,
                listen_port=args.listen_port)
    if args.lockstep:
        from ltlswarm.actors.runtime.timebase import run_virtual

        return run_virtual(work)
    return asyncio.run(work)


async def main(
    setup: MissionSetup, out: Path, *, faults: bool = True, quiet: bool = False, stream: Any = None,
    lockstep: bool = False, listen_port: int | None = None,
) -> int:
    """Run the mission; write the report into `out`; return the exit status.

    `lockstep`: on the in-memory bus (call it on a `VirtualTimeLoop`: `run_virtual`).
    `listen_port`: the Zenoh peer also listens on tcp/127.0.0.1:<port> (tools attach)."""
    from ltlswarm.actors.deploy.builder import clear_run
    from ltlswarm.actors.deploy.run import MissionRun
    from ltlswarm.actors.recorder.observer import MissionObserver, finish_report
    from ltlswarm.actors.runtime.bus import BusOpenError, ZenohBus
    from ltlswarm.actors.runtime.bus_types import Bus, loopback_peer
    from ltlswarm.actors.runtime.memory import MemoryBus
    from ltlswarm.actors.runtime.timebase import monotonic, wall_time

    stream = stream or sys.stderr
    try:
        bus: Bus = MemoryBus() if lockstep else await ZenohBus.open(loopback_peer(listen_port))
    except BusOpenError as error:
        print(f"demo: {error} (another run on this port? pass --listen-port N, 0 for any)",
              file=stream)
        return 2
    wall_started = time.monotonic()
    clear_run(out)
    observer = MissionObserver(bus, setup)
    setup.restart_clock(wall_time() + 0.5)
    # Watchdog: a run whose event loop stops (it was seen once, under heavy load) must not
    # hang forever. Past three times its expected wall time plus two minutes, print every
    # thread's stack and exit 1; a C thread does it, so it works even if Python is stuck.
    expected_wall = setup.duration_s / max(setup.clock.speedup, 1e-9)
    if not lockstep:
        faulthandler.dump_traceback_later(3 * expected_wall + 120.0, exit=True)
    run = MissionRun(setup, bus, out)
    stop = asyncio.Event()
    status = 0
    summary: dict[str, Any] = {}
    try:
        run.start()
        fault_task = asyncio.ensure_future(run.run_faults(stop)) if faults else None
        last_line = -1.0
        while setup.clock.now(wall_time()) < setup.duration_s:
            if not quiet and monotonic() - last_line >= 0.5:
                last_line = monotonic()
                print("\r" + observer.line(setup.clock.now(wall_time())), end="", file=stream,
                      flush=True)
            await asyncio.sleep(0.5)
        stop.set()
        if fault_task is not None:
            await fault_task
        world: Any = run.actor("world")
        snapshot = world.snapshot() if world is not None else setup.world.snapshot()
        summary = await finish_report(run, observer, out, snapshot)
    finally:
        if not lockstep:  # a shutdown that hangs says where, then exits 1 instead of hanging
            faulthandler.dump_traceback_later(90.0, exit=True)
        try:
            await asyncio.wait_for(run.stop(), 30.0)
        except TimeoutError:
            stuck = sorted(i for i in run.factories if run.supervisor.running(i))
            print(f"demo: actors still running after 30 s: {stuck}", file=stream)
        observer.close()
        await bus.close()
        faulthandler.cancel_dump_traceback_later()
    if not quiet:
        print("\r" + observer.line(setup.duration_s), file=stream, flush=True)
    summary["wall_s"] = round(time.monotonic() - wall_started, 1)
    (out / "run_summary.json").write_text(json.dumps(summary, indent=2))
    print(_summary_text(summary, run, out), file=stream, flush=True)
    if any(f.gave_up for f in run.supervisor.failures) or not (out / "report.json").exists():
        status = 1
    return status


def _summary_text(summary: dict[str, Any], run: Any, out: Path) -> str:
    lines = [
        f"demo: {summary.get('scenario')}: tasks found {summary.get('found')}, completed "
        f"{summary.get('completed')} ({100 * summary.get('success_rate', 0.0):.1f}%), failed "
        f"{summary.get('failed')}, LTL violations {summary.get('violations')}, "
        f"wall {summary.get('wall_s')} s",
        f"demo: events {summary.get('events')}",
    ]
    if delivery := summary.get("delivery"):
        lines.append(
            f"demo: delivery queued {delivery.get('queued', 0)}, resent "
            f"{delivery.get('resent', 0)}, duplicates dropped "
            f"{delivery.get('duplicates_dropped', 0)}, dropped by links "
            f"{delivery.get('dropped_by_link', 0)}, pending at end {delivery.get('pending', 0)}, "
            f"max latency {delivery.get('max_latency_s', 0.0)} s"
        )
    lines += [f"demo: fault {line}" for line in run.faults_done]
    lines += [f"demo: actor failure {f.actor_id}: {f.error}" for f in run.supervisor.failures]
    lines.append(f"demo: report in {out}/report.json and {out}/report.html")
    return "\n".join(lines)
