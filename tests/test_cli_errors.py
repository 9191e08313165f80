"""Bad options and configs of the runtime commands: exit code 2 and the reason, no traceback."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import structlog

from ltlswarm.tools.cli import main

from helpers.zenoh_ports import free_port


@pytest.fixture(autouse=True)
def keep_logging_config() -> Iterator[None]:
    """The commands configure structlog; later tests get the old configuration back."""
    saved = structlog.get_config()
    yield
    structlog.configure(**saved)


def _exit_code(argv: list[str]) -> int:
    """main()'s status, whether argparse exits or the command returns."""
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code or 0)


@pytest.mark.parametrize(("argv", "message"), [
    (["swarm", "--kill", "nobody@1"], "no actor 'nobody'"),
    (["swarm", "--duration", "-1"], "must be 0 or more seconds"),
    (["swarm", "--scenario", "/nonexistent/first_run.toml"], "no such file"),
    (["swarm", "--cfg", "nonsense"], "expected KEY:VALUE"),
    (["actor", "--deploy", "configs/deploy/local.toml", "--id", "nobody"], "'nobody'"),
    (["actor", "--id", "world"], "--deploy"),
    (["router", "--cfg", ":x"], "expected KEY:VALUE"),
    (["watch", "a/**", "--count", "-1"], "must be at least 0"),
    (["watch", "a/**", "--duration", "nan"], "must be 0 or more seconds"),
    (["deploy", "configs/deploy/local.toml", "--grace", "-1"], "must be 0 or more seconds"),
    (["deploy", "/nonexistent/deploy.toml"], "no such file"),
    (["bench", "bus", "--rounds", "0"], "must be at least 1"),
    (["bench", "bus", "--messages", "x"], "expected a whole number"),
])
def test_bad_option_exits_2_with_reason(argv: list[str], message: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Each bad option or config exits with status 2 and names the problem on stderr."""
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_watch_without_a_router_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    """watch connecting to an endpoint where nothing listens exits 2 naming the endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    assert _exit_code(["watch", "a/**", "--duration", "1", "--connect", endpoint]) == 2
    err = capsys.readouterr().err
    assert "cannot open the Zenoh session" in err and endpoint in err
