"""What an actor reports about its own work: adaptation events and module timings.

`EventSource` is mixed into the cloud and edge actors (before `Actor`): `raise_event(kind,
subject, detail, group)` publishes an `AdaptationEvent` on `event/<kind>` and returns it;
ids are the actor id, a random token drawn once per actor instance and a sequence
number, so a restarted actor (whose sequence starts again) repeats no earlier id.
`report_timing(module, trigger, duration_s)` publishes one `ModuleTiming` (table S4) on
`metrics/<actor id>` and returns it.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from typing import Any

from ltlswarm.protocols.messages import AdaptationEvent
from ltlswarm.protocols.mission import ModuleTiming
from ltlswarm.protocols.schema import Message

MAX_DETAIL = 2000  # characters of an event's detail kept


class EventSource:
    """Mixin for `ltlswarm.actors.base.Actor` subclasses (uses actor_id, keys, now, publish)."""

    actor_id: str
    keys: Any
    now: Callable[[], float]
    publish: Callable[[str, Message], None]

    def raise_event(self, kind: str, subject: str, detail: str, group: str = "") -> AdaptationEvent:
        """Publish an AdaptationEvent of `kind` about `subject` (see the module docstring)."""
        if not hasattr(self, "_incarnation"):
            self._incarnation = uuid.uuid4().hex[:10]
        self._event_seq = getattr(self, "_event_seq", 0) + 1
        event = AdaptationEvent(
            event_id=f"{self.actor_id}.{self._incarnation}.{self._event_seq}",
            kind=kind,  # type: ignore[arg-type]
            source=self.actor_id,
            subject=subject,
            time=max(0.0, self.now()),
            group_id=group,
            detail=detail[:MAX_DETAIL],
        )
        self.publish(self.keys.event(kind), event)
        return event

    def report_timing(self, module: str, trigger: str, duration_s: float) -> ModuleTiming:
        """Publish one ModuleTiming of `module` woken by `trigger`."""
        timing = ModuleTiming(
            actor_id=self.actor_id,
            module=module,
            duration_s=max(0.0, duration_s),
            time=max(0.0, self.now()),
            trigger=trigger,
        )
        self.publish(self.keys.metrics(self.actor_id), timing)
        return timing
