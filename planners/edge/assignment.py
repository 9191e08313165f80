"""Subtask assignment at the edge: one dispatcher update at a time, its solve off the loop.

`assign(edge, event, trigger)` is a process: it waits its turn (one update in flight; the
next waits on `Await(DISPATCHER)`), applies `event` to the rolling dispatcher
(`RollingDispatcher.begin`), hands the solve — immutable data only — to a worker thread
as a `Compute` (module subtask_assignment), and with the plan (`finish`) sends each
decision: a `Dispatch` per robot (reliable; partners listed) or a recall (`DispatchCancel`).
While a solve is in flight the dispatcher may be changed on the loop (a withdrawn task, a
new priority); `finish` dispatches only what is still open then. `withdraw` takes a task's
subtasks out of the dispatcher and its running orders back from the robots.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge.base import EdgeBase
from ltlswarm.planners.edge.policy import layer_of, resource_of
from ltlswarm.planners.edge.schemes import subtask_message
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.planners.effects import Await, Compute
from ltlswarm.protocols.messages import Dispatch, DispatchCancel

DISPATCHER = "dispatcher"  # what a waiting update awaits


def _solve(job: rolling.SolveJob) -> Any:
    return job.run()


def assign(edge: EdgeBase, event: Any, trigger: str,
           still_current: Callable[[], bool] | None = None) -> Generator[Any, Any, None]:
    """One dispatcher update (see the module docstring). `still_current`, when given, is
    asked once the update's turn has come: a robot's report that waited behind another
    update (a partner lost, its step planned anew) may be about a round that is over."""
    while edge.dispatcher_busy:
        yield Await(DISPATCHER)
    edge.dispatcher_busy = True
    try:
        if still_current is not None and not still_current():
            edge.log("info", "edge.stale_report", trigger=trigger, update=type(event).__name__,
                     subtask=getattr(event, "subtask", ""))
            return
        edge.refresh_positions()
        try:
            job = edge.dispatcher.begin(event)
        except rolling.RollingError as error:
            edge.log("warning", "edge.dispatcher_refused", error=str(error), trigger=trigger)
            return
        if job is None:
            edge.timing("subtask_assignment", trigger, 0.0)  # an update with nothing to solve
            plan = None
        else:
            try:
                plan = yield Compute("subtask_assignment", trigger, _solve, (job,))
            except Exception as error:  # the solver failed: the event stands, no new plan
                edge.log("error", "edge.solve_failed", error=repr(error), trigger=trigger)
                plan = None
        # the update's decisions go out before the next update may begin: its robots'
        # reports (and `still_current`) must see the rounds this update started
        for decision in edge.dispatcher.finish(plan):
            if isinstance(decision, rolling.Recall):
                recall(edge, decision)
            else:
                send_dispatch(edge, decision)
    finally:
        edge.last_replan = max(0.0, edge.now)
        edge.busy_until = edge.dispatcher.committed_until()
        edge.dispatcher_busy = False
        edge.wake(DISPATCHER)


def send_dispatch(edge: EdgeBase, decision: Any) -> None:
    """Send a scheduled subtask to each of its robots."""
    spec = edge.dispatcher.subtasks[decision.subtask]
    subtask = subtask_message({
        "id": spec.id, "task": spec.task, "skill": spec.skill,
        "robots": len(decision.robots), "duration": spec.duration, "success": spec.success,
        "location": spec.location, "after": spec.after,
        "resource": resource_of(edge, spec.id), "layer": layer_of(edge, spec.id),
        "kind": "exploration" if spec.skill in edge.domain.exploration_skills else "action",
    })
    # a subtask has one round at a time: orders of an earlier round (a robot was lost, the
    # step is planned anew) are over, and their robots' late reports about them (e.g.
    # "superseded by a new dispatch") must not count against the new one
    for dispatch_id, (subtask_id, _) in list(edge.sent.items()):
        if subtask_id == spec.id:
            del edge.sent[dispatch_id]
    edge.round[spec.id] = set(decision.robots)
    edge.rounds_started[spec.id] += 1
    for robot in decision.robots:
        edge.dispatch_seq += 1
        dispatch_id = f"{edge.actor_id}.d{edge.dispatch_seq}"
        edge.sent[dispatch_id] = (spec.id, robot)
        edge.send(edge.keys.dispatch(edge.group, robot), Dispatch(
            dispatch_id=dispatch_id, robot_id=robot, group_id=edge.group, subtask=subtask,
            start_at=max(decision.start, 0.0),
            partners=tuple(r for r in decision.robots if r != robot),
            issued_at=max(0.0, edge.now)), to=robot)
    task = edge.tasks.get(spec.task or "")
    if task is not None and task.state == "scheduled" and task.released:
        edge.status(task, "running", f"first subtask {spec.id} dispatched",
                    scheme_id=spec.scheme or "")


def recall(edge: EdgeBase, decision: rolling.Recall) -> None:
    """A dispatched subtask is withdrawn (a predecessor runs again): forget its round, so
    the robots' reports on it are ignored, and take the orders back (the robots stop it
    instead of walking on to a site where it cannot happen yet)."""
    edge.round.pop(decision.subtask, None)
    for dispatch_id, (subtask_id, robot) in list(edge.sent.items()):
        if subtask_id == decision.subtask:
            del edge.sent[dispatch_id]
            take_back(edge, dispatch_id, robot, f"recalled: {decision.subtask} re-planned")


def take_back(edge: EdgeBase, dispatch_id: str, robot: str, reason: str) -> None:
    """Tell `robot` to stop the order `dispatch_id` (DispatchCancel, reliable)."""
    edge.send(edge.keys.dispatch(edge.group, robot), DispatchCancel(
        dispatch_id=dispatch_id, robot_id=robot, group_id=edge.group, reason=reason[:200],
        time=max(0.0, edge.now)), to=robot)


def withdraw(edge: EdgeBase, task: EdgeTask, reason: str = "") -> None:
    """Withdraw the task from the dispatcher (nothing more of it is sent); a task with no
    subtasks there yet (cancelled before its schemes) has nothing to withdraw."""
    try:
        withdrawal = edge.dispatcher.withdraw_task(task.task_id, reason or task.state)
    except rolling.RollingError:
        edge.log("debug", "edge.withdraw_nothing", task=task.task_id, reason=reason)
        return
    running = set(withdrawal.running)  # its robots stop; their cancelled reports free them
    for dispatch_id, (subtask_id, robot) in list(edge.sent.items()):
        if subtask_id in running:
            take_back(edge, dispatch_id, robot, f"task {task.task_id} withdrawn: {reason}")
