"""`ltlswarm sitl` and `ltlswarm quadruped-sim`: bad options are refused with a message."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import structlog

from tools.cli import main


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

    from drivers.geo import parse_geo
    from tools.sitl_cmd import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--type", "rover", "--home=-35.3632,149.1652,584"])
    home = parse_geo(args.home)
    assert (home.lat, home.lon, home.alt) == (-35.3632, 149.1652, 584.0)
