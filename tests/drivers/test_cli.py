"""`ltlswarm sitl` and `ltlswarm quadruped-sim`: bad options are refused with a message."""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Iterator

import pytest
import structlog

from ltlswarm.tools.cli import main

from helpers.sitl import REPO, free_instances, start_sitl_process

pytestmark = pytest.mark.wall_clock  # real-time timeouts (tests/conftest.py)


@pytest.fixture(autouse=True)
def keep_logging_config() -> Iterator[None]:
    """The commands configure structlog onto captured stderr; put the old config back."""
    saved = structlog.get_config()
    yield
    structlog.configure(**saved)


@pytest.mark.parametrize(("argv", "message"), [
    (["sitl", "--home", "95,1"], "out of range"),
    (["sitl", "--home", "north,south"], "non-numeric"),
    (["sitl", "--home=-35.36,149.16,nan"], "non-finite coordinate"),
    (["sitl", "--instance", "99999"], "instance must be in"),
    (["sitl", "--speed", "0"], "must be positive"),
    (["sitl", "--log-level", "loud"], "unknown log level"),
    (["quadruped-sim", "--speedup", "-2"], "speedup must be positive"),
    (["sitl", "--port", "70000"], "port must be in 0..65535"),
    (["quadruped-sim", "--port", "-1"], "port must be in 0..65535"),
    (["quadruped-sim", "--x", "nan"], "start x must be a finite number"),
    (["quadruped-sim", "--yaw", "inf"], "start yaw must be a finite number"),
    (["sitl", "--battery-mah", "0"], "--battery-mah must be positive"),
    (["quadruped-sim", "--max-speed", "0"], "--max-speed must be a positive number"),
    (["quadruped-sim", "--max-speed", "nan"], "--max-speed must be a positive number"),
])
def test_bad_options_exit_2_with_reason(argv: list[str], message: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Each bad option exits with status 2 and names the problem on stderr."""
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_unknown_vehicle_type_rejected_by_argparse(capsys: pytest.CaptureFixture[str]) -> None:
    """--type plane is not a choice."""
    with pytest.raises(SystemExit) as exit_info:
        main(["sitl", "--type", "plane"])
    assert exit_info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_southern_home_as_documented_parses() -> None:
    """The docs' `--home=-35.3632,149.1652,584` (a leading minus) parses to that point."""
    import argparse

    from ltlswarm.drivers.geo import parse_geo
    from ltlswarm.tools.sitl_cmd import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--type", "rover", "--home=-35.3632,149.1652,584"])
    home = parse_geo(args.home)
    assert (home.lat, home.lon, home.alt) == (-35.3632, 149.1652, 584.0)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_simulator_processes_stop_cleanly_on_signal(signum: int, sitl_processes: list) -> None:
    """Ctrl-C or SIGTERM ends `ltlswarm sitl` and `ltlswarm quadruped-sim` with status 0."""
    (instance,) = free_instances(1)
    sitl = start_sitl_process("copter", instance)
    sitl_processes.append(sitl)
    quadruped = subprocess.Popen(
        [sys.executable, "-m", "ltlswarm.tools.cli", "quadruped-sim", "--port", "0"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    sitl_processes.append(quadruped)
    assert quadruped.stdout is not None
    assert "listening on 127.0.0.1:" in quadruped.stdout.readline()
    for process in (sitl, quadruped):
        process.send_signal(signum)
        assert process.wait(timeout=10) == 0
