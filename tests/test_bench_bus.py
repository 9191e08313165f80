"""`ltlswarm bench bus` runs end to end at a small size (figures checked for shape, not speed)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
import structlog

from ltlswarm.tools.cli import main

pytestmark = pytest.mark.zenoh  # real sessions, routers or processes


@pytest.fixture(autouse=True)
def keep_logging_config() -> Iterator[None]:
    """The command configures structlog; later tests get the old configuration back."""
    saved = structlog.get_config()
    yield
    structlog.configure(**saved)


@pytest.mark.timeout(120)
def test_bench_bus_reports_both_setups_beside_plain_zenoh(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One- and two-process rows, each with plain and ours, every message delivered."""
    out = tmp_path / "bus.json"
    assert main(["bench", "bus", "--rounds", "30", "--messages", "300", "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    assert [r["setup"] for r in results] == ["one process", "two processes"]
    for row in results:
        for side in ("plain", "ours"):
            p50, p99 = row["request_p50_us"][side], row["request_p99_us"][side]
            assert 0 < p50 <= p99
            assert row["publish_rate_msg_s"][side] > 0
            detail = row["publish_detail"][side]
            assert detail["sent"] == 300 and detail["delivered"] == 300
    table = capsys.readouterr().out
    assert "ratio" in table and "two processes" in table
