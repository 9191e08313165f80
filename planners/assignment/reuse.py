"""Work a scheme need not do again (pure): the done prefix shared by a new scheme.

A task's scheme may repeat steps another scheme of it already did (a regenerated scheme, or a
backup offered beside a scheme that was dropped). `done_prefix` finds them: the edge leaves
them out of a regenerated scheme (`ltlswarm.planners.edge.schemes.without_done_steps`), the
dispatcher counts them done in a backup (`RollingDispatcher`, `credited`). `is_exploration`
tells a search step (never reused) from the others, for both.
"""

from __future__ import annotations

from collections.abc import Collection, Hashable, Mapping, Sequence
from typing import Any, TypeVar

Key = TypeVar("Key", bound=Hashable)
"""What a step does, e.g. (skill, resource)."""


def done_prefix(steps: Sequence[tuple[str, Key | None, Sequence[str]]],
                done: Mapping[Key, Sequence[str]], *, limit: int,
                already_done: Collection[str] = ()) -> dict[str, str]:
    """{step id: the done step it reuses} for the `steps` — (id, key or None for a search,
    predecessors) — that repeat done work: taken in the given order until nothing changes,
    a step whose key matches a done step not used yet (`done`: key -> done step ids) and
    whose predecessors are all `already_done` or reused themselves (a done prefix of the
    DAG). A search (key None) is never reused: it is about
    the resource, not the site. At most `limit` steps are reused (a scheme keeps a step)."""
    left = {key: list(ids) for key, ids in done.items()}
    reused: dict[str, str] = {}
    changed = True
    while changed and len(reused) < limit:
        changed = False
        for step_id, key, after in steps:
            if step_id in reused or key is None or not left.get(key) or len(reused) >= limit:
                continue
            if all(a in reused or a in already_done for a in after):
                reused[step_id] = left[key].pop(0)
                changed = True
    return reused


def is_exploration(spec: Mapping[str, Any]) -> bool:
    """True for an exploration step (the robot searches instead of acting on the task): its
    kind says so (the edge sets it from the domain's exploration skills)."""
    return spec.get("kind") == "exploration"
