"""The group's plan at the edge: the cloud's `GroupPlan`s and every group's task statuses.

A new revision brings tasks (`assigned`; a task's `blocks`, the tasks waiting for it, is
its subtasks' priority) and withdraws those it no longer lists. A task whose `after` have
all started (any group's task_status running or completed: the declared missions' start
order; the cloud drops ended ones from `after`) and whose `after_end` have all ended
(completed, failed or cancelled: a rule that waits for a task to be done) is released:
generated, or, when it was staged, its held acting steps planned. A task still waiting is
staged: generated at once, only its observing prefix (the domain's preparatory skills) may
run until its predecessors have started.
A released task not started yet whose new revision adds predecessors is held again; so is
one whose type the domain's declared missions order after a task just found anywhere
(`on_instance`: held at once, the cloud's next revision says for how long).
"""

from __future__ import annotations

from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.edge.assignment import assign, withdraw
from ltlswarm.planners.edge.base import STARTED, EdgeBase
from ltlswarm.planners.edge.generation import generate
from ltlswarm.planners.edge.schemes import acting_steps
from ltlswarm.planners.edge.tasks import EdgeTask
from ltlswarm.protocols.messages import GroupPlan, TaskInstance
from ltlswarm.protocols.mission import TaskStatus

NOT_STARTED = ("assigned", "generating", "scheduled")  # no step dispatched since released
# ... and so does one that will never start (the cloud also drops those from `after`)
RELEASING = (*STARTED, "failed", "cancelled")
ENDED = ("completed", "failed", "cancelled")  # what releases a task's `after_end`


def may_start(edge: EdgeBase, task: EdgeTask) -> bool:
    """Whether every task `task` waits for has started (`after`), or ended (`after_end`)."""
    states = edge.task_states
    return (all(states.get(dep) in RELEASING for dep in task.after)
            and all(states.get(dep) in ENDED for dep in task.after_end))


def on_plan(edge: EdgeBase, plan: GroupPlan) -> None:
    """A new revision of our group's plan."""
    listed = {planned.task_id for planned in plan.tasks}
    for planned in plan.tasks:
        task = edge.tasks.get(planned.task_id)
        if task is None:
            task = new_task(edge, planned.task_id, planned.proposition)
            if task is None:
                continue
            edge.tasks[task.task_id] = task
            edge.status(task, "assigned", f"plan {plan.plan_id} rev {plan.revision}")
        # what the edge saw found meanwhile stays, whatever an older revision says
        after = tuple(dict.fromkeys((*planned.after, *task.pre_held)))
        news = set(after) - set(task.after) or set(planned.after_end) - set(task.after_end)
        task.after_end = tuple(planned.after_end)
        if not task.released:
            task.after = after
        elif task.state in NOT_STARTED and news:
            hold_again(edge, task, after)
        task.tried = tuple(planned.tried)
        if task.blocks != planned.blocks:
            task.blocks = planned.blocks
            if edge.dispatcher.set_priority(task.task_id, task.priority):
                edge.log("info", "edge.task_priority", task=task.task_id, priority=task.priority)
    for task in edge.tasks.values():
        if task.open and task.task_id not in listed:
            task.state = "cancelled"  # withdrawn by the cloud (re-allocated, violation)
            withdraw(edge, task)
    release_ready(edge)


def hold_again(edge: EdgeBase, task: EdgeTask, after: tuple[str, ...]) -> None:
    """A released task not started yet must wait after all (the cloud found a task it
    must follow, e.g. a rescue): its acting steps are held again until `after` have
    started (or ended; `after_end`: ended)."""
    task.after = after
    if may_start(edge, task):
        return
    task.released, task.staged = False, True  # its generation has begun: no second one
    mine = [sid for sid in task.steps if sid in edge.dispatcher.subtasks]
    specs = [{"id": sid, "skill": edge.dispatcher.subtasks[sid].skill,
              "after": list(edge.dispatcher.subtasks[sid].after)} for sid in mine]
    # generated: hold its acting steps now (else its generation holds them when it ends)
    held = edge.dispatcher.hold(task.task_id, acting_steps(specs, edge.domain.preparatory_skills))
    edge.log("info", "edge.task_held_again", task=task.task_id, held=len(held),
             waits_for=list(after))


def on_instance(edge: EdgeBase, msg: TaskInstance) -> None:
    """A task found by any group: if the domain's declared missions make one of our tasks
    that has not started wait for its type, hold that task at once — without waiting the
    round trip to the cloud, whose next plan says what it must really wait for."""
    if msg.task_id in edge.instances:
        return
    edge.instances[msg.task_id] = msg
    found = proposition_of(edge, msg.task_type)
    if found is None:
        return
    for task in edge.tasks.values():
        if (not task.open or task.state not in NOT_STARTED or task.task_id == msg.task_id
                or msg.task_id in task.after
                or (found, proposition_of(edge, task.task_type)) not in edge.type_order):
            continue
        after = (*task.after, msg.task_id)
        task.pre_held = (*task.pre_held, msg.task_id)
        edge.log("info", "edge.task_waits_for_new", task=task.task_id, new=msg.task_id)
        if task.released:
            hold_again(edge, task, after)
        else:
            task.after = after


def proposition_of(edge: EdgeBase, task_type: str) -> str | None:
    """The domain's proposition abbreviation of a task type (None: not a known task)."""
    try:
        return edge.domain.task(task_type).proposition
    except KeyError:
        return None


def new_task(edge: EdgeBase, task_id: str, proposition: str) -> EdgeTask | None:
    """The edge's record of a planned task (None: its instance or type is unknown here)."""
    instance = edge.instances.get(task_id)
    if instance is None:
        edge.log("warning", "edge.unknown_task", task_id=task_id)
        return None
    task_type = edge.domain.canonical_feature(instance.task_type) or instance.task_type
    if task_type not in edge.domain.feature_types:
        edge.log("warning", "edge.unknown_task_type", task_id=task_id, type=task_type)
        return None
    return EdgeTask(task_id, task_type, proposition or instance.proposition,
                    (instance.position.x, instance.position.y))


def on_task_status(edge: EdgeBase, status: TaskStatus) -> None:
    """Any group's task status: precedence bookkeeping; the cloud may cancel ours."""
    edge.task_states[status.task_id] = status.state
    if status.state not in ("escalated", "cancelled") or (
            edge.task_groups.get(status.task_id, ("", ""))[0] == status.group_id):
        edge.task_groups[status.task_id] = (status.group_id, status.state)
    task = edge.tasks.get(status.task_id)
    if status.state == "cancelled" and task is not None and task.open:
        task.state = "cancelled"
        withdraw(edge, task)
    if status.state in RELEASING:
        release_ready(edge)


def release_ready(edge: EdgeBase) -> None:
    """Release the tasks whose `after` have all started; stage the others (see above)."""
    for task in edge.tasks.values():
        if not task.open or task.released:
            continue
        if may_start(edge, task):
            task.released = True
            if not task.staged:
                edge.start(generate(edge, task, "group_plan"), f"generate {task.task_id}")
                continue
            held = edge.dispatcher.release_held(task.task_id)
            edge.log("info", "edge.task_released", task=task.task_id, held=len(held))
            if any(edge.dispatcher.state.get(sid) in ("dispatched", "done")
                   for sid in task.steps) and task.state == "scheduled":
                edge.status(task, "running", "predecessors done; preparation under way")
            if held:
                edge.start(assign(edge, rolling.Tick(max(0.0, edge.now)), "group_plan"),
                           f"release {task.task_id}")
        elif not task.staged and edge.domain.preparatory_skills:
            task.staged = True
            edge.start(generate(edge, task, "group_plan"), f"stage {task.task_id}")
