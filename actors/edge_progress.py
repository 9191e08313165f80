"""Progress handling of the mission edge (a mixin of `MissionEdge`).

`on_progress` turns member reports into dispatcher events (a subtask is done when all its
robots succeeded; the world's `completed` completes the task at once); `subtask_failed`
retries, abandons the scheme, recognises false detections and exploration timeouts
(`_exploration_failed` asks the operator: backup scheme, extend or abandon); `_withdraw`
withdraws a finished or cancelled task from the dispatcher (`withdraw_task`: its pending
subtasks are never sent); `_recall` voids a recalled round.
"""

from __future__ import annotations

from typing import Any

from ltlswarm.actors.edge_parts import EdgeTask
from ltlswarm.planners.assignment import rolling
from ltlswarm.planners.assignment.rolling import RollingDispatcher
from ltlswarm.protocols.messages import DispatchCancel, Progress

MAX_ATTEMPTS = 2  # per subtask before its scheme is abandoned


class EdgeProgress:
    """Mixed into `MissionEdge` (uses sent, round, world_done, dispatcher, tasks and its
    assign / status / ask / job / next_scheme / open_schemes / _event methods)."""

    sent: dict[str, tuple[str, str]]
    group: str
    keys: Any
    round: dict[str, set[str]]
    world_done: set[str]
    dispatcher: RollingDispatcher
    tasks: dict[str, EdgeTask]
    log: Any

    async def on_progress(self, progress: Progress) -> None:
        """A member's report on a subtask we dispatched."""
        sent = self.sent.get(progress.dispatch_id)
        if sent is None or progress.state in ("pending", "running"):
            return
        subtask_id, robot = sent
        del self.sent[progress.dispatch_id]
        waiting = self.round.get(subtask_id)
        if waiting is None or robot not in waiting or subtask_id not in self.dispatcher.running:
            return  # a stale round (re-planned after a robot failure)
        now = max(0.0, self.now())
        if progress.state == "succeeded":
            waiting.discard(robot)
            if progress.detail == "completed":
                self.world_done.add(self.dispatcher.subtasks[subtask_id].task or "")
            if not waiting:
                del self.round[subtask_id]
                confirmed = self.dispatcher.subtasks[subtask_id].task in self.world_done
                if confirmed:  # complete and withdraw first: the re-plan sends no follow-up
                    self._check_completed(subtask_id)
                await self.assign(rolling.SubtaskCompleted(now, subtask_id), "progress")
                if not confirmed:
                    self._check_completed(subtask_id)
            return
        del self.round[subtask_id]
        await self.subtask_failed(subtask_id, progress.detail or progress.state)

    async def subtask_failed(self, subtask_id: str, detail: str) -> None:
        """A subtask failed: retry, switch scheme, or ask the operator (explorations)."""
        spec = self.dispatcher.subtasks[subtask_id]
        task = self.tasks.get(spec.task or "")
        now = max(0.0, self.now())
        if task is None or not task.open:  # stopped because its task closed: no failure
            await self.assign(rolling.SubtaskFailed(now, subtask_id, retry=False), "progress")
            return
        self._event("subtask_failed", subtask_id, detail[:200])
        if detail.startswith("exploration_timeout"):
            await self.assign(
                rolling.SubtaskFailed(now, subtask_id, retry=False), "exploration_timeout"
            )
            self._event("exploration_timeout", task.task_id, detail)
            self.job(self._exploration_failed(task, subtask_id), "exploration_failure")
            return
        if "has no use on" in detail:  # the world says the target is a resource
            task.state = "failed"
            self.status(task, "failed", f"false detection: {detail}")
            await self.assign(rolling.SubtaskFailed(now, subtask_id, retry=False), "progress")
            self._withdraw(task, "false detection")
            return
        task.failures[subtask_id] += 1
        retry = task.failures[subtask_id] < MAX_ATTEMPTS
        await self.assign(rolling.SubtaskFailed(now, subtask_id, retry=retry), "progress")
        if not retry:
            if resource := self._resource_of(subtask_id):
                task.unavailable.add(resource)
            if not self.open_schemes(task):
                await self.next_scheme(task, "subtask_failed")

    async def _exploration_failed(self, task: EdgeTask, subtask_id: str) -> None:
        resource = self._resource_of(subtask_id) or ""
        answer = await self.ask(
            "exploration_failure",
            task.task_id,
            f"exploration for {resource} near task {task.task_id} found nothing",
            {"task_id": task.task_id, "resource": resource},
        )
        if not task.open:
            return  # finished or cancelled while the operator was asked
        if answer.choice == "abandon":
            self.status(task, "failed", f"exploration for {resource} failed; abandoned")
            task.state = "failed"
            return
        if answer.choice == "extend":
            failed = self.dispatcher.subtasks[subtask_id].scheme
            task.schemes = [s for s in task.schemes if failed and failed.startswith(s.scheme_id)]
            await self.next_scheme(task, "exploration_timeout")
            return
        task.unavailable.add(resource)
        if not self.open_schemes(task):  # no backup left in the dispatcher: regenerate
            await self.next_scheme(task, "exploration_timeout")

    def _withdraw(self, task: EdgeTask, reason: str = "") -> None:
        """Withdraw the task from the dispatcher (nothing more of it is sent); a task with
        no subtasks there yet (cancelled before its schemes) has nothing to withdraw."""
        try:
            withdrawal = self.dispatcher.withdraw_task(task.task_id, reason or task.state)
        except rolling.RollingError:
            self.log.debug("edge.withdraw_nothing", task=task.task_id, reason=reason)
            return
        running = set(withdrawal.running)  # its robots stop; their cancelled reports free them
        for dispatch_id, (subtask_id, robot) in list(self.sent.items()):
            if subtask_id in running:
                self._take_back(dispatch_id, robot, f"task {task.task_id} withdrawn: {reason}")

    def _check_completed(self, subtask_id: str) -> None:
        spec = self.dispatcher.subtasks[subtask_id]
        task = self.tasks.get(spec.task or "")
        if task is None or not task.open:
            return
        mates = [
            s
            for s in self.dispatcher.subtasks.values()
            if s.task == spec.task and s.scheme == spec.scheme
        ]
        if task.task_id in self.world_done:  # the world confirms it: the rest is follow-up
            task.state = "completed"
            self.status(
                task,
                "completed",
                f"done by {spec.id} (scheme {spec.scheme})",
                scheme_id=spec.scheme or "",
            )
            self._withdraw(task, "completed (the world confirms it)")
            return
        if all(self.dispatcher.state[s.id] == "done" for s in mates):
            task.state = "completed"
            self.status(
                task, "completed", f"scheme {spec.scheme} done", scheme_id=spec.scheme or ""
            )

    def _recall(self, recall: Any) -> None:
        """A dispatched subtask is withdrawn (a predecessor runs again): forget its round,
        so the robots' reports on it are ignored, and take the orders back (the robots stop
        it instead of walking on to a site where it cannot happen yet); they get new
        orders when re-planned."""
        self.round.pop(recall.subtask, None)
        for dispatch_id, (subtask_id, robot) in list(self.sent.items()):
            if subtask_id == recall.subtask:
                del self.sent[dispatch_id]
                self._take_back(dispatch_id, robot, f"recalled: {recall.subtask} re-planned")

    def _take_back(self, dispatch_id: str, robot: str, reason: str) -> None:
        """Tell `robot` to stop the order `dispatch_id` (DispatchCancel, reliable)."""
        cancel = DispatchCancel(
            dispatch_id=dispatch_id,
            robot_id=robot,
            group_id=self.group,
            reason=reason[:200],
            time=max(0.0, self.now()),
        )
        self.send(self.keys.dispatch(self.group, robot), cancel, to=robot)
