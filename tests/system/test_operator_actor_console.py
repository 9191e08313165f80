"""`ltlswarm operator --group G`: typed answers become OperatorResponses on loopback Zenoh.

The console's `main` opens its own Zenoh session from the command's settings, so its one
end-to-end test runs on real loopback sessions (the point of the command); the parsing
rules need no bus."""

from __future__ import annotations

import asyncio
import io

import pytest

from ltlswarm.actors.runtime.bus_types import loopback_peer
from ltlswarm.protocols.keys import KeySpace
from ltlswarm.protocols.messages import OperatorRequest, OperatorResponse
from ltlswarm.tools import operator_cmd

from helpers.cloud_helpers import Probe, Running, fast_clock
from helpers.zenoh_ports import free_port

pytestmark = [pytest.mark.zenoh, pytest.mark.timeout(60)]


def _request(request_id: str, kind: str, subject: str = "f1") -> OperatorRequest:
    return OperatorRequest(request_id=request_id, group_id="g1", kind=kind, prompt="type=water?",
                           subject=subject, time=1.0, options=(), deadline=21.0)


@pytest.mark.zenoh
async def test_console_publishes_typed_answers():
    """Requests are printed, numbered; typed lines answer them; bad lines get a hint."""
    from ltlswarm.actors.runtime.bus import ZenohBus

    keys = KeySpace("op-console")
    clock = fast_clock(1.0)
    port = free_port()
    bus = await ZenohBus.open(loopback_peer(listen_port=port))
    running = Running()
    probe = running.start(Probe(keys, clock), bus)
    out = io.StringIO()
    typed: asyncio.Queue[str] = asyncio.Queue()

    async def lines():
        while (line := await typed.get()) != "EOF":
            yield line

    console = asyncio.create_task(operator_cmd.main(
        loopback_peer(connect_ports=[port]), keys, "g1", clock, lines(), out=out))
    try:
        await probe.until(lambda: "operator console" in out.getvalue())
        await asyncio.sleep(0.5)
        probe.publish(keys.operator_requests("g1"), _request("q1", "low_confidence_detection"))
        probe.publish(keys.operator_requests("g1"), _request("q2", "scheme_confirmation"))
        probe.publish(keys.operator_requests("g2"), _request("q3", "scheme_confirmation"))
        await probe.until(lambda: "[2]" in out.getvalue())
        for line in ("", "1", "9 accept", "2 maybe", "list\n", "1 reclassify foam -- smoke",
                     "q2 reject", "quit"):
            typed.put_nowait(line)
        responses = await probe.until(lambda: len(probe.of(OperatorResponse)) == 2 and
                                      probe.of(OperatorResponse))
        assert await asyncio.wait_for(console, 10.0) == 0
    finally:
        await running.stop_all()
        await bus.close()
    by_id = {r.request_id: r for r in responses}
    assert (by_id["q1"].decision, by_id["q1"].choice) == ("edit", "reclassify")
    assert by_id["q1"].edits == {"feature_type": "foam"} and by_id["q1"].comment == "smoke"
    assert (by_id["q2"].decision, by_id["q2"].choice) == ("reject", "reject")
    text = out.getvalue()
    assert "q3" not in text and "[3]" not in text  # another group's request
    assert "no request '9'" in text and "'maybe' is not one of" in text
    assert "what is your answer to 1?" in text
    assert text.count("low_confidence_detection about f1") == 2  # shown, then listed


async def test_console_parse_rules():
    """Decisions map to the kind's options; unknown kinds accept their own options."""
    console = operator_cmd.ConsoleOperator("c", keys=KeySpace("x"), clock=fast_clock(),
                                           group="g1", out=io.StringIO())
    console.numbered = [_request("a", "infeasible_assignment"),
                        OperatorRequest(request_id="b", group_id="g1", kind="acknowledge",
                                        prompt="?", subject="s", time=0.0, options=("ok",))]
    assert console.parse("1 accept").response.choice == "escalate"
    assert console.parse("1 wait").response.decision == "edit"
    assert console.parse("2 ok").response.choice == "ok"
    assert console.parse("b reject").response.decision == "reject"
    with pytest.raises(ValueError, match="one of"):
        console.parse("2 nope")
    assert console.parse("exit").command == "quit"


def test_console_refuses_a_bad_group(capsys):
    """A group that is no valid key chunk is a clear error and exit status 2."""
    import argparse

    parser = argparse.ArgumentParser()
    operator_cmd.add_arguments(parser)
    args = parser.parse_args(["--group", "g1/*", "--connect", "tcp/127.0.0.1:9"])
    assert operator_cmd.run(args) == 2
    assert "not a valid key chunk" in capsys.readouterr().err
