"""Progress at the edge: robots' reports become dispatcher events and task completions.

A subtask is done when all its robots succeeded; a task is completed only when the world
says so (a robot's `completed`, read off the world's state; the rest of its scheme is
follow-up) and failed when its scheme ran to its end without that; a failure is retried,
abandons its scheme (another scheme or a regeneration follows), is recognised as a false
detection (the world says the target is a resource) or, for a search that found nothing,
raises `exploration_timeout` and asks the operator (`exploration_failure`: backup scheme,
extend or abandon).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge.assignment import assign, withdraw
from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.generation import next_scheme
from ltlswarm.planners.edge.policy import open_schemes, resource_of
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.protocols.messages import Progress

MAX_ATTEMPTS = 2  # per subtask before its scheme is abandoned
Flow = Generator[Any, Any, None]


def on_progress(edge: EdgeBase, progress: Progress) -> Flow:
    """A member's report on a subtask we dispatched."""
    sent = edge.sent.get(progress.dispatch_id)
    if sent is None or progress.state in ("pending", "running"):
        return
    subtask_id, robot = sent
    del edge.sent[progress.dispatch_id]
    waiting = edge.round.get(subtask_id)
    if waiting is None or robot not in waiting or subtask_id not in edge.dispatcher.running:
        return  # a stale round (re-planned after a robot failure)
    now = max(0.0, edge.now)
    current = _same_round(edge, subtask_id)
    if progress.state == "succeeded":
        waiting.discard(robot)
        if progress.detail == "completed":
            edge.world_done.add(edge.dispatcher.subtasks[subtask_id].task or "")
        if not waiting:
            del edge.round[subtask_id]
            confirmed = edge.dispatcher.subtasks[subtask_id].task in edge.world_done
            if confirmed:  # complete and withdraw first: the re-plan sends no follow-up
                check_completed(edge, subtask_id)
            yield from assign(edge, rolling.SubtaskCompleted(now, subtask_id), "progress",
                              current)
            if not confirmed:
                check_completed(edge, subtask_id)
        return
    del edge.round[subtask_id]
    yield from subtask_failed(edge, subtask_id, progress.detail or progress.state, current)


def _same_round(edge: EdgeBase, subtask_id: str) -> Callable[[], bool]:
    """Whether the round of `subtask_id` running now is still the one running when the
    update's turn comes (no partner lost and the step re-planned or sent again since)."""
    started = edge.rounds_started[subtask_id]
    return lambda: (subtask_id in edge.dispatcher.running
                    and edge.rounds_started[subtask_id] == started)


def subtask_failed(edge: EdgeBase, subtask_id: str, detail: str,
                   current: Callable[[], bool] | None = None) -> Flow:
    """A subtask failed: retry, switch scheme, or ask the operator (explorations).
    `current`: see `assign`."""
    spec = edge.dispatcher.subtasks[subtask_id]
    task = edge.tasks.get(spec.task or "")
    now = max(0.0, edge.now)
    if task is None or not task.open:  # stopped because its task closed: no failure
        yield from assign(edge, rolling.SubtaskFailed(now, subtask_id, retry=False), "progress",
                          current)
        return
    edge.raise_event("subtask_failed", subtask_id, detail[:200])
    if detail.startswith("exploration_timeout"):
        yield from assign(edge, rolling.SubtaskFailed(now, subtask_id, retry=False),
                          "exploration_timeout", current)
        edge.raise_event("exploration_timeout", task.task_id, detail)
        edge.start(exploration_failed(edge, task, subtask_id), "exploration_failure")
        return
    if "has no use on" in detail:  # the world says the target is a resource
        task.state = "failed"
        edge.status(task, "failed", f"false detection: {detail}")
        yield from assign(edge, rolling.SubtaskFailed(now, subtask_id, retry=False), "progress",
                          current)
        withdraw(edge, task, "false detection")
        return
    task.failures[subtask_id] += 1
    retry = task.failures[subtask_id] < MAX_ATTEMPTS
    yield from assign(edge, rolling.SubtaskFailed(now, subtask_id, retry=retry), "progress",
                      current)
    if not retry:
        if resource := resource_of(edge, subtask_id):
            task.unavailable.add(resource)
        if not open_schemes(edge, task):
            yield from next_scheme(edge, task, "subtask_failed")


def exploration_failed(edge: EdgeBase, task: EdgeTask, subtask_id: str) -> Flow:
    """A search found nothing: the operator picks backup scheme, extend or abandon."""
    resource = resource_of(edge, subtask_id) or ""
    answer = yield from edge.ask(
        "exploration_failure", task.task_id,
        f"exploration for {resource} near task {task.task_id} found nothing",
        {"task_id": task.task_id, "resource": resource})
    if not task.open:
        return  # finished or cancelled while the operator was asked
    if answer.choice == "abandon":
        edge.status(task, "failed", f"exploration for {resource} failed; abandoned")
        task.state = "failed"
        return
    if answer.choice == "extend":
        failed = edge.dispatcher.subtasks[subtask_id].scheme
        task.schemes = [s for s in task.schemes if failed and failed.startswith(s.scheme_id)]
        yield from next_scheme(edge, task, "exploration_timeout")
        return
    task.unavailable.add(resource)
    if not open_schemes(edge, task):  # no backup left in the dispatcher: regenerate
        yield from next_scheme(edge, task, "exploration_timeout")


def check_completed(edge: EdgeBase, subtask_id: str) -> None:
    """Report the task completed when the world confirms it (a robot's `completed`: the
    world's state shows it done); failed when its scheme ran out without that."""
    spec = edge.dispatcher.subtasks[subtask_id]
    task = edge.tasks.get(spec.task or "")
    if task is None or not task.open:
        return
    mates = [s for s in edge.dispatcher.subtasks.values()
             if s.task == spec.task and s.scheme == spec.scheme]
    if task.task_id in edge.world_done:  # the world confirms it: the rest is follow-up
        task.state = "completed"
        edge.status(task, "completed", f"done by {spec.id} (scheme {spec.scheme})",
                    scheme_id=spec.scheme or "")
        withdraw(edge, task, "completed (the world confirms it)")
        return
    if all(edge.dispatcher.state[s.id] == "done" for s in mates):  # and the world says no
        task.state = "failed"
        edge.status(task, "failed", f"scheme {spec.scheme} ran to its end but the world does "
                    f"not show the task completed", scheme_id=spec.scheme or "")
