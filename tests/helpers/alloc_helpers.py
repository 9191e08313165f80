"""Shared builders for the allocation tests."""

from __future__ import annotations

from ltlswarm.planners.allocation.instance import Group, Instance, Mission, Options, Task


def task(task_id: str, proposition: str, site=(0.0, 0.0), duration=1.0, skills=()) -> Task:
    """A task with defaults that do not matter to the test."""
    return Task(task_id, proposition, tuple(site), float(duration), frozenset(skills),
                proposition)


def group(group_id: str, skills=(), position=(0.0, 0.0), speed=1.0) -> Group:
    """A group with defaults that do not matter to the test."""
    return Group(group_id, frozenset(skills), tuple(position), float(speed))


def instance(missions, tasks, groups, **options) -> Instance:
    """An instance from (id, formula) pairs, tasks and groups."""
    return Instance(tuple(Mission(i, f) for i, f in missions), tuple(tasks), tuple(groups),
                    Options(**options))
