"""The one deployment config schema (configs/deploy/*.toml): the router and a [mission].

A deployment runs one mission — a scenario (plant, swarm, faults, operator) — as OS
processes through a Zenoh router; `ltlswarm demo` runs the same scenario in one process
and needs no deploy file. `load_deploy(path)` -> `DeployConfig`; every problem raises
`ConfigError` naming the field (`mission.speedup`, ...). Paths in the file are relative to
it, except `report` (relative to the working directory). `with_overrides(deploy, **values)`
applies command-line options.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the field."""

DEPLOY_FIELDS = {"router", "start_router", "mission"}
MISSION_FIELDS = {
    "scenario", "swarm", "speedup", "seed", "duration_s", "startup_s", "report", "faults",
    "operator", "vehicles", "sim_base_port",
}


@dataclass(frozen=True)
class DeployConfig:
    """A deployment: the router, and the mission its processes run (see the module)."""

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


def load_deploy(path: str | Path) -> DeployConfig:
    """Read a deploy TOML; paths in it are relative to the file. ConfigError names the
    field that is wrong."""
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
    return DeployConfig(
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


def with_overrides(deploy: DeployConfig, **overrides: Any) -> DeployConfig:
    """The config with the non-None overrides applied (command-line options)."""
    return replace(deploy, **{k: v for k, v in overrides.items() if v is not None})


def router_fields(data: dict[str, Any]) -> tuple[str, bool]:
    """The file's `router` endpoint and `start_router` flag, checked."""
    router = data.get("router", "tcp/127.0.0.1:7447")
    if not isinstance(router, str) or "/" not in router:
        raise ConfigError(f"router: expected an endpoint like tcp/127.0.0.1:7447, got {router!r}")
    start_router = data.get("start_router", True)
    if not isinstance(start_router, bool):
        raise ConfigError("start_router: expected true or false")
    return router, start_router


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML file's tables; ConfigError when it is missing or not TOML."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None


def only_fields(table: dict[str, Any], allowed: set[str], prefix: str) -> None:
    """ConfigError naming the first field of `table` not in `allowed`."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown field; known: {sorted(allowed)}")


def positive_number(value: Any, field: str) -> float:
    """`value` as a float > 0 (not a bool), else ConfigError naming `field`."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ConfigError(f"{field}: expected a positive number, got {value!r}")
    return float(value)
