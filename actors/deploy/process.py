"""One OS process of a deployment (`ltlswarm actor --deploy CONFIG --id NAME`).

A deployment splits the demo's mission into processes that talk only through the Zenoh
router. Every process reads the same deploy config, builds the same `MissionSetup` (one
shared simulated clock from `--clock-start`) and starts only the actors it hosts, with the
builder's factories (`actors.deploy.parts`), so each actor is built exactly as in the demo:

- `world`: the world actor; at the mission's end it writes its ground truth to
  `<run dir>/world_snapshot.json` (the recorder puts it into the report);
- `cloud`, `operator`: one actor each; the cloud's store is `<run dir>/cloud.sqlite`, so a
  cloud process started again by hand (the command deploy prints) resumes the run;
- `edge_<g>`: one process per group's edge;
- `robots-<g>`: every robot of group g (2 cores: forty Python processes would take a
  minute to start); the scenario's `[faults]` run in the process hosting the robot they
  touch (`actors.deploy.spread_faults`);
- `recorder`: the recorder actor and the progress observer; when simulated time reaches
  the mission's end it writes report.json, the PNGs, report.html and run_summary.json into
  the run dir and exits 0 (deploy then stops the others).

Every process builds its setup and opens its session at once, then starts its actors just
before simulated time 0 (`start_lead_s`: recorder, then world, cloud, operator and edges,
robots last). Processes other than the recorder run until SIGINT/SIGTERM.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import sys
from typing import Any

import structlog

from ltlswarm.actors.deploy.builder import MissionSetup
from ltlswarm.actors.deploy.config import ConfigError, DeployConfig
from ltlswarm.actors.deploy.faults import sleep_until
from ltlswarm.actors.deploy.parts import factories
from ltlswarm.actors.deploy.spread_faults import FAULTS_LOG, ProcessRun
from ltlswarm.actors.deploy.vehicles import vehicle_plan
from ltlswarm.actors.recorder.observer import MissionObserver, finish_report
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import ZenohSettings
from ltlswarm.actors.runtime.timebase import monotonic, wall_time

log = structlog.get_logger("ltlswarm.deploy")
WORLD_SNAPSHOT = "world_snapshot.json"
SUMMARY = "run_summary.json"


def load_setup(deploy: DeployConfig, clock_start: float) -> MissionSetup:
    """The demo's `MissionSetup` for this deployment, its clock starting at `clock_start`;
    robots with a simulated vehicle get its driver."""
    setup = MissionSetup.load(
        deploy.scenario, swarm_path=deploy.swarm, speedup=deploy.speedup, seed=deploy.seed,
        deployment="plant", wall_start=clock_start, duration_s=deploy.duration_s,
        operator_policy=deploy.operator)
    setup.restart_clock(clock_start)
    if deploy.vehicles == "simulated":
        for vehicle in simulated_vehicles(setup, deploy):
            setup.bodies[vehicle.robot_id] = vehicle.driver
    return setup


def simulated_vehicles(setup: MissionSetup, deploy: DeployConfig) -> list[Any]:
    """The simulated vehicles of a deployment (a copter flies to the mission's end)."""
    speedup = setup.clock.speedup
    flight_s = setup.duration_s + start_lead_s("robots-", "simulated") * speedup
    return vehicle_plan(setup.roster.robots, setup.platforms(), speedup, flight_s,
                        deploy.sim_base_port)


def process_names(setup: MissionSetup) -> list[str]:
    """Every process of the deployment, in start order (recorder last)."""
    edges = setup.roster.edges
    return ["world", "cloud", "operator", *(e.edge_id for e in edges),
            *(f"robots-{e.group}" for e in edges), "recorder"]


def hosted_actors(setup: MissionSetup, name: str) -> list[str]:
    """The actor ids one process hosts; ConfigError for an unknown process name."""
    if name in ("world", "cloud", "operator", "recorder"):
        return [name]
    if any(edge.edge_id == name for edge in setup.roster.edges):
        return [name]
    if name.startswith("robots-"):
        members = setup.roster.members(name.removeprefix("robots-"))
        if members:
            return [robot.robot_id for robot in members]
    raise ConfigError(f"--id {name!r}: not a process of this mission; "
                      f"known: {process_names(setup)}")


def start_lead_s(name: str, vehicles: str) -> float:
    """Wall seconds before simulated time 0 at which a process starts its actors: the
    recorder first, then world, cloud, operator and edges, robots last (with simulated
    vehicles early enough to connect, arm and take off)."""
    robots = 12.0 if vehicles == "simulated" else 1.0
    if name.startswith("robots-"):
        return robots
    return robots + (3.0 if name == "recorder" else 2.0)


async def run_process(name: str, deploy: DeployConfig, clock_start: float,
                      settings: ZenohSettings, stop: asyncio.Event) -> int:
    """Run one process of the deployment until `stop` (the recorder: until the report is
    written). Exit status: 0, 1 if an actor crashed for good, 2 if no session opens."""
    setup = load_setup(deploy, clock_start)
    hosted = hosted_actors(setup, name)
    run_dir = deploy.report
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        bus = await ZenohBus.open(settings)
    except Exception as error:  # zenoh raises its own ZError
        print(f"{name}: cannot open the Zenoh session ({error})", file=sys.stderr)
        return 2
    run = ProcessRun(setup, bus, run_dir)
    made = factories(setup, run_dir, setup.delivery(run_dir, run.plan))
    background: list[asyncio.Future[Any]] = []
    status = 0
    try:
        wait = setup.clock.wall_at(0.0) - start_lead_s(name, deploy.vehicles) - wall_time()
        if wait > 0:  # start together, as the demo does, just before simulated time 0
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), wait)
            if stop.is_set():
                return 0
        for actor_id in hosted:
            run.supervisor.start(actor_id, made[actor_id])
        if name.startswith("robots-") and deploy.faults:
            table = run.faults_of(hosted)
            if table:
                background.append(asyncio.ensure_future(run.run_faults(table, stop)))
        if name == "world":
            background.append(asyncio.ensure_future(_snapshot_at_end(run, stop)))
        if name == "recorder":
            status = await _record(run, stop)
        else:
            await stop.wait()
        if any(f.gave_up for f in run.supervisor.failures):
            status = 1
    finally:
        stop.set()
        for task in background:
            task.cancel()
        await asyncio.gather(*background, return_exceptions=True)
        await run.supervisor.stop_all()
        await bus.close()
    return status


async def _snapshot_at_end(run: ProcessRun, stop: asyncio.Event) -> None:
    """World process: write the ground truth once simulated time reaches the end."""
    setup = run.setup
    if await sleep_until(setup.clock, setup.duration_s, stop):
        return
    world = run.actor("world")
    snapshot = world.snapshot() if world is not None else setup.world.snapshot()
    target = run.run_dir / WORLD_SNAPSHOT
    scratch = target.with_suffix(".tmp")
    scratch.write_text(json.dumps(snapshot, default=str))
    os.replace(scratch, target)


async def _record(run: ProcessRun, stop: asyncio.Event) -> int:
    """Recorder process: watch until the end, then write the report; 0 when written."""
    setup = run.setup
    (run.run_dir / WORLD_SNAPSHOT).unlink(missing_ok=True)
    observer = MissionObserver(run.bus, setup)
    started = monotonic()
    last_line = 0.0
    while setup.clock.now(wall_time()) < setup.duration_s:
        if stop.is_set():
            return 1
        if monotonic() - last_line >= 5.0:
            last_line = monotonic()
            print("recorder: " + observer.line(setup.clock.now(wall_time())), file=sys.stderr,
                  flush=True)
        await asyncio.sleep(0.25)
    target = run.run_dir / WORLD_SNAPSHOT
    deadline = monotonic() + 15.0
    while not target.exists() and monotonic() < deadline and not stop.is_set():
        await asyncio.sleep(0.2)
    snapshot: dict[str, Any] = {}
    if target.exists():
        snapshot = json.loads(target.read_text())
    else:
        log.warning("recorder.no_world_snapshot", path=str(target))
    faults = run.run_dir / FAULTS_LOG
    if faults.exists():
        run.faults_done = faults.read_text(encoding="utf-8").splitlines()
    summary = await finish_report(run, observer, run.run_dir, snapshot)
    observer.close()
    summary["wall_s"] = round(monotonic() - started, 1)
    summary["processes"] = len(process_names(setup))
    (run.run_dir / SUMMARY).write_text(json.dumps(summary, indent=2))
    print(f"recorder: {summary.get('scenario')}: tasks found {summary.get('found')}, completed "
          f"{summary.get('completed')} ({100 * summary.get('success_rate', 0.0):.1f}%), "
          f"LTL violations {summary.get('violations')}; events {summary.get('events')}",
          file=sys.stderr, flush=True)
    return 0 if (run.run_dir / "report.json").exists() else 1
