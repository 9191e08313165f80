"""A deterministic executor for the rolling dispatcher: tests and the benchmark drive it.

Every dispatched subtask completes at its planned end (or fails, when a script says so);
tasks arrive at given times, and may be withdrawn at given times (`withdraw_task`, then a
re-plan as a `Tick`). `run` feeds the events to a `RollingDispatcher` in time order and
returns the executed trace, which the independent checker can verify as one schedule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ltlswarm.planners.assignment.instance import ScheduledSubtask
from ltlswarm.planners.assignment.rolling import (
    Event,
    RollingDispatcher,
    SubtaskCompleted,
    SubtaskFailed,
    TaskAdded,
    Tick,
    Withdrawal,
)


@dataclass
class Trace:
    """What was executed: the dispatch of each completed subtask, the failures, the solves."""

    executed: dict[str, ScheduledSubtask] = field(default_factory=dict)
    failed: list[str] = field(default_factory=list)
    withdrawals: list[Withdrawal] = field(default_factory=list)
    solves: list[tuple[float, str, float, int]] = field(default_factory=list)  # t, status, s, n


def run(dispatcher: RollingDispatcher, arrivals: list[tuple[float, list[dict[str, Any]]]], *,
        fails: Callable[[ScheduledSubtask], bool] | None = None, retry: bool = True,
        interrupts: list[tuple[float, Event]] | None = None,
        withdrawals: list[tuple[float, str]] | None = None, limit: int = 10_000) -> Trace:
    """Drive `dispatcher` until nothing is pending or running; return the trace.
    `withdrawals`: (time, task id) pairs, withdrawn at that time before a re-plan."""
    trace = Trace()
    fails = fails or (lambda d: False)
    queue: list[tuple[float, int, Event, ScheduledSubtask | None]] = [
        (t, i, TaskAdded(t, tuple(subtasks)), None) for i, (t, subtasks) in enumerate(arrivals)
    ]
    queue += [(t, 10_000 + i, e, None) for i, (t, e) in enumerate(interrupts or [])]
    withdraw_at = {15_000 + i: task for i, (_, task) in enumerate(withdrawals or [])}
    queue += [(t, 15_000 + i, Tick(t), None) for i, (t, _) in enumerate(withdrawals or [])]
    counter = 20_000
    last_plan = None
    for _ in range(limit):
        if not queue:
            break
        queue.sort(key=lambda item: (item[0], item[1]))
        _, order, event, origin = queue.pop(0)
        if order in withdraw_at:
            withdrawal = dispatcher.withdraw_task(withdraw_at[order], "scripted", time=event.time)
            trace.withdrawals.append(withdrawal)
        if origin is not None:
            running = dispatcher.running.get(origin.subtask)
            if running is None or (running.robots, running.start) != (origin.robots, origin.start):
                continue  # superseded: its robot failed and the subtask was re-planned
            if isinstance(event, SubtaskCompleted):
                trace.executed[origin.subtask] = origin
        decisions = dispatcher.update(event)
        if dispatcher.plan is not None and dispatcher.plan is not last_plan:
            plan = last_plan = dispatcher.plan
            trace.solves.append((event.time, plan.status, plan.solve_seconds, len(plan.schedule)))
        for decision in decisions:
            if not isinstance(decision, ScheduledSubtask):
                continue  # a Recall: the withdrawn dispatch's completion is skipped above
            counter += 1
            if fails(decision) and decision.subtask not in trace.failed:
                trace.failed.append(decision.subtask)
                queue.append((decision.end, counter,
                              SubtaskFailed(decision.end, decision.subtask, retry), decision))
            else:
                queue.append((decision.end, counter,
                              SubtaskCompleted(decision.end, decision.subtask), decision))
    return trace
