"""The mission deploy config (configs/deploy/plant.toml): a TOML file with a [mission] table.

`load_mission_deploy(path)` -> `MissionDeploy`; every problem raises `ConfigError` naming
the field (`mission.speedup`, ...). Paths in the file are relative to it, except `report`
(relative to the working directory). `with_overrides(deploy, **values)` applies
command-line options; `is_mission_config(path)` tells a mission config from a swarm one.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ltlswarm.actors.swarm_config import (
    ConfigError,
    only_fields,
    positive_number,
    read_toml,
    router_fields,
)

DEPLOY_FIELDS = {"router", "start_router", "mission"}
MISSION_FIELDS = {
    "scenario", "swarm", "speedup", "seed", "duration_s", "startup_s", "report", "faults",
    "operator", "vehicles", "sim_base_port",
}


@dataclass(frozen=True)
class MissionDeploy:
    """A mission deployment config (see configs/deploy/plant.toml)."""

    router: str
    start_router: bool
    scenario: Path
    swarm: Path | None
    speedup: float
    seed: int | None
    duration_s: float | None
    startup_s: float
    report: Path
    faults: bool
    operator: str
    vehicles: str
    sim_base_port: int = 15760


def is_mission_config(path: str | Path) -> bool:
    """True when a deploy TOML file has a [mission] table."""
    try:
        with open(path, "rb") as handle:
            return "mission" in tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError):
        return False


def load_mission_deploy(path: str | Path) -> MissionDeploy:
    """Read a mission deploy TOML; paths in it are relative to the file. ConfigError names
    the field that is wrong."""
    data = read_toml(path)
    only_fields(data, DEPLOY_FIELDS, "")
    mission = data.get("mission")
    if not isinstance(mission, dict):
        raise ConfigError("mission: expected a table")
    only_fields(mission, MISSION_FIELDS, "mission.")
    base = Path(path).resolve().parent
    router, start_router = router_fields(data)
    scenario = _path(mission.get("scenario"), base, "mission.scenario")
    if scenario is None or not scenario.is_file():
        raise ConfigError(f"mission.scenario: no scenario file at {scenario}")
    swarm = _path(mission.get("swarm"), base, "mission.swarm")
    report = _path(mission.get("report", "out/deploy"), Path.cwd(), "mission.report")
    assert report is not None
    choices = {"operator": ("scripted", "absent"), "vehicles": ("kinematic", "simulated")}
    for name, allowed in choices.items():
        if mission.get(name, allowed[0]) not in allowed:
            raise ConfigError(f"mission.{name}: expected one of {allowed}, got {mission[name]!r}")
    faults = mission.get("faults", True)
    if not isinstance(faults, bool):
        raise ConfigError("mission.faults: expected true or false")
    seed = mission.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise ConfigError(f"mission.seed: expected an integer, got {seed!r}")
    return MissionDeploy(
        router=router,
        start_router=start_router,
        scenario=scenario,
        swarm=swarm,
        speedup=positive_number(mission.get("speedup", 12.0), "mission.speedup"),
        seed=seed,
        duration_s=(
            None
            if mission.get("duration_s") is None
            else positive_number(mission["duration_s"], "mission.duration_s")
        ),
        startup_s=positive_number(
            mission.get("startup_s", 30.0 if mission.get("vehicles") == "simulated" else 20.0),
            "mission.startup_s",
        ),
        report=report,
        faults=faults,
        operator=mission.get("operator", "scripted"),
        vehicles=mission.get("vehicles", "kinematic"),
        sim_base_port=_port(mission.get("sim_base_port", 15760), "mission.sim_base_port"),
    )


def _path(value: Any, base: Path, name: str) -> Path | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{name}: expected a path, got {value!r}")
    return (base / value).resolve()


def _port(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1024 <= value <= 65000:
        raise ConfigError(f"{name}: expected a port number in 1024..65000, got {value!r}")
    return value


def with_overrides(deploy: MissionDeploy, **overrides: Any) -> MissionDeploy:
    """The config with the non-None overrides applied (command-line options)."""
    return replace(deploy, **{k: v for k, v in overrides.items() if v is not None})


