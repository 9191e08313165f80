"""The mission cloud under faults: a lost edge, lost robots, a crash under the supervisor,
random traffic (the cloud actor on the in-memory bus, in virtual time)."""

from __future__ import annotations

import asyncio

import pytest

from ltlswarm.actors.cloud.actor import CloudActor
from ltlswarm.actors.runtime.actor import Actor
from ltlswarm.actors.runtime.supervisor import RestartPolicy, Supervisor
from ltlswarm.protocols.messages import GroupPlan
from ltlswarm.protocols.mission import MissionStatus, TaskStatus
from ltlswarm.protocols.telemetry import GroupStatus, MemberStatus

from helpers.cloud_helpers import (
    Probe,
    Running,
    cloud_settings,
    fast_clock,
    small_swarm,
    two_sessions,
)

pytestmark = [pytest.mark.virtual_time, pytest.mark.timeout(60)]


class FakeEdge(Actor):
    """Alive with a heartbeat, like an edge; does nothing else."""

    role = "edge"

    async def on_start(self) -> None:
        self.start_heartbeat(0.2)


class FakeRobot(Actor):
    """Alive, like a robot."""

    role = "robot"


class BusyDogsEdge(FakeEdge):
    """An edge whose legged robots are committed for a long time (GroupStatus.free_at)."""

    def __init__(self, actor_id: str, group: str, members: tuple[str, ...], **kw) -> None:
        super().__init__(actor_id, **kw)
        self.group, self.members = group, members

    async def on_start(self) -> None:
        await super().on_start()
        self.every(0.1, self._status)

    def _status(self) -> None:
        now = max(0.0, self.now())
        members = tuple(
            MemberStatus(robot_id=r, alive=True, last_seen=now, mode="working",
                         free_at=now + 5000.0 if "_dog" in r else now)
            for r in self.members)
        self.publish(self.keys.group_status(self.group),
                     GroupStatus(group_id=self.group, edge_id=self.actor_id, time=now,
                                 members=members))


def _cloud(roster, clock, tmp_path, grace: float = 3.0, kind: type = CloudActor) -> CloudActor:
    """A cloud storing in `tmp_path`; a lost edge gets exactly `grace` simulated seconds."""
    settings = cloud_settings(roster, batch_window_s=1.0, allocation_budget_s=0.1,
                              escalation_budget_s=0.05, ask_operator_new_types=False,
                              edge_grace_s=grace)
    return kind(roster, settings, store_path=tmp_path / "cloud.sqlite", clock=clock)


def _latest(probe: Probe) -> dict[str, tuple[str, object]]:
    latest: dict[str, GroupPlan] = {}
    for plan in probe.of(GroupPlan):
        if plan.revision >= latest.get(plan.group_id, plan).revision:
            latest[plan.group_id] = plan
    return {t.task_id: (g, t) for g, p in latest.items() for t in p.tasks}


@pytest.mark.parametrize("comes_back", [False, True], ids=["gone", "back_in_grace"])
async def test_lost_edge_moves_its_tasks_to_the_other_group(tmp_path, comes_back):
    """Edge of g1 gone past the grace period: its open tasks move to g2; back in time: not."""
    roster = small_swarm("faults-edge")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        edges = {e.group: running.start(FakeEdge(e.edge_id, keys=keys, clock=clock), second)
                 for e in roster.edges}
        cloud = running.start(_cloud(roster, clock, tmp_path, 30.0 if comes_back else 3.0),
                              first)
        members = cloud.core.members
        await probe.until(lambda: {"edge-g1", "edge-g2"} <= set(members.healthy))
        for k in range(3):  # near g1's base: the search puts them on g1
            probe.task(f"T{k}", "damaged_tank", 1.0 + k, 1.0, "g1_uav0")
        await probe.until(lambda: len(_latest(probe)) == 3)
        on_g1 = [t for t, (g, _) in _latest(probe).items() if g == "g1"]
        assert on_g1
        await running.stop(edges["g1"])
        await probe.until(lambda: "edge-g1" in members.lost)
        if comes_back:
            running.start(FakeEdge("edge-g1", keys=keys, clock=clock), second)
            await probe.until(lambda: "edge-g1" in members.healthy)
            await asyncio.sleep(3.5)  # past the 30 s (3 s wall) grace
            assert [t for t, (g, _) in _latest(probe).items() if g == "g1"] == on_g1
            assert all(cloud.core.tasks[t].tried == () for t in on_g1)
        else:
            await probe.until(lambda: all(g == "g2" for g, _ in _latest(probe).values())
                              and len(_latest(probe)) == 3)
            assert all(cloud.core.tasks[t].tried == ("g1",) for t in on_g1)
        await running.stop_all()


@pytest.mark.parametrize(
    ("task_type", "dogs_busy", "expected"),
    [("damaged_tank", False, "g1"), ("damaged_tank", True, "g2"),
     ("high_temp_liquid_flame", True, "g1")],
    ids=["repair-dogs-free", "repair-dogs-busy", "fire-dogs-busy"],
)
async def test_a_group_whose_dogs_are_committed_gets_no_dog_task(
    tmp_path, task_type, dogs_busy, expected
):
    """A repair next to g1's base goes to g1 while its dogs are free; when g1's edge reports
    its dogs committed for 5000 s (GroupStatus free_at), it goes to g2, 100 m on, whose dogs
    are free. A fire, which needs no dog, still goes to g1."""
    roster = small_swarm("faults-dogs")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        members = tuple(r.robot_id for r in roster.members("g1"))
        g1 = (BusyDogsEdge("edge-g1", "g1", members, keys=keys, clock=clock) if dogs_busy
              else FakeEdge("edge-g1", keys=keys, clock=clock))
        running.start(g1, second)
        running.start(FakeEdge("edge-g2", keys=keys, clock=clock), second)
        cloud = running.start(_cloud(roster, clock, tmp_path), first)
        await probe.until(lambda: {"edge-g1", "edge-g2"} <= set(cloud.core.members.healthy))
        if dogs_busy:
            await probe.until(lambda: "g1" in cloud.core.groups)
        probe.task("T0", task_type, 1.0, 1.0, "g1_uav0")
        await probe.until(lambda: len(_latest(probe)) == 1)
        assert _latest(probe)["T0"][0] == expected
        await running.stop_all()


async def test_no_live_group_with_the_skill_fails_the_task_with_the_cause(tmp_path):
    """All dogs (the only rescuers) lost: a rescue fails naming the missing skill."""
    roster = small_swarm("faults-dogs")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    dogs = [r.robot_id for r in roster.robots if r.robot_type == "dog"]
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        bodies = [running.start(FakeRobot(d, keys=keys, clock=clock), second) for d in dogs]
        cloud = running.start(_cloud(roster, clock, tmp_path), first)
        members = cloud.core.members
        await probe.until(lambda: set(dogs) <= set(members.healthy))
        for body in bodies:
            await running.stop(body)
        await probe.until(lambda: set(dogs) <= set(members.lost))
        probe.task("T-tp", "trapped_person", 1.0, 1.0, "g1_uav0")
        probe.task("T-tank", "damaged_tank", 2.0, 1.0, "g1_uav0")  # needs fixing: dogs too
        probe.task("T-h2s", "hydrogen_sulfide_leakage", 3.0, 1.0, "g1_uav0")
        failed = await probe.until(lambda: len(probe.of(TaskStatus)) >= 2 and
                                   probe.of(TaskStatus, lambda s: s.state == "failed"))
        assert {s.task_id for s in failed} == {"T-tp", "T-tank"}
        assert any("rescue" in s.detail for s in failed)
        await probe.until(lambda: "T-h2s" in _latest(probe))
        assert _latest(probe)["T-h2s"][1].after == ()  # its rescue never joined the mission
        status = await probe.until(lambda: probe.of(MissionStatus))
        assert status[0].status == "pending"
        await running.stop_all()


class CrashingCloud(CloudActor):
    """Crashes on a TaskStatus whose detail is 'boom' (once per instance)."""

    async def on_receive(self, envelope):
        msg = envelope.message
        if isinstance(msg, TaskStatus) and msg.detail == "boom":
            raise RuntimeError("injected crash")
        return await super().on_receive(envelope)


async def test_supervisor_restart_resumes_from_the_store(tmp_path):
    """A crashed cloud is restarted by the supervisor and carries on from SQLite."""
    roster = small_swarm("faults-crash")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        supervisor = Supervisor(first, keys, RestartPolicy(max_restarts=2, backoff=0.1))
        supervisor.start("cloud", lambda: _cloud(roster, clock, tmp_path, kind=CrashingCloud))
        await probe.until(lambda: supervisor.actors.get("cloud") is not None
                          and supervisor.actors["cloud"].subscribed)
        await asyncio.sleep(0.3)
        probe.task("T-tp", "trapped_person", 1.0, 1.0, "g1_uav0")
        probe.task("T-af", "alkane_gas_flame", 2.0, 1.0, "g1_uav0")
        await probe.until(lambda: len(_latest(probe)) == 2)
        group = _latest(probe)["T-tp"][0]
        probe.status("T-tp", group, "completed")
        await probe.until(lambda: probe.of(MissionStatus, lambda m: m.trace == ("tp_1",)))
        first_instance = supervisor.actors["cloud"]
        probe.status("T-af", _latest(probe)["T-af"][0], "running", detail="boom")
        await probe.until(lambda: supervisor.failures and supervisor.actors.get("cloud")
                          not in (None, first_instance) and supervisor.actors["cloud"].subscribed)
        again = supervisor.actors["cloud"]
        await asyncio.sleep(0.3)  # it has read its store
        assert again.core.missions["m1"].trace == ["tp_1"]
        assert again.core.tasks["T-tp"].state == "completed"
        probe.status("T-af", _latest(probe)["T-af"][0], "completed")
        done = await probe.until(lambda: probe.of(MissionStatus, lambda m: m.status == "satisfied"))
        assert done[0].trace == ("tp_1", "af_1")
        await supervisor.stop_all()
        await running.stop_all()


@pytest.mark.parametrize("seed", [1, 8])
async def test_random_valid_traffic_never_stops_the_cloud(tmp_path, seed):
    """150 random (schema-valid, semantically wild) messages: the cloud keeps working."""
    import random

    from ltlswarm.protocols.messages import MissionSpec, OperatorResponse, Position, TaskInstance
    from ltlswarm.protocols.mission import ResourceReport

    from helpers.cloud_helpers import domain

    rng = random.Random(seed)
    types = [*domain().task_types(), "alien_goo", "x"]
    skills = [*domain().skills, "teleportation"]
    states = ["assigned", "generating", "scheduled", "running", "completed", "failed",
              "escalated", "cancelled"]
    tokens = ["tp_1", "af_2", "F", "G", "U", "!", "&", "|", "(", ")", "htlf_3", "X", "nope_9"]
    roster = small_swarm("faults-random")
    keys, clock = roster.keys, fast_clock(roster.speedup)
    async with two_sessions() as (first, second):
        running = Running()
        probe = running.start(Probe(keys, clock), second)
        cloud = running.start(_cloud(roster, clock, tmp_path), first)
        core = cloud.core
        runner = running.tasks[-1][1]
        await probe.until(lambda: cloud.subscribed)
        await asyncio.sleep(0.3)
        for step in range(150):
            choice = rng.random()
            task_id = f"R{rng.randint(0, 15)}"
            group = rng.choice(["g1", "g2", "g9"])
            if choice < 0.3:
                probe.publish(keys.tasks(), TaskInstance(
                    task_id=task_id, task_type=rng.choice(types), category="other", site="s",
                    position=Position(x=rng.uniform(-50, 1050), y=rng.uniform(-50, 1050)),
                    proposition=rng.choice(["t", "tp_1", "af_99", ""]) or "p",
                    detected_by=rng.choice(["g1_uav0", "ghost"]), detected_at=float(step),
                    attributes={"required_skills": ",".join(rng.sample(skills, 2))}))
            elif choice < 0.75:
                probe.status(task_id, group, rng.choice(states),
                             missing_skills=tuple(rng.sample(skills, rng.randint(0, 2))),
                             detail=rng.choice(["", "x" * 300]))
            elif choice < 0.85:
                formula = " ".join(rng.choice(tokens) for _ in range(rng.randint(1, 9)))
                probe.publish(keys.missions(), MissionSpec(mission_id=f"op{step}",
                                                           formula=formula))
            elif choice < 0.93:
                probe.publish(keys.operator_responses(group), OperatorResponse(
                    request_id=rng.choice(list(core.requests) or ["nothing"]),
                    operator_id="op", decision=rng.choice(["accept", "reject", "edit"]),
                    choice=rng.choice([None, "approve", "bogus"]), edits={"a": "b"},
                    time=float(step)))
            else:
                probe.publish(keys.resources(group), ResourceReport(
                    resource_id=task_id, resource_type="water", position=Position(x=1, y=2),
                    group_id=group, reported_by="r", time=float(step),
                    available=rng.random() < 0.5))
            await asyncio.sleep(0.005)
        await asyncio.sleep(1.5)
        assert not runner.done(), "the cloud stopped"
        probe.task("FINAL", "damaged_tank", 5.0, 5.0, "g1_uav0")
        await probe.until(lambda: "FINAL" in _latest(probe), timeout=15.0)
        for task_id, (group, planned) in _latest(probe).items():
            task = core.tasks[task_id]
            # a plan lists open tasks of its group (a completion needs no new revision)
            assert task.state == "completed" or (task.open and task.group == group), task
            # nothing waits for a task that will never complete
            assert all(core.tasks[a].state not in ("failed", "cancelled") for a in planned.after)
        assert core.failures == 0
        await running.stop_all()


def test_the_deployments_factory_makes_a_cloud_storing_in_the_run_dir(tmp_path):
    """The builder's one cloud factory makes a CloudActor whose repository is the run
    dir's cloud.sqlite, with its settings derived from the roster (a lost edge gets at
    least 10 wall seconds) and the swarm's bases; nothing is opened before it runs."""
    from ltlswarm.actors.deploy.builder import CLOUD_STORE, SCENARIOS, MissionSetup
    from ltlswarm.actors.deploy.parts import factories

    setup = MissionSetup.load(SCENARIOS / "first_run.toml", deployment="faults-build")
    run_dir = tmp_path / "run"
    cloud = factories(setup, run_dir, setup.delivery(run_dir))["cloud"]()
    assert isinstance(cloud, CloudActor)
    assert cloud.store_path == run_dir / CLOUD_STORE and not cloud.store_path.exists()
    settings = cloud.core.settings
    assert settings.edge_grace_s >= 10.0 * setup.roster.speedup
    assert set(settings.group_bases) == set(setup.roster.groups)
    assert cloud.core.roster is setup.roster and cloud.clock is setup.clock
