"""`ltlswarm operator --group G`: answer a group's operator requests from the terminal.

Connects to a deployment (by default as a client of the router on tcp/127.0.0.1:7447),
prints every `OperatorRequest` of the group as it arrives, numbered, with its options and
deadline, and reads answers from stdin, one per line:

    <n or request id> <option | accept | edit | reject> [value] [-- comment]
    list                      pending requests
    quit                      leave (Ctrl-D and Ctrl-C too)

`2 reclassify TYPE` answers request 2 with the option `reclassify` and the edit
`feature_type = TYPE` (a feature type of the domain); `1 accept` picks the accept-like
option of the request's kind. Answers are published as `OperatorResponse` on
operator/<g>/responses. The requester owns the deadline: an answer after it is refused
there and the safe default stays.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import TextIO

from ltlswarm.actors.runtime.actor import Actor, Envelope
from ltlswarm.actors.runtime.bus import ZenohBus
from ltlswarm.actors.runtime.bus_types import ZenohSettings
from ltlswarm.actors.runtime.logs import configure_logging
from ltlswarm.protocols.clock import SimClock
from ltlswarm.protocols.keys import KeySpace, KeySpaceError, check_chunk
from ltlswarm.protocols.messages import OperatorRequest, OperatorResponse
from ltlswarm.protocols.operator_flow import (
    DECISIONS,
    KIND_SPECS,
    OperatorFlowError,
    choice_for_decision,
    decision_for_choice,
    parse_kind,
)
from ltlswarm.protocols.schema import Message, MessageError
from ltlswarm.tools.zenoh_args import DEFAULT_ROUTER, add_zenoh_arguments, settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--group", required=True, help="the group whose requests to answer")
    parser.add_argument("--deployment", default="demo", help="key space deployment name")
    parser.add_argument("--operator-id", default="console", help="operator id in answers")
    parser.add_argument("--speedup", type=float, default=1.0,
                        help="simulated seconds per wall second of the run (for answer times)")
    parser.add_argument("--sim-start", type=float, default=0.0,
                        help="mission time when this console starts")
    parser.add_argument("--log-level", default="warning", help="JSON log level on stderr")
    add_zenoh_arguments(parser, default_mode="client", default_connect=(DEFAULT_ROUTER,))


@dataclass(frozen=True)
class Parsed:
    """One understood input line: an answer, or a command."""

    command: str  # answer | list | quit
    response: OperatorResponse | None = None


class ConsoleOperator(Actor):
    """Shows a group's requests and turns typed lines into responses."""

    role = "operator"

    def __init__(
        self, actor_id: str, *, keys: KeySpace, clock: SimClock, group: str, out: TextIO
    ) -> None:
        super().__init__(actor_id, keys=keys, clock=clock)
        self.group = check_chunk(group, "group")
        self.out = out
        self.numbered: list[OperatorRequest] = []
        self.answered: set[str] = set()

    async def on_start(self) -> None:
        self.listen(self.keys.operator_requests(self.group), OperatorRequest)

    async def on_receive(self, envelope: Envelope) -> Message | None:
        msg = envelope.message
        if isinstance(msg, OperatorRequest) and all(
            r.request_id != msg.request_id for r in self.numbered
        ):
            self.numbered.append(msg)
            self.show(len(self.numbered), msg)
        return None

    def show(self, number: int, msg: OperatorRequest) -> None:
        """Print one request."""
        options = "/".join(msg.options) or "accept/edit/reject"
        deadline = f", default at t={msg.deadline:.0f} s" if msg.deadline is not None else ""
        print(f"[{number}] {msg.kind} about {msg.subject} (t={msg.time:.0f} s{deadline})\n"
              f"    {msg.prompt}\n    options: {options}", file=self.out, flush=True)

    def pending(self) -> list[tuple[int, OperatorRequest]]:
        """Numbered requests not answered from this console."""
        numbered = enumerate(self.numbered, start=1)
        return [(i, r) for i, r in numbered if r.request_id not in self.answered]

    def parse(self, line: str) -> Parsed:
        """Understand one typed line; ValueError with a helpful message if it is not valid."""
        text, _, comment = line.partition("--")
        words = text.split()
        if not words:
            raise ValueError("type: <n> <choice> [value] [-- comment], list or quit")
        if words[0] in ("list", "quit", "exit"):
            return Parsed("quit" if words[0] == "exit" else words[0])
        if len(words) < 2:
            raise ValueError(f"what is your answer to {words[0]}? e.g. '{words[0]} accept'")
        request = self._find(words[0])
        choice, decision = self._choice(request, words[1])
        edits = {}
        if len(words) > 2:
            edits = {"feature_type" if choice == "reclassify" else "value": " ".join(words[2:])}
        if decision == "edit" and not edits and choice is None:
            raise ValueError("an edit needs a value, e.g. '2 reclassify TYPE'")
        return Parsed("answer", OperatorResponse(
            request_id=request.request_id, operator_id=self.actor_id,
            decision=decision,  # type: ignore[arg-type]
            time=max(0.0, self.now()), choice=choice, edits=edits, comment=comment.strip()))

    def _find(self, word: str) -> OperatorRequest:
        if word.isdigit() and 1 <= int(word) <= len(self.numbered):
            return self.numbered[int(word) - 1]
        for request in self.numbered:
            if request.request_id == word:
                return request
        raise ValueError(f"no request {word!r}; 'list' shows the pending ones")

    @staticmethod
    def _choice(request: OperatorRequest, word: str) -> tuple[str | None, str]:
        try:
            kind = parse_kind(request.kind)
        except OperatorFlowError:
            if word in DECISIONS:
                return None, word
            if word in request.options:
                return word, "accept"
            allowed = list(request.options) or list(DECISIONS)
            raise ValueError(f"answer with one of {allowed}") from None
        options = KIND_SPECS[kind].options
        if word in options:
            return word, decision_for_choice(kind, word)
        if word in DECISIONS:
            return choice_for_decision(kind, word), word
        raise ValueError(f"{word!r} is not one of {list(options)} or {list(DECISIONS)}")

    def answer(self, response: OperatorResponse) -> None:
        """Publish an answer."""
        self.publish(self.keys.operator_responses(self.group), response)
        self.answered.add(response.request_id)
        print(f"answered {response.request_id}: {response.choice or response.decision}",
              file=self.out, flush=True)


async def stdin_lines() -> AsyncIterator[str]:
    """Lines typed on stdin; ends at EOF. A daemon thread reads, so Ctrl-C never waits on it."""
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue[str] = asyncio.Queue()

    def read() -> None:
        for line in sys.stdin:
            loop.call_soon_threadsafe(queue.put_nowait, line)
        loop.call_soon_threadsafe(queue.put_nowait, "")

    threading.Thread(target=read, name="operator-stdin", daemon=True).start()
    while line := await queue.get():
        yield line


async def main(
    settings: ZenohSettings,
    keys: KeySpace,
    group: str,
    clock: SimClock,
    lines: AsyncIterator[str],
    out: TextIO = sys.stdout,
    operator_id: str = "console",
) -> int:
    """Run the console until quit or end of input; return the exit status."""
    try:
        bus = await ZenohBus.open(settings)
    except Exception as error:
        print(f"operator: cannot open the Zenoh session ({error})", file=sys.stderr)
        return 2
    console = ConsoleOperator(operator_id, keys=keys, clock=clock, group=group, out=out)
    runner = asyncio.get_running_loop().create_task(console.run(bus))
    print(f"operator console for group {group} on {keys.prefix}/ — 'list', 'quit', "
          f"or '<n> <choice>'", file=out, flush=True)
    try:
        async for line in lines:
            try:
                parsed = console.parse(line)
            except (ValueError, MessageError) as problem:
                print(f"? {problem}", file=out, flush=True)
                continue
            if parsed.command == "quit":
                break
            if parsed.command == "list":
                for number, request in console.pending():
                    console.show(number, request)
                continue
            assert parsed.response is not None
            console.answer(parsed.response)
    finally:
        await console.stop()
        await asyncio.gather(runner, return_exceptions=True)
        await bus.close()
    return 0


def run(args: argparse.Namespace) -> int:
    import time

    configure_logging(args.log_level)
    try:
        keys = KeySpace(args.deployment)
        check_chunk(args.group, "group")
        clock = SimClock(wall_start=time.time(), speedup=args.speedup, sim_start=args.sim_start)
    except (KeySpaceError, ValueError) as error:
        print(f"operator: {error}", file=sys.stderr)
        return 2
    try:
        return asyncio.run(main(settings_from_args(args), keys, args.group, clock,
                                stdin_lines(), operator_id=args.operator_id))
    except KeyboardInterrupt:
        return 0
