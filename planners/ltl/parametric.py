"""Missions over task TYPES, kept per task INSTANCE: parametric trace slicing (pure).

A declared mission is an LTL formula over typed event propositions `<event>_<type>`:
`event` is one of `found` (the swarm knows the task: the cloud accepted it), `start` (its
first acting step was dispatched: the edge reported it running), `done` (completed) and
`ended` (failed or cancelled: it will not be completed); `type` is a task type's
proposition abbreviation in the domain (`a`, `b`, ...). Examples (in the manner of the
plant's S1, configs/domain/chemical_plant/missions.toml):

    G(found_a -> F done_a)                        every task of type a found is done
    G(found_a -> (!start_b W (start_a | ended_a))) no task of type b starts while a
                                                  known one of type a has not started

Semantics (docs/ltl.md, "Missions over types"). The mission is split into its conjuncts
(`decompose`); each conjunct, a RULE, binds one instance per type it names. For every
binding — every combination of instances of those types, all found — the rule must hold
on the binding's SLICE of the global trace: the events of the bound instances only, in
the order they happened (time, then arrival), one event per letter `{<event>_<type>}`.
A binding is judged with the rule's Büchi automaton (eq. S28 on the slice):

- `violated`: no continuation of the slice can satisfy the rule (LTL3 ⊥), raised the
  moment the offending event is recorded, with the slice as the offending prefix; a
  report heard later but timed earlier that cures the slice retracts it
  (`take_retracted`);
- `pending`: not violated yet, some instance of it still open;
- at the end (every instance of the binding ended, or `close` at the end of the run): the
  slice followed by nothing forever (slice·∅^ω) is accepted — `satisfied` — or not —
  `unmet` (an obligation such as `F done_a` was never met; no rule was broken).

A mission's verdict is the worst of its bindings' (violated > unmet > pending >
satisfied). What planning must do before a task may start (`blockers`): every binding
in which the letter `start_<type>` now would be violated names the bound instances still
open as the task's predecessors — those whose own start would not lift the block (the
rule waits for them to be done or ended, not just started) also in `Blocked.until_end`;
a binding that would be violated with no open partner left cannot be kept any more
(`Blocked.unkeepable`, the reason says which).

Transitions are memoised per rule over interned state sets, so recording an event costs
one dictionary look-up per binding it touches.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from operator import attrgetter
from typing import Literal

from ltlswarm.planners.ltl.buchi import Buchi, lasso_accepts
from ltlswarm.planners.ltl.mission import decompose
from ltlswarm.planners.ltl.parser import parse
from ltlswarm.planners.ltl.syntax import TRUE, Formula
from ltlswarm.planners.ltl.translate import translate

EventKind = Literal["found", "start", "done", "ended"]
_ORDER = attrgetter("time", "seq")  # how a slice is ordered: when, then arrival
_STAGE = {"found": 0, "start": 1, "done": 2, "ended": 2}  # an instance's events, in order
EVENT_KINDS: tuple[EventKind, ...] = ("found", "start", "done", "ended")
FINAL_KINDS = frozenset({"done", "ended"})
MAX_TYPES_PER_RULE = 3  # bindings are a product of instance counts
Verdict = Literal["satisfied", "pending", "unmet", "violated"]
_WORST: dict[str, int] = {"satisfied": 0, "pending": 1, "unmet": 2, "violated": 3}


class MissionDeclarationError(ValueError):
    """A mission that cannot be declared; the message names the proposition or rule."""


def typed_proposition(name: str) -> tuple[EventKind, str] | None:
    """`start_b` -> ("start", "b"); None when `name` is not `<event>_<type>`."""
    for kind in EVENT_KINDS:
        prefix = kind + "_"
        if name.startswith(prefix) and len(name) > len(prefix):
            return kind, name[len(prefix):]
    return None


def letter_of(kind: str, task_type: str) -> str:
    """The proposition an event of a task of `task_type` makes true."""
    return f"{kind}_{task_type}"


@dataclass(frozen=True)
class Rule:
    """One conjunct of a declared mission and the types it binds (sorted)."""

    mission: str
    index: int
    formula: Formula
    types: tuple[str, ...]

    @property
    def text(self) -> str:
        return str(self.formula)


@dataclass(frozen=True)
class DeclaredMission:
    """A mission over task types: its name, formula text, rules and where it came from."""

    name: str
    formula: str
    rules: tuple[Rule, ...]
    text: str = ""
    source: str = "domain"  # domain (the domain's missions file) or operator

    @property
    def types(self) -> frozenset[str]:
        return frozenset(t for rule in self.rules for t in rule.types)


def declare(name: str, formula: str | Formula, known_types: Collection[str] | None = None,
            *, text: str = "", source: str = "domain") -> DeclaredMission:
    """Check and split a mission over types. Raises `LtlSyntaxError` (with the column)
    for a formula that does not parse and `MissionDeclarationError` for a proposition
    that is not `<event>_<type>`, a type not in `known_types`, a rule naming no type or
    more than MAX_TYPES_PER_RULE types."""
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise MissionDeclarationError(f"mission name {name!r}: letters, digits, _ and - only")
    parsed = parse(formula) if isinstance(formula, str) else formula
    rules: list[Rule] = []
    for index, conjunct in enumerate(c for c in decompose(parsed) if c != TRUE):
        types: set[str] = set()
        for proposition in sorted(conjunct.propositions()):
            typed = typed_proposition(proposition)
            if typed is None:
                raise MissionDeclarationError(
                    f"mission {name}: proposition {proposition!r} is not <event>_<type> "
                    f"(events: {', '.join(EVENT_KINDS)})")
            if known_types is not None and typed[1] not in known_types:
                raise MissionDeclarationError(
                    f"mission {name}: proposition {proposition!r} names the unknown task type "
                    f"{typed[1]!r} (known: {', '.join(sorted(known_types))})")
            types.add(typed[1])
        if not types:
            raise MissionDeclarationError(f"mission {name}: rule {conjunct} names no task type")
        if len(types) > MAX_TYPES_PER_RULE:
            raise MissionDeclarationError(
                f"mission {name}: rule {conjunct} binds {len(types)} types "
                f"({', '.join(sorted(types))}); at most {MAX_TYPES_PER_RULE} — split it into "
                "conjuncts over fewer types")
        rules.append(Rule(name, index, conjunct, tuple(sorted(types))))
    if not rules:
        raise MissionDeclarationError(f"mission {name}: the formula {parsed} demands nothing")
    return DeclaredMission(name, str(parsed), tuple(rules), text, source)


class RuleMachine:
    """A rule's Büchi automaton as a lazily built deterministic machine over state sets:
    state ids are interned sets of Büchi states; transitions and verdicts memoised."""

    def __init__(self, rule: Rule) -> None:
        self.rule = rule
        self.automaton: Buchi = translate(rule.formula)
        self._sets: list[frozenset[int]] = []
        self._ids: dict[frozenset[int], int] = {}
        self.next: dict[tuple[int, str], int] = {}  # (state, letter) -> state, memoised
        self._violated: list[bool] = []
        self._accepts_end: dict[int, bool] = {}
        self.initial = self._intern(self.automaton.initial)

    def _intern(self, states: frozenset[int]) -> int:
        known = self._ids.get(states)
        if known is not None:
            return known
        self._ids[states] = len(self._sets)
        self._sets.append(states)
        self._violated.append(math.isinf(self.automaton.min_distance(states)))
        return len(self._sets) - 1

    def step(self, state: int, letter: str) -> int:
        key = (state, letter)
        target = self.next.get(key)
        if target is None:
            target = self._intern(self.automaton.step(self._sets[state], (letter,)))
            self.next[key] = target
        return target

    def violated(self, state: int) -> bool:
        return self._violated[state]

    def accepts_end(self, state: int) -> bool:
        """Whether the slice read so far, followed by ∅ forever, is accepted."""
        cached = self._accepts_end.get(state)
        if cached is None:
            automaton = self.automaton
            cached = lasso_accepts(
                self._sets[state], lambda s, _i: automaton.successors(s, ()),
                lambda s: s in automaton.accepting, 0, 1)
            self._accepts_end[state] = cached
        return cached


@dataclass(frozen=True)
class TaskEvent:
    """One event of the global trace: a task instance was found, started, done or ended."""

    task_id: str
    task_type: str
    kind: EventKind
    time: float
    seq: int = 0  # arrival order (ties of `time`)

    @property
    def letter(self) -> str:
        return letter_of(self.kind, self.task_type)


@dataclass(frozen=True)
class Violation:
    """A binding of a rule broken by an event: what, by whom, and the slice that shows it."""

    mission: str
    rule: str
    binding: tuple[tuple[str, str], ...]  # (type, task id) per bound type
    time: float
    event: TaskEvent
    prefix: tuple[TaskEvent, ...]

    def describe(self) -> str:
        bound = ", ".join(f"{t}={task}" for t, task in self.binding)
        return (f"{self.mission}: {self.event.letter} of {self.event.task_id} at "
                f"{self.time:.1f} s violates {self.rule} for {bound}")


@dataclass(frozen=True)
class Blocked:
    """What a task must wait for before it may start, and the bindings that cannot be kept."""

    predecessors: tuple[str, ...]
    unkeepable: tuple[str, ...] = ()  # bindings broken whatever happens (with the reason)
    until_end: tuple[str, ...] = ()  # predecessors that must have ended, not just started


@dataclass(slots=True)
class _Binding:
    key: tuple[str, int]  # (mission, rule index)
    ids: tuple[str, ...]
    machine: RuleMachine
    state: int
    last: tuple[float, int]
    violation: Violation | None = None


@dataclass
class _Instance:
    task_type: str
    events: list[TaskEvent] = field(default_factory=list)

    @property
    def final(self) -> bool:
        return any(e.kind in FINAL_KINDS for e in self.events)

    def has(self, kind: str) -> bool:
        return any(e.kind == kind for e in self.events)


@dataclass(frozen=True)
class BindingVerdict:
    """One binding's verdict and the slice it was judged on."""

    rule: str
    binding: tuple[tuple[str, str], ...]
    verdict: Verdict
    slice: tuple[TaskEvent, ...]


@dataclass(frozen=True)
class MissionVerdict:
    """A declared mission's verdict: the worst of its bindings', with counts and details."""

    name: str
    formula: str
    source: str
    verdict: Verdict
    counts: dict[str, int]
    violations: tuple[Violation, ...]
    unmet: tuple[BindingVerdict, ...]


class ParametricMonitor:
    """The global trace checked live against every declared mission, per binding."""

    def __init__(self, missions: Iterable[DeclaredMission] = ()) -> None:
        self.missions: dict[str, DeclaredMission] = {}
        self._machines: dict[tuple[str, int], RuleMachine] = {}
        self._bindings: dict[tuple[str, int], dict[tuple[str, ...], _Binding]] = {}
        self._rules_of_type: dict[str, list[Rule]] = {}
        self._index: dict[str, list[_Binding]] = {}  # task id -> the bindings it is in
        self.instances: dict[str, _Instance] = {}
        self._of_type: dict[str, list[str]] = {}
        self.trace: list[TaskEvent] = []
        self.violations: list[Violation] = []
        self.retracted: list[Violation] = []  # cured by a late report (`take_retracted`)
        self.closed = False
        for mission in missions:
            self.add(mission)

    # ------------------------------------------------------------------ missions
    def add(self, mission: DeclaredMission) -> list[Violation]:
        """Start monitoring `mission` over the trace so far (bindings built by replay);
        returns the violations the past already contains."""
        if mission.name in self.missions:
            raise MissionDeclarationError(f"mission {mission.name} is already active")
        self.missions[mission.name] = mission
        found: list[Violation] = []
        for rule in mission.rules:
            key = (rule.mission, rule.index)
            self._machines[key] = RuleMachine(rule)
            self._bindings[key] = {}
            for task_type in rule.types:
                self._rules_of_type.setdefault(task_type, []).append(rule)
            pools = [self._of_type.get(t, []) for t in rule.types]
            for combination in itertools.product(*pools):
                found += self._bind(rule, tuple(combination))
        return found

    def withdraw(self, name: str) -> DeclaredMission:
        """Stop monitoring mission `name` (KeyError when it is not active)."""
        mission = self.missions.pop(name)
        for rule in mission.rules:
            key = (rule.mission, rule.index)
            for task_type in rule.types:
                self._rules_of_type[task_type] = [
                    r for r in self._rules_of_type[task_type] if r is not rule]
            for ids in self._bindings.pop(key):
                for task_id in ids:
                    self._index[task_id] = [b for b in self._index[task_id] if b.key != key]
            del self._machines[key]
        self.violations = [v for v in self.violations if v.mission != name]
        return mission

    # ------------------------------------------------------------------ events
    def record(self, task_id: str, task_type: str, kind: EventKind, time: float
               ) -> list[Violation]:
        """One event of the global trace; returns the bindings it broke. A repeat (a second
        start) timed earlier than the first report moves the event to that time (a later
        report said it happened before: every binding of the instance reads its slice
        again, which may cure a violation or raise one); other repeats, and anything else
        after the task ended, are ignored. An event of an instance never found implies its
        `found`, and `done` without a start its `start`, at the same time."""
        if kind not in EVENT_KINDS:
            raise ValueError(f"unknown event {kind!r}; expected one of {EVENT_KINDS}")
        if not math.isfinite(time):
            raise ValueError(f"event time must be finite, got {time!r}")
        instance = self.instances.get(task_id)
        broken: list[Violation] = []
        if instance is None:
            instance = self.instances[task_id] = _Instance(task_type)
            broken += self._append(task_id, instance, "found", time)
            self._of_type.setdefault(task_type, []).append(task_id)
            for rule in self._rules_of_type.get(task_type, []):
                others = [self._of_type.get(t, []) if t != task_type else [task_id]
                          for t in rule.types]
                for combination in itertools.product(*others):
                    broken += self._bind(rule, tuple(combination))
            if kind == "found":
                return broken
        elif instance.task_type != task_type:
            raise ValueError(f"task {task_id} is a {instance.task_type}, not a {task_type}")
        if instance.has(kind):
            return broken + self._retime(task_id, instance, kind, time)
        if kind == "found" or instance.final:
            return broken
        if kind == "done" and not instance.has("start"):  # its start was never heard
            broken += self._append(task_id, instance, "start", time)
        return broken + self._append(task_id, instance, kind, time)

    def _append(self, task_id: str, instance: _Instance, kind: EventKind, time: float
                ) -> list[Violation]:
        event = TaskEvent(task_id, instance.task_type, kind, time, len(self.trace))
        instance.events.append(event)
        self.trace.append(event)
        broken: list[Violation] = []
        letter, stamp = event.letter, (time, event.seq)
        for binding in self._index.get(task_id, ()):
            machine = binding.machine
            if stamp >= binding.last:
                target = machine.next.get((binding.state, letter))
                binding.state = machine.step(binding.state, letter) if target is None else target
                binding.last = stamp
            else:  # happened before events already read: read the slice again in order
                self._reread(binding)
            if binding.violation is None and machine.violated(binding.state):
                binding.violation = self._violation(machine.rule, binding.ids, event)
                broken.append(binding.violation)
        self.violations += broken
        return broken

    def _retime(self, task_id: str, instance: _Instance, kind: EventKind, time: float
                ) -> list[Violation]:
        """Move `task_id`'s `kind` event earlier, to `time` (not before the events of the
        instance it follows: a start not before the find); re-read its bindings."""
        old = next(e for e in instance.events if e.kind == kind)
        floor = max((e.time for e in instance.events if _STAGE[e.kind] < _STAGE[kind]),
                    default=-math.inf)
        time = max(time, floor)
        if time >= old.time:
            return []
        new = replace(old, time=time)
        instance.events[instance.events.index(old)] = new
        instance.events.sort(key=_ORDER)
        self.trace[old.seq] = new
        broken: list[Violation] = []
        for binding in self._index.get(task_id, ()):
            machine = binding.machine
            if self._reread(binding):
                first = self._first_break(machine, binding.ids)
                binding.violation = self._violation(machine.rule, binding.ids, first or new)
                broken.append(binding.violation)
        self.violations += broken
        return broken

    def _reread(self, binding: _Binding) -> bool:
        """Read the binding's slice again in order; a violation it no longer shows is
        retracted (a late or earlier-timed report cures it). True when the slice is violated
        and no violation is recorded for it yet."""
        binding.state, binding.last = self._replay(binding.machine, binding.ids)
        violated = binding.machine.violated(binding.state)
        if binding.violation is not None and not violated:
            self.violations.remove(binding.violation)
            self.retracted.append(binding.violation)
            binding.violation = None
        return violated and binding.violation is None

    def _first_break(self, machine: RuleMachine, ids: Sequence[str]) -> TaskEvent | None:
        state = machine.initial
        for event in self._slice(ids):
            state = machine.step(state, event.letter)
            if machine.violated(state):
                return event
        return None

    def _slice(self, ids: Sequence[str]) -> list[TaskEvent]:
        instances = self.instances
        if len(ids) == 1:
            return list(instances[ids[0]].events)  # one instance's events are in order
        events = [e for task_id in set(ids) for e in instances[task_id].events]
        events.sort(key=_ORDER)
        return events

    def _replay(self, machine: RuleMachine, ids: Sequence[str]) -> tuple[int, tuple[float, int]]:
        state, last = machine.initial, (-math.inf, -1)
        for event in self._slice(ids):
            state, last = machine.step(state, event.letter), (event.time, event.seq)
        return state, last

    def _bind(self, rule: Rule, ids: tuple[str, ...]) -> list[Violation]:
        key = (rule.mission, rule.index)
        if ids in self._bindings[key]:
            return []
        machine = self._machines[key]
        state, last = self._replay(machine, ids)
        binding = self._bindings[key][ids] = _Binding(key, ids, machine, state, last)
        for task_id in dict.fromkeys(ids):
            self._index.setdefault(task_id, []).append(binding)
        if machine.violated(state):
            events = self._slice(ids)
            binding.violation = self._violation(rule, ids, events[-1])
            self.violations.append(binding.violation)
            return [binding.violation]
        return []

    def _violation(self, rule: Rule, ids: tuple[str, ...], event: TaskEvent) -> Violation:
        events = self._slice(ids)
        if events[-1] is event:  # read in order: the whole slice is the prefix
            prefix = tuple(events)
        else:
            prefix = tuple(e for e in events if (e.time, e.seq) <= (event.time, event.seq))
        return Violation(rule.mission, rule.text, tuple(zip(rule.types, ids, strict=True)),
                         event.time, event, prefix)

    def take_retracted(self) -> list[Violation]:
        """Violations that a report heard late but timed earlier has cured, since the last
        call (the trace is judged in the order things happened, not heard)."""
        retracted, self.retracted = self.retracted, []
        return retracted

    # ------------------------------------------------------------------ planning
    def blockers(self, task_id: str) -> Blocked:
        """What `task_id` must wait for before it may start (see the module docstring)."""
        instance = self.instances.get(task_id)
        if instance is None or instance.final or instance.has("start"):
            return Blocked(())
        letter = letter_of("start", instance.task_type)
        predecessors: dict[str, None] = {}
        until_end: dict[str, None] = {}
        unkeepable: list[str] = []
        for binding in self._index.get(task_id, ()):
            machine, ids = binding.machine, binding.ids
            if binding.violation is not None or not machine.violated(
                    machine.step(binding.state, letter)):
                continue
            partners = [i for i in dict.fromkeys(ids)
                        if i != task_id and not self.instances[i].final]
            if partners:
                predecessors.update(dict.fromkeys(partners))
                for partner in partners:  # does its start lift the block, or only its end?
                    other = self.instances[partner]
                    after = binding.state if other.has("start") else machine.step(
                        binding.state, letter_of("start", other.task_type))
                    if machine.violated(machine.step(after, letter)):
                        until_end[partner] = None
                continue
            bound = ", ".join(f"{t}={i}" for t, i in zip(machine.rule.types, ids, strict=True))
            unkeepable.append(f"{machine.rule.mission}: {machine.rule.text} for {bound} "
                              "(its other tasks have ended)")
        return Blocked(tuple(predecessors), tuple(unkeepable), tuple(until_end))

    # ------------------------------------------------------------------ verdicts
    def close(self) -> None:
        """The run is over: judge every binding on its slice as it stands."""
        self.closed = True

    def _binding_verdict(self, binding: _Binding) -> Verdict:
        if binding.violation is not None:
            return "violated"
        if not self.closed and not all(self.instances[i].final for i in binding.ids):
            return "pending"
        return "satisfied" if binding.machine.accepts_end(binding.state) else "unmet"

    def _judged(self, name: str) -> Iterator[tuple[_Binding, Verdict]]:
        for rule in self.missions[name].rules:
            for binding in self._bindings[(rule.mission, rule.index)].values():
                yield binding, self._binding_verdict(binding)

    def _as_verdict(self, binding: _Binding, verdict: Verdict) -> BindingVerdict:
        rule = binding.machine.rule
        return BindingVerdict(rule.text, tuple(zip(rule.types, binding.ids, strict=True)),
                              verdict, tuple(self._slice(binding.ids)))

    def bindings(self, name: str) -> Iterator[BindingVerdict]:
        """Every binding of mission `name` with its verdict and slice."""
        for binding, verdict in self._judged(name):
            yield self._as_verdict(binding, verdict)

    def verdict(self, name: str) -> MissionVerdict:
        """Mission `name`'s verdict (KeyError when it is not active)."""
        mission = self.missions[name]
        counts = dict.fromkeys(_WORST, 0)
        unmet: list[BindingVerdict] = []
        for binding, verdict in self._judged(name):
            counts[verdict] += 1
            if verdict == "unmet":
                unmet.append(self._as_verdict(binding, verdict))
        worst = max((v for v, n in counts.items() if n), key=_WORST.__getitem__,
                    default="pending" if not self.closed else "satisfied")
        violations = tuple(v for v in self.violations if v.mission == name)
        return MissionVerdict(name, mission.formula, mission.source, worst,  # type: ignore[arg-type]
                              counts, violations, tuple(unmet))

    def binding_count(self) -> int:
        return sum(len(b) for b in self._bindings.values())


def conflicts(rules: Sequence[Rule]) -> bool:
    """Whether the rules cannot all be kept for tasks known together: no run of one
    instance per type they name — every instance found first, then each started at most
    once and done or ended at most once, one event at a time — satisfies every rule
    (slice·∅^ω accepted by each). (Found at different times, event-response rules may
    still be kept; known together is when planning must order them.) A search over event
    orders with the rules' machines, memoised on (machine states, progress per type)."""
    types = sorted({t for rule in rules for t in rule.types})
    machines = [RuleMachine(rule) for rule in rules]
    reads = [frozenset(rule.types) for rule in rules]
    seen: set[tuple[tuple[int, ...], tuple[int, ...]]] = set()
    # progress per type: 0 nothing, 1 found, 2 started, 3 over (done or ended)
    moves = {0: (("found", 1),), 1: (("start", 2), ("ended", 3)), 2: (("done", 3), ("ended", 3))}
    stack = [(tuple(m.initial for m in machines), (0,) * len(types))]
    while stack:
        states, progress = stack.pop()
        if (states, progress) in seen:
            continue
        seen.add((states, progress))
        if all(p > 0 for p in progress) and all(
                m.accepts_end(s) for m, s in zip(machines, states, strict=True)):
            return False
        everyone_found = all(p > 0 for p in progress)
        for index, task_type in enumerate(types):
            if progress[index] > 0 and not everyone_found:
                continue
            for kind, after in moves.get(progress[index], ()):
                letter = letter_of(kind, task_type)
                nxt = tuple(m.step(s, letter) if task_type in r else s
                            for m, s, r in zip(machines, states, reads, strict=True))
                if any(m.violated(s) for m, s in zip(machines, nxt, strict=True)):
                    continue
                stack.append((nxt, (*progress[:index], after, *progress[index + 1:])))
    return True


def conflicting(new: DeclaredMission, active: Iterable[DeclaredMission]) -> list[str]:
    """Why `new` cannot join `active` (empty: it can): the new mission alone cannot be
    kept, or the fewest active rules it cannot be kept with (a minimal set, found by
    dropping one active rule at a time while the conflict stays)."""
    if conflicts(new.rules):
        return [f"{new.name} cannot be kept on its own"]
    kept = [r for mission in active for r in mission.rules]
    if not kept or not conflicts([*new.rules, *kept]):
        return []
    for rule in list(kept):
        trial = [r for r in kept if r is not rule]
        if conflicts([*new.rules, *trial]):
            kept = trial
    return [f"{rule.text} (of {rule.mission})" for rule in kept]


def type_order(missions: Sequence[DeclaredMission], types: Iterable[str]
               ) -> frozenset[tuple[str, str]]:
    """Type-level precedence (a, b): an instance of b found with one of a must wait for
    it under `missions` (Fig. S2's ⪯, read off the declared missions' monitor)."""
    names = sorted(set(types))
    monitor = ParametricMonitor(missions)
    for name in names:
        monitor.record(f"{name}#", name, "found", 0.0)
    return frozenset((waited.removesuffix("#"), name) for name in names
                     for waited in monitor.blockers(f"{name}#").predecessors)
