"""Read a plan-library text into alternative action sequences, with no LLM.

The reader knows only the domain's vocabulary: each skill's `phrases` and each resource's
name and aliases. It splits the plan into sentences and clauses and recognises:

- actions: a skill phrase ("inspect", "spray water"), or a resource alone, whose skill is
  then the one that uses it ("administer <resource>" -> the skill in its `used_by`); a
  resource attaches to the nearest action in its clause whose skill uses it;
- alternatives: "two approaches: A or B", "either A or B", "one is A, the other is B";
  a sentence opening with "Alternatively", "If unavailable", "Another way", "Otherwise"
  is an alternative to the previous action sentence;
- options: "If feasible, A, then B" gives one variant with A and one without;
- concurrency: "Throughout", "continuously", "repeatedly" make an action run alongside
  the others (it waits only for the first action).

Goal clauses ("to ensure ...", "until ...", "thereby ...") are ignored. The result is a
list of variants (at most `limit`), each a list of `Action`s in plan order.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

from ltlswarm.planners.subtasks.domain_model import Domain

_GOAL_CLAUSE = re.compile(
    r"\b(?:until|thereby|to ensure|ensuring|to prevent|to avoid|to minimi[sz]e|so that|"
    r"in order to ensure|cut(?:ting)? off)\b.*$", re.I)
_INTRO = re.compile(r"^(?:when|for|in the event of|in case of|while)\b[^,]*,\s*", re.I)
_ALTERNATIVE_OPENER = re.compile(
    r"^(?:alternatively|if (?:this is |that is |it is )?unavailable|another (?:way|method|option"
    r"|approach)|otherwise|or else|instead|if not available)\b", re.I)
_OPTIONAL_OPENER = re.compile(r"^(?:if (?:feasible|possible|conditions allow|safe))\b,?", re.I)
_CHOICE_MARKER = re.compile(
    r"\b(?:either|(?:two|several|multiple|three) (?:approaches|ways|methods|options))\b", re.I)
_CHOICE_SPLIT = re.compile(r"\b(?:or|the other(?: one)?(?: is)?|another is)\b", re.I)
_SEQUENCE_SPLIT = re.compile(r"(?:,\s*|\s+)(?:and then|then|followed by|after that|next)\b",
                             re.I)
_CONCURRENT = re.compile(r"\b(?:throughout|continuously|repeatedly|in parallel|meanwhile)\b",
                         re.I)


@dataclass(frozen=True)
class Action:
    """One action read from the plan: a skill, maybe a resource, maybe concurrent."""

    skill: str
    resource: str | None = None
    concurrent: bool = False


Variant = list[Action]


def read_plan(text: str, domain: Domain, limit: int = 3) -> list[Variant]:
    """Alternative action sequences described by a plan text (at most `limit`)."""
    segments: list[list[Variant]] = []  # each segment: alternatives (one = plain sequence)
    last_action_segment: int | None = None
    for sentence in _sentences(text):
        alternative = bool(_ALTERNATIVE_OPENER.match(sentence))
        optional = bool(_OPTIONAL_OPENER.match(sentence))
        body = _OPTIONAL_OPENER.sub("", _ALTERNATIVE_OPENER.sub("", sentence)).lstrip(" ,")
        body = _INTRO.sub("", body)
        concurrent = bool(_CONCURRENT.search(body))
        choice = _CHOICE_MARKER.search(body)
        if choice:
            branches = [_actions(part, domain, concurrent)
                        for part in _CHOICE_SPLIT.split(body[choice.end():])]
            branches = [b for b in branches if b]
            if branches:
                segments.append(branches)
                last_action_segment = len(segments) - 1
            continue
        pieces = [_actions(p, domain, concurrent) for p in _SEQUENCE_SPLIT.split(body)]
        pieces = [p for p in pieces if p]
        if not pieces:
            continue
        if alternative and last_action_segment is not None:
            flat = [a for piece in pieces for a in piece]
            segments[last_action_segment].append(flat)
            continue
        if optional:
            segments.append([pieces[0], []])
            pieces = pieces[1:]
        for piece in pieces:
            segments.append([piece])
        last_action_segment = len(segments) - 1
    variants: list[Variant] = []
    for combo in itertools.product(*segments):
        variant = _dedupe([a for part in combo for a in part])
        if variant and variant not in variants:
            variants.append(variant)
        if len(variants) == limit:
            break
    return variants


def _sentences(text: str) -> list[str]:
    parts = re.split(r"(?<=[.;!?])\s+", " ".join(text.split()))
    return [p.strip().rstrip(".;!?") for p in parts if p.strip()]


def _actions(clause: str, domain: Domain, concurrent: bool) -> list[Action]:
    """Actions of one clause in text order, resources attached to compatible skills."""
    clause = _GOAL_CLAUSE.sub("", clause)
    lowered = clause.lower()
    skills = _matches(lowered, {p.lower(): name for name, s in domain.skills.items()
                                for p in s.phrases})
    resources = _matches(lowered, _resource_phrases(domain))
    found: list[tuple[int, str, str | None]] = [(pos, skill, None) for pos, skill in skills]
    for pos, resource in resources:
        users = domain.resources[resource].used_by
        candidates = [(abs(p - pos), i) for i, (p, skill, res) in enumerate(found)
                      if skill in users and res is None]
        if candidates:
            _, i = min(candidates)
            found[i] = (found[i][0], found[i][1], resource)
        elif len(users) >= 1:
            found.append((pos, sorted(users)[0] if len(users) > 1 else next(iter(users)),
                          resource))
    found.sort()
    return [Action(skill, resource, concurrent) for _, skill, resource in found]


def _resource_phrases(domain: Domain) -> dict[str, str]:
    table: dict[str, str] = {}
    for name, resource in domain.resources.items():
        for phrase in (name, name.replace("_", " "), *resource.aliases):
            table[phrase.lower()] = name
    return table


def _matches(text: str, phrases: dict[str, str]) -> list[tuple[int, str]]:
    """Non-overlapping whole-word phrase matches, longest first: (position, value)."""
    taken: list[tuple[int, int]] = []
    found: list[tuple[int, str]] = []
    for phrase in sorted(phrases, key=len, reverse=True):
        for m in re.finditer(rf"\b{re.escape(phrase)}\b", text):
            if any(m.start() < end and start < m.end() for start, end in taken):
                continue
            taken.append((m.start(), m.end()))
            found.append((m.start(), phrases[phrase]))
    return sorted(found)


def _dedupe(actions: list[Action]) -> list[Action]:
    """Drop an action repeating the one just before it (same skill and resource)."""
    out: list[Action] = []
    for action in actions:
        if out and (out[-1].skill, out[-1].resource) == (action.skill, action.resource):
            continue
        out.append(action)
    return out
