"""The cores' process engine (planners/effects.py `Core`): jobs, wake-ups, failures."""

from __future__ import annotations

from typing import Any

from ltlswarm.planners.effects import Await, Compute, Core, Job, Later, Log


class Recorder(Core):
    """A core whose processes note what they saw."""

    def __init__(self) -> None:
        super().__init__("test", stopwatch=lambda: 0.0)
        self.seen: list[Any] = []


def _jobs(effects: list[Any]) -> list[Job]:
    return [e for e in effects if isinstance(e, Job)]


def test_a_compute_becomes_a_job_whose_result_resumes_the_process() -> None:
    core = Recorder()

    def process() -> Any:
        value = yield Compute("task_reasoning", "test", pow, (2, 10))
        core.seen.append(value)

    core.start(process(), "p")
    (job,) = _jobs(core.take_effects())
    assert job.compute.work(*job.compute.args) == 1024 and core.seen == []
    assert core.job_done(job.job_id, 1024, None, now=5.0) == [] and core.seen == [1024]
    assert core.now == 5.0
    assert core.job_done(job.job_id, 1, None, now=6.0) == [] and core.seen == [1024]  # once


def test_a_failed_job_is_raised_inside_its_process() -> None:
    core = Recorder()

    def process() -> Any:
        try:
            yield Compute("m", "t", abs, (-1,))
        except ValueError as error:
            core.seen.append(str(error))

    core.start(process(), "p")
    (job,) = _jobs(core.take_effects())
    core.job_done(job.job_id, None, ValueError("solver died"), now=1.0)
    assert core.seen == ["solver died"] and core.failures == 0


def test_a_process_that_raises_is_counted_and_logged_with_where() -> None:
    """A bug in a process never propagates: failures counts it, and the log line carries
    the traceback (the file and the line), not only the exception's name."""
    core = Recorder()

    def process() -> Any:
        yield Await("never")

    def broken() -> Any:
        raise KeyError("missing")
        yield  # a generator

    core.start(broken(), "broken")
    core.start(process(), "fine")
    (log,) = [e for e in core.take_effects() if isinstance(e, Log)]
    assert core.failures == 1 and log.event == "core.failed" and log.fields["work"] == "broken"
    assert "test_core_processes.py" in log.fields["traceback"]
    assert "KeyError" in log.fields["error"]
    assert core.waiting("never")


def test_waiters_are_woken_in_the_order_they_began_to_wait() -> None:
    core = Recorder()

    def waiter(name: str) -> Any:
        value = yield Await("turn")
        core.seen.append((name, value))

    for name in ("first", "second", "third"):
        core.start(waiter(name), name)
    core.wake("other")  # nobody waits on it
    assert core.seen == [] and core.waiting("turn")
    core.wake("turn", 7)
    assert core.seen == [("first", 7), ("second", 7), ("third", 7)]
    assert not core.waiting("turn")


def test_a_process_yielding_something_else_fails_cleanly() -> None:
    core = Recorder()

    def process() -> Any:
        yield "not an effect"

    core.start(process(), "odd")
    (log,) = core.take_effects()
    assert isinstance(log, Log) and "yielded" in log.fields["error"] and core.failures == 1


def test_later_never_asks_for_a_negative_delay() -> None:
    core = Recorder()
    core.later(-3.0, "tick")
    assert core.take_effects() == [Later(0.0, "tick")]
