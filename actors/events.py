"""Adaptation events raised by an actor: one numbered, published `AdaptationEvent` per call.

`EventSource` is mixed into the cloud and edge actors (before `Actor`): `raise_event(kind,
subject, detail, group)` publishes on `event/<kind>` and returns the event. Ids are the
actor id, a per-instance sequence number and a wall-clock stamp, so a restarted actor
(whose sequence starts again) never repeats an earlier id.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from protocols.messages import AdaptationEvent
from protocols.schema import Message

MAX_DETAIL = 2000  # characters of an event's detail kept


class EventSource:
    """Mixin for `actors.base.Actor` subclasses (uses actor_id, keys, now, publish)."""

    actor_id: str
    keys: Any
    now: Callable[[], float]
    publish: Callable[[str, Message], None]

    def raise_event(self, kind: str, subject: str, detail: str, group: str = "") -> AdaptationEvent:
        """Publish an AdaptationEvent of `kind` about `subject` (see the module docstring)."""
        self._event_seq = getattr(self, "_event_seq", 0) + 1
        event = AdaptationEvent(
            event_id=f"{self.actor_id}.{self._event_seq}.{int(time.time() * 1000) % 10**9}",
            kind=kind,  # type: ignore[arg-type]
            source=self.actor_id,
            subject=subject,
            time=max(0.0, self.now()),
            group_id=group,
            detail=detail[:MAX_DETAIL],
        )
        self.publish(self.keys.event(kind), event)
        return event
