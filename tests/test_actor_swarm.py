"""`ltlswarm swarm` end to end in one process: robots stream state, a killed robot is reported."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from actors.bus import loopback_peer
from actors.swarm_config import load_swarm_config
from tests.zenoh_ports import free_port
from tools.swarm_cmd import Kill, main, parse_kill

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
@pytest.mark.timeout(60)
async def test_swarm_reports_kill_and_rejoin_and_exits_zero() -> None:
    """Robots stream state to both edges; killing and restarting ugv-1 is reported; exit 0."""
    config = load_swarm_config(ROOT / "configs" / "swarm.toml")
    out = io.StringIO()
    code = await main(
        loopback_peer(listen_port=free_port()),
        config,
        7.0,
        [Kill("ugv-1", 2.5, 4.5), Kill("edge-bravo", 3.0, 5.0)],
        out,
    )
    text = out.getvalue()
    assert code == 0, text
    assert "robot_failure    ugv-1" in text and "robot_recovered  ugv-1" in text
    assert "edge_failure     edge-bravo" in text and "edge_recovered   edge-bravo" in text
    final = next(line for line in text.splitlines() if line.startswith("swarm: final"))
    assert "alpha 4/4 alive" in final and "bravo 4/4 alive" in final


def test_kill_option_parsing() -> None:
    """ID@T and ID@T:T2 parse; malformed or backwards times are refused."""
    assert parse_kill("uav-1@3") == Kill("uav-1", 3.0, None)
    assert parse_kill("uav-1@3:5.5") == Kill("uav-1", 3.0, 5.5)
    for bad in ("uav-1", "@3", "uav-1@x", "uav-1@5:3", "uav-1@-1"):
        with pytest.raises(Exception, match="--kill"):
            parse_kill(bad)
