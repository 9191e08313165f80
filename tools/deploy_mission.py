"""What `ltlswarm deploy` does with a config: router + the processes of `actors.deploy.process`.

`run_mission(args, deployment_class, wait_for_port)` is called by `ltlswarm.tools.deploy_cmd` for a
config with a `[mission]` table. It reads the config (command-line overrides win), starts
the router, then `ltlswarm actor --deploy CONFIG --id NAME` for every process name, all
with one `--clock-start` (launch time + `startup_s`), waits until the recorder process exits
(it does so once report.json is written at the mission's end), a stop signal, `--duration`
wall seconds, or the router dying; then stops every child (SIGTERM, then SIGKILL after
`--grace`, then the whole process group) and prints the run summary.

Across machines: `--only NAMES` starts just those processes here (the router only if
named; `robots-gN` with its group's vehicle simulators), all machines given the same
`--clock-start`; a machine without the recorder stops its children `END_GRACE_S` after the
mission's simulated end.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from ltlswarm.actors.deploy.builder import clear_run
from ltlswarm.actors.deploy.config import ConfigError, load_deploy, with_overrides
from ltlswarm.actors.deploy.process import (
    SUMMARY,
    load_setup,
    process_names,
    simulated_vehicles,
)
from ltlswarm.tools.stop_signals import record_stop_signals

END_GRACE_S = 30.0  # wall s after the mission's end before a machine without the recorder stops


def selected(names: list[str], only: str | None) -> list[str]:
    """The processes `--only` names, in start order ('router' included if named); all of
    `names` plus the router when `only` is None. ValueError naming unknown processes."""
    every = ["router", *names]
    if only is None:
        return every
    wanted = [n.strip() for n in only.split(",") if n.strip()]
    unknown = sorted(set(wanted) - set(every))
    if unknown or not wanted:
        raise ValueError(
            f"--only: unknown process(es) {', '.join(unknown) or '(none given)'}; "
            f"known: {', '.join(every)}"
        )
    return [n for n in every if n in wanted]


def run_mission(args: argparse.Namespace, deployment_class: Any, wait_for_port: Any) -> int:
    """Deploy the mission of `args.config`; exit 0 when the report was written."""
    try:
        deploy = with_overrides(
            load_deploy(args.config),
            report=Path(args.report).resolve() if args.report else None,
            duration_s=args.mission_duration,
            speedup=args.speedup,
            seed=args.seed,
            startup_s=args.startup,
        )
        setup = load_setup(deploy, time.time())
        chosen = selected(process_names(setup), getattr(args, "only", None))
        names = [n for n in chosen if n != "router"]
        if deploy.faults:
            from ltlswarm.actors.deploy.faults import fault_schedule

            # a bad [faults] table is refused here (link faults read the swarm from the run)
            fault_schedule(setup.faults, SimpleNamespace(setup=setup))
        vehicles = []
        if deploy.vehicles == "simulated":
            hosted = {n.removeprefix("robots-") for n in names if n.startswith("robots-")}
            groups = {r.robot_id: r.group for r in setup.roster.robots}
            vehicles = [v for v in simulated_vehicles(setup, deploy)
                        if groups[v.robot_id] in hosted]
    except (ConfigError, ValueError, OSError) as error:
        print(f"deploy: {error}", file=sys.stderr)
        return 2
    deploy.report.mkdir(parents=True, exist_ok=True)
    stale = [deploy.report / n for n in (SUMMARY, "report.json", "faults.txt")]
    for path in stale:
        path.unlink(missing_ok=True)
    clear_run(deploy.report)
    stop_requested, restore_signals = record_stop_signals()
    log_dir = Path(args.log_dir) if args.log_dir else None
    deployment = deployment_class(log_dir, args.log_level)
    launched = time.monotonic()
    given_start = getattr(args, "clock_start", None)
    clock_start = given_start if given_start is not None else time.time() + deploy.startup_s
    mission_end = clock_start + setup.duration_s / setup.clock.speedup + END_GRACE_S
    status = 1
    recorder_done: bool | None = None  # None: never started
    try:
        router = None
        if deploy.start_router and "router" in chosen:
            router = deployment.start("router", ["router", "--listen", deploy.router])
        if not wait_for_port(deploy.router, 15.0, router):
            print(f"deploy: no router answers on {deploy.router}", file=sys.stderr)
            return 2
        common = [
            "--deploy", str(Path(args.config).resolve()), "--connect", deploy.router,
            "--clock-start", repr(clock_start), "--report", str(deploy.report),
            "--speedup", repr(deploy.speedup),
        ]
        if deploy.duration_s is not None:
            common += ["--duration", repr(deploy.duration_s)]
        if deploy.seed is not None:
            common += ["--seed", str(deploy.seed)]
        for vehicle in vehicles:
            deployment.start(f"sim-{vehicle.robot_id}", list(vehicle.argv))
        recorder = None
        recorder_done = False
        for name in names:
            child = deployment.start(name, ["actor", "--id", name, *common])
            if name == "recorder":
                recorder = child
        print(
            f"deploy: bring a process back with: ltlswarm actor --id NAME {shlex.join(common)}",
            flush=True,
        )
        print(
            f"deploy: {len(names)} mission processes and {len(vehicles)} simulated vehicles "
            f"through {deploy.router}; simulated time 0 in {deploy.startup_s:g} s, "
            f"speed-up {deploy.speedup:g}; run dir {deploy.report}",
            flush=True,
        )
        while not stop_requested:
            if args.duration and time.monotonic() - launched >= args.duration:
                break
            deployment.report_exits()
            if recorder is not None and recorder.process.poll() is not None:
                status = 0 if recorder.process.returncode == 0 else 1
                recorder_done = True
                break
            if recorder is None and time.time() >= mission_end:
                print("deploy: the mission has ended (its recorder runs elsewhere)", flush=True)
                status, recorder_done = 0, None
                break
            if router is not None and router.process.poll() is not None:
                print("deploy: the router exited; stopping", file=sys.stderr)
                break
            time.sleep(0.1)
    finally:
        deployment.stop(args.grace)
        restore_signals()
    summary_path = deploy.report / SUMMARY
    if recorder_done is False:
        print("deploy: stopped before the mission's end; no report written", flush=True)
    if status == 0 and summary_path.exists():
        summary = json.loads(summary_path.read_text())  # counts as of the mission's end
        summary["deploy_wall_s"] = round(time.monotonic() - launched, 1)
        summary_path.write_text(json.dumps(summary, indent=2))
        print(_summary_text(summary, deploy.report), flush=True)
    print("deploy: stopped", flush=True)
    return status


def _summary_text(summary: dict[str, Any], run_dir: Path) -> str:
    return "\n".join(
        [
            f"deploy: {summary.get('scenario')}: tasks found {summary.get('found')}, completed "
            f"{summary.get('completed')} ({100 * summary.get('success_rate', 0.0):.1f}%), "
            f"failed {summary.get('failed')}, LTL violations {summary.get('violations')}, "
            f"mission wall {summary.get('wall_s')} s, total wall {summary.get('deploy_wall_s')} s",
            f"deploy: events {summary.get('events')}",
            f"deploy: report in {run_dir}/report.json and {run_dir}/report.html",
        ]
    )
