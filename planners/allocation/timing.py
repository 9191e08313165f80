"""Timing of partial plans: the earliest schedule, extended one appended task at a time.

A plan is a trace: the sequence of (task, group) steps in the order the tasks complete.
Each group executes its own tasks in trace order. The constraints (all of them, the LP of
`schedule_lp` states the same ones) are, for the k-th step, task t on group m:

- start(t) >= end of m's previous task + travel from its site (or from the group's position
  and `available_at` for the first task);
- start(t) >= m's `ready_for(t)`: the group's robots with a skill t needs are committed until
  then (`Group.skill_ready`);
- end(t) >= end of step k-1: completions happen in trace order, so the monitor sees the
  letters in the order the automata were advanced (ties complete in trace order);
- R-poset synchronisation (`SyncConstraints`): start(t) >= start of every earlier task whose
  proposition must precede t's, and >= end of every earlier task exclusive with t's.

Every constraint bounds a later step from below by an earlier one, so the earliest
schedule (each start as small as the bounds allow) is the LP optimum for every end time at
once; appending a step updates it in O(1) plus the number of sync partners.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ltlswarm.planners.allocation.instance import Group, Task
from ltlswarm.planners.allocation.missions import SyncConstraints


@dataclass(frozen=True)
class TimingState:
    """What the schedule of a partial plan leaves for the next appended task."""

    ready: tuple[float, ...]
    """Per group: end of its last task (T_m), or available_at."""
    where: tuple[tuple[float, float], ...]
    """Per group: site of its last task, or its start position."""
    cost: tuple[float, ...]
    """Per group: travel plus work seconds so far (C_m)."""
    last_end: float
    """End time of the latest completion in the trace."""
    sync_start: tuple[float, ...]
    """Per synchronised proposition: latest start of a task of it so far (0 if none)."""
    sync_end: tuple[float, ...]
    """Per synchronised proposition: latest end of a task of it so far (0 if none)."""

    @property
    def makespan(self) -> float:
        """max_m T_m."""
        return max(self.ready, default=0.0)


@dataclass(frozen=True)
class ScheduledTask:
    """One task of a plan with its times."""

    task_id: str
    group_id: str
    start: float
    end: float
    travel: float


class SyncIndex:
    """Precomputed look-ups of which earlier times bound a proposition's start."""

    def __init__(self, sync: SyncConstraints) -> None:
        self.sync = sync
        self.props: tuple[str, ...] = tuple(sorted(sync.propositions))
        index = {p: i for i, p in enumerate(self.props)}
        self.slot: dict[str, int] = index
        self.after_start: dict[str, tuple[int, ...]] = {}
        self.after_end: dict[str, tuple[int, ...]] = {}
        for p in self.props:
            self.after_start[p] = tuple(index[a] for a, b in sync.precedence if b == p and a != p)
            self.after_end[p] = tuple(index[a] for a, b in sync.exclusion if b == p and a != p)


def initial_timing(groups: Sequence[Group], sync: SyncIndex) -> TimingState:
    """The timing state of the empty plan."""
    zeros = tuple(0.0 for _ in sync.props)
    return TimingState(
        ready=tuple(g.available_at for g in groups),
        where=tuple(g.position for g in groups),
        cost=tuple(0.0 for _ in groups),
        last_end=0.0,
        sync_start=zeros,
        sync_end=zeros,
    )


def earliest_start(
    state: TimingState, task: Task, group_index: int, group: Group, sync: SyncIndex
) -> tuple[float, float]:
    """(earliest start, travel time) of `task` appended to group `group_index`."""
    travel = group.travel_time(state.where[group_index], task.site)
    start = max(state.ready[group_index] + travel, state.last_end - task.duration,
                group.ready_for(task), 0.0)
    proposition = task.proposition
    if proposition in sync.slot:
        for other in sync.after_start[proposition]:
            start = max(start, state.sync_start[other])
        for other in sync.after_end[proposition]:
            start = max(start, state.sync_end[other])
    return start, travel


def append_step(
    state: TimingState, task: Task, group_index: int, group: Group, sync: SyncIndex
) -> tuple[TimingState, float, float, float]:
    """Append `task` to group `group_index`; returns (new state, start, end, travel)."""
    start, travel = earliest_start(state, task, group_index, group, sync)
    slot = sync.slot.get(task.proposition)
    end = start + task.duration
    ready = list(state.ready)
    ready[group_index] = end
    where = list(state.where)
    where[group_index] = task.site
    cost = list(state.cost)
    cost[group_index] += travel + task.duration
    sync_start, sync_end = state.sync_start, state.sync_end
    if slot is not None:
        starts, ends = list(sync_start), list(sync_end)
        starts[slot] = max(starts[slot], start)
        ends[slot] = max(ends[slot], end)
        sync_start, sync_end = tuple(starts), tuple(ends)
    new_state = TimingState(tuple(ready), tuple(where), tuple(cost), end, sync_start, sync_end)
    return new_state, start, end, travel


def earliest_schedule(
    tasks: Sequence[Task],
    groups: Sequence[Group],
    steps: Sequence[tuple[int, int]],
    sync: SyncConstraints,
) -> tuple[list[ScheduledTask], TimingState]:
    """The earliest schedule of a whole trace of (task index, group index) steps."""
    index = SyncIndex(sync)
    state = initial_timing(groups, index)
    scheduled: list[ScheduledTask] = []
    for task_index, group_index in steps:
        task, group = tasks[task_index], groups[group_index]
        state, start, end, travel = append_step(state, task, group_index, group, index)
        scheduled.append(ScheduledTask(task.id, group.id, start, end, travel))
    return scheduled, state
