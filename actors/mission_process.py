"""One OS process of a mission deployment (`ltlswarm deploy configs/deploy/plant.toml`).

A mission deployment splits the single-process demo (`ltlswarm.actors.mission_runtime`) into
processes that talk only through the Zenoh router. Every process reads the same mission
deploy config (`load_mission_deploy`), builds the same `MissionSetup` (scenario, swarm,
domain, world seed, one shared simulated clock from `--clock-start`) and then starts only
the actors it hosts, with the setup's own factories (`MissionSetup.factories`,
`mission_parts.mission_extras`), so each actor is built exactly as in the demo:

- `world`: the world actor; at the end of the mission it writes its ground truth to
  `<run dir>/world_snapshot.json` (the recorder puts it into the report);
- `cloud`, `operator`: one actor each; the cloud's store is `<run dir>/cloud.sqlite`,
  cleared by deploy at launch and kept when a cloud process is started again by hand
  (the command deploy prints), so the new cloud resumes the run;
- `edge_<g>`: one process per group's edge;
- `robots-<g>`: every robot of group g in one process (2 cores: forty Python processes
  would take a minute to start); the scenario's `[faults]` run in the process that hosts
  the robot they touch (`kill_robot` entries: the robot's process; `kill_busy_robot_at_s`:
  every robots process looks at its own robots and the others' last RobotState, and the
  host of the first busy robot in swarm order stops it; every other fault, e.g.
  `malformed_observation_at_s`: the process of the swarm's first robot); each applied
  fault is appended to `<run dir>/faults.txt`;
- `recorder`: the recorder actor plus the demo's traffic observer; when simulated time
  reaches the mission's end it writes report.json, the PNGs, report.html and
  run_summary.json into the run dir and exits 0 (deploy then stops the others).

Every process builds its setup and opens its session at once, then starts its actors
together just before simulated time 0 (`start_lead_s`: recorder, then world, cloud,
operator and edges, robots last), as the demo starts all of them at once. Processes other
than the recorder run until SIGINT/SIGTERM.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import structlog

from ltlswarm.actors.bus import Bus, ZenohSettings
from ltlswarm.actors.mission_deploy_config import (  # noqa: F401 - part of this module's API
    MissionDeploy,
    is_mission_config,
    load_mission_deploy,
    with_overrides,
)
from ltlswarm.actors.supervisor import RestartPolicy, Supervisor
from ltlswarm.actors.swarm_config import ConfigError

log = structlog.get_logger("ltlswarm.mission_process")
WORLD_SNAPSHOT = "world_snapshot.json"
FAULTS_LOG = "faults.txt"
SUMMARY = "run_summary.json"
CLOUD_STORE = "cloud.sqlite"


def load_setup(deploy: MissionDeploy, clock_start: float) -> Any:
    """The demo's `MissionSetup` for this deployment, its clock starting at `clock_start`."""
    from ltlswarm.actors.mission_runtime import MissionSetup

    setup = MissionSetup.load(
        deploy.scenario,
        swarm_path=deploy.swarm,
        speedup=deploy.speedup,
        seed=deploy.seed,
        deployment="plant",
        wall_start=clock_start,
        duration_s=deploy.duration_s,
        bodies="kinematic",
        operator_policy=deploy.operator,
    )
    setup.restart_clock(clock_start)
    return setup


def process_names(setup: Any) -> list[str]:
    """Every process of the deployment, in start order (recorder last)."""
    groups = [edge.group for edge in setup.config.edges]
    return [
        "world",
        "cloud",
        "operator",
        *(edge.edge_id for edge in setup.config.edges),
        *(f"robots-{g}" for g in groups),
        "recorder",
    ]


def hosted_actors(setup: Any, name: str) -> list[str]:
    """The actor ids one process hosts; ConfigError for an unknown process name."""
    if name in ("world", "cloud", "operator", "recorder"):
        return [name]
    if any(edge.edge_id == name for edge in setup.config.edges):
        return [name]
    if name.startswith("robots-"):
        members = setup.config.members(name.removeprefix("robots-"))
        if members:
            return [robot.robot_id for robot in members]
    known = process_names(setup)
    raise ConfigError(f"--id {name!r}: not a process of this mission; known: {known}")


def start_lead_s(name: str, vehicles: str) -> float:
    """Wall seconds before simulated time 0 at which a process starts its actors: the
    recorder first, then world, cloud, operator and edges, robots last (with simulated
    vehicles early enough to connect, arm and take off)."""
    robots = 12.0 if vehicles == "simulated" else 1.0
    if name.startswith("robots-"):
        return robots
    return robots + (3.0 if name == "recorder" else 2.0)


def process_faults(setup: Any, hosted: list[str]) -> dict[str, Any]:
    """The part of the scenario's [faults] this process applies (see module docstring)."""
    table = dict(setup.faults)
    first = setup.config.robots[0].robot_id
    mine: dict[str, Any] = {}
    if first in hosted:  # everything not aimed at a named robot (fault_schedule checks it)
        mine.update({key: value for key, value in table.items() if key != "kill_robot"})
    elif "kill_busy_robot_at_s" in table:  # every process looks; the busy robot's host kills
        for key in ("kill_busy_robot_at_s", "kill_busy_robot_types"):
            if key in table:
                mine[key] = table[key]
    kills = [
        k for k in table.get("kill_robot", []) if isinstance(k, Mapping) and k.get("id") in hosted
    ]
    if kills:
        mine["kill_robot"] = kills
    return mine


class ProcessRun:
    """The actors of one process on one bus: what `mission_faults` and `ReportSink` expect
    of a `MissionRun` (setup, bus, supervisor, actor(), faults_done)."""

    def __init__(self, setup: Any, bus: Bus, run_dir: Path) -> None:
        self.setup = setup
        self.bus = bus
        self.run_dir = run_dir
        self.supervisor = Supervisor(bus, setup.config.keys, RestartPolicy(max_restarts=3))
        self.faults_done: list[str] = []
        self.world_snapshot: dict[str, Any] | None = None

    def actor(self, actor_id: str) -> Any:
        """The running actor, or (for "world" in the recorder) the world's ground truth."""
        if actor_id == "world" and self.world_snapshot is not None:
            return _Snapshot(self.world_snapshot)
        return self.supervisor.actors.get(actor_id)

    async def run_faults(self, table: Mapping[str, Any], stop: asyncio.Event) -> None:
        """Apply `table`'s faults at their simulated times; log each to faults.txt."""
        from ltlswarm.actors.mission_faults import NOBODY_BUSY, apply_faults, fault_schedule

        schedule = fault_schedule(table, self)
        if "kill_busy_robot_at_s" in table:
            types = tuple(table.get("kill_busy_robot_types", ()))
            self._watch_states()
            schedule = [
                (at, name, (lambda: self.kill_busy_robot(types)) if name == "kill_busy_robot"
                 else action)
                for at, name, action in schedule
            ]

        first = self.setup.config.robots[0].robot_id

        def record(name: str, at: float, detail: str) -> None:
            if detail.startswith(NOBODY_BUSY) and self.supervisor.actors.get(first) is None:
                return  # the first robot's host says it, once for the deployment
            line = f"{name} at {at:g} s: {detail}"
            self.faults_done.append(line)
            with open(self.run_dir / FAULTS_LOG, "a", encoding="utf-8") as handle:
                handle.write(line + "\n")
            log.info("mission.fault", fault=name, at=at, detail=detail)

        await apply_faults(schedule, self.setup.clock, stop, record)


    def _watch_states(self) -> None:
        """Keep every robot's last (mode, current subtask) from the traffic."""
        from ltlswarm.protocols.codec import decode
        from ltlswarm.protocols.schema import MessageError
        from ltlswarm.protocols.telemetry import RobotState

        self.remote_states: dict[str, tuple[str, str]] = {}

        def on_state(sample: Any) -> None:
            try:
                msg = decode(sample.payload)
            except MessageError:
                return
            if isinstance(msg, RobotState):
                self.remote_states[msg.robot_id] = (msg.mode, msg.current_subtask)

        self._state_watch = self.bus.subscribe(self.setup.config.keys.robot_state(), on_state)

    async def kill_busy_robot(self, types: tuple[str, ...]) -> str:
        """`[faults].kill_busy_robot_at_s` across processes: the first robot in swarm order
        (of `types`, if given) that is executing a subtask — own robots by their actor, the
        others by their last RobotState — is stopped by the process hosting it. Returns ""
        in the other processes (nothing to log), and `NOBODY_BUSY` in every process when
        none was (apply_faults looks again; only the first robot's host logs giving up)."""
        from ltlswarm.actors.mission_faults import NOBODY_BUSY

        for spec in self.setup.config.robots:
            if types and spec.robot_type not in types:
                continue
            robot = self.supervisor.actors.get(spec.robot_id)
            if robot is not None:
                current = getattr(robot, "current", None)
                if current is not None and getattr(robot, "mode", "idle") in ("moving", "working"):
                    await self.supervisor.stop(spec.robot_id)
                    return f"stopped {spec.robot_id} during {current.subtask.subtask_id}"
                continue
            mode, subtask = self.remote_states.get(spec.robot_id, ("idle", ""))
            if subtask and mode in ("moving", "working"):
                return ""  # its own process stops it
        return NOBODY_BUSY


@dataclass
class _Snapshot:
    data: dict[str, Any]

    def snapshot(self) -> dict[str, Any]:
        return self.data


async def run_process(
    name: str, deploy: MissionDeploy, clock_start: float, settings: ZenohSettings,
    stop: asyncio.Event,
) -> int:
    """Run one process of the deployment until `stop` (the recorder: until the report is
    written). Exit status: 0, 1 if an actor crashed for good, 2 if no session opens."""
    setup = load_setup(deploy, clock_start)
    hosted = hosted_actors(setup, name)
    run_dir = deploy.report
    run_dir.mkdir(parents=True, exist_ok=True)
    try:
        bus = await Bus.open(settings)
    except Exception as error:  # zenoh raises its own ZError
        print(f"{name}: cannot open the Zenoh session ({error})", file=sys.stderr)
        return 2
    run = ProcessRun(setup, bus, run_dir)
    background: list[asyncio.Future[Any]] = []
    status = 0
    try:
        factories, sink = _factories(setup, name, run_dir)
        if name.startswith("robots-") and deploy.vehicles == "simulated":
            _drive(setup, factories, hosted, deploy.sim_base_port)
        lead = start_lead_s(name, deploy.vehicles)
        wait = setup.clock.wall_at(0.0) - lead - time.time()
        if wait > 0:  # start together, as the demo does, just before simulated time 0
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), wait)
            if stop.is_set():
                return 0
        for actor_id in hosted:
            run.supervisor.start(actor_id, factories[actor_id])
        if name.startswith("robots-") and deploy.faults:
            table = process_faults(setup, hosted)
            if table:
                background.append(asyncio.ensure_future(run.run_faults(table, stop)))
        if name == "world":
            background.append(asyncio.ensure_future(_snapshot_at_end(run, stop)))
        if name == "recorder":
            status = await _record(run, sink, stop)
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


def _factories(setup: Any, name: str, run_dir: Path) -> tuple[dict[str, Any], Any]:
    """The demo's factories; cloud/operator/recorder from `mission_extras`. Only the cloud
    process passes the real run dir (mission_extras clears the cloud store there)."""
    from ltlswarm.actors.mission_parts import mission_extras

    factories = setup.factories()
    sink = None
    if name in ("cloud", "operator", "recorder"):
        scratch = run_dir if name == "cloud" else run_dir / f".{name}"
        scratch.mkdir(parents=True, exist_ok=True)
        with _kept(run_dir / CLOUD_STORE if name == "cloud" else None):
            extras, sink = mission_extras(setup, scratch)
        sink.out_dir = run_dir
        factories.update(extras)
    return factories, sink


def store_files(run_dir: Path) -> list[Path]:
    """The cloud store and its WAL files in a run dir."""
    store = run_dir / CLOUD_STORE
    return [store, Path(f"{store}-wal"), Path(f"{store}-shm")]


@contextlib.contextmanager
def _kept(store: Path | None) -> Iterator[None]:
    """Keep an existing cloud store (and its WAL) across `mission_extras`, which clears it
    for a fresh demo: deploy clears it at launch, so a cloud process started again by hand
    finds the store of the run and resumes from it."""
    if store is None:
        yield
        return
    moved = []
    for path in store_files(store.parent):
        if path.exists():
            aside = path.with_name(path.name + ".kept")
            os.replace(path, aside)
            moved.append((aside, path))
    try:
        yield
    finally:
        for aside, path in moved:
            os.replace(aside, path)


def _drive(setup: Any, factories: dict[str, Any], hosted: list[str], base_port: int) -> None:
    """Robots with a simulated vehicle get a driven body (actors.mission_vehicles)."""
    from ltlswarm.actors.mission_vehicles import DrivenMissionRobot, vehicle_plan

    for vehicle in vehicle_plan(setup, base_port):
        if vehicle.robot_id in hosted:
            build = factories[vehicle.robot_id]
            factories[vehicle.robot_id] = (
                lambda build=build, config=vehicle.driver: DrivenMissionRobot.adopt(build(), config)
            )


async def _snapshot_at_end(run: ProcessRun, stop: asyncio.Event) -> None:
    """World process: write the ground truth once simulated time reaches the end."""
    from ltlswarm.actors.mission_faults import sleep_until

    setup = run.setup
    if await sleep_until(setup.clock, setup.duration_s, stop):
        return
    world = run.actor("world")
    snapshot = world.snapshot() if world is not None else setup.world.snapshot()
    target = run.run_dir / WORLD_SNAPSHOT
    scratch = target.with_suffix(".tmp")
    scratch.write_text(json.dumps(snapshot, default=str))
    os.replace(scratch, target)


async def _record(run: ProcessRun, sink: Any, stop: asyncio.Event) -> int:
    """Recorder process: watch until the end, then write the report; 0 when written."""
    from ltlswarm.actors.mission_parts import DemoObserver

    setup = run.setup
    (run.run_dir / WORLD_SNAPSHOT).unlink(missing_ok=True)
    observer = DemoObserver(run.bus, setup)
    started = time.monotonic()
    last_line = 0.0
    while setup.clock.now(time.time()) < setup.duration_s:
        if stop.is_set():
            return 1
        if time.monotonic() - last_line >= 5.0:
            last_line = time.monotonic()
            print("recorder: " + observer.line(setup.clock.now(time.time())), file=sys.stderr,
                  flush=True)
        await asyncio.sleep(0.25)
    target = run.run_dir / WORLD_SNAPSHOT
    deadline = time.monotonic() + 15.0
    while not target.exists() and time.monotonic() < deadline and not stop.is_set():
        await asyncio.sleep(0.2)
    if target.exists():
        run.world_snapshot = json.loads(target.read_text())
    else:
        log.warning("recorder.no_world_snapshot", path=str(target))
    faults = run.run_dir / FAULTS_LOG
    if faults.exists():
        run.faults_done = faults.read_text(encoding="utf-8").splitlines()
    report = await sink.finish(run, observer)
    observer.close()
    summary = report.get("summary", {})
    summary["wall_s"] = round(time.monotonic() - started, 1)
    summary["processes"] = len(process_names(setup))
    (run.run_dir / SUMMARY).write_text(json.dumps(summary, indent=2))
    print(
        f"recorder: {summary.get('scenario')}: tasks found {summary.get('found')}, completed "
        f"{summary.get('completed')} ({100 * summary.get('success_rate', 0.0):.1f}%), "
        f"LTL violations {summary.get('violations')}; events {summary.get('events')}",
        file=sys.stderr,
        flush=True,
    )
    return 0 if (run.run_dir / "report.json").exists() else 1
