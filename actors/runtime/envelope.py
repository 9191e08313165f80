"""What an actor receives and counts: `Envelope`, `ActorMetrics`, `RequestError`.

Kept apart from `ltlswarm.actors.runtime.actor` so handlers and tests can import them
without the runtime.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from ltlswarm.actors.runtime.bus_types import BusQuery
from ltlswarm.actors.runtime.timebase import monotonic
from ltlswarm.protocols.schema import Message


class RequestError(RuntimeError):
    """A request got no usable reply: timeout, error reply, wrong type, or the actor stopped."""

    def __init__(self, key: str, problem: str, code: str = "failed") -> None:
        super().__init__(f"request to {key}: {problem}")
        self.key, self.problem, self.code = key, problem, code


@dataclass
class Envelope:
    """A message as delivered to `on_receive`: where it came from, and how to answer it."""

    key: str  # the key it arrived on
    message: Message  # the decoded, validated message
    query: BusQuery | None = None  # set when it is a request expecting a reply
    received_at: float = field(default_factory=monotonic)  # wall monotonic seconds

    @property
    def is_request(self) -> bool:
        """True when the sender waits for a reply."""
        return self.query is not None


@dataclass
class ActorMetrics:
    """Counters an actor keeps; `rejected` is keyed by MessageError reason (or inbox_full)."""

    received: Counter[str] = field(default_factory=Counter)  # accepted messages by type tag
    sent: Counter[str] = field(default_factory=Counter)  # published/replied messages by tag
    rejected: Counter[str] = field(default_factory=Counter)  # rejected payloads by reason

    @property
    def received_total(self) -> int:
        """All accepted messages."""
        return sum(self.received.values())

    @property
    def sent_total(self) -> int:
        """All sent messages."""
        return sum(self.sent.values())

    @property
    def rejected_total(self) -> int:
        """All rejected payloads."""
        return sum(self.rejected.values())


class Crash:
    """Inbox item: background work of the actor failed with `error` (crashes the actor)."""

    def __init__(self, error: BaseException) -> None:
        self.error = error
