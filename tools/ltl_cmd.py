"""`ltlswarm ltl`: parse, decompose, translate and query LTL formulas.

    ltlswarm ltl translate 'FORMULA' [--hoa | --dot] [--whole | --product]
    ltlswarm ltl poset 'FORMULA' [--tasks a,b,c] [--json]
    ltlswarm ltl accepts 'FORMULA' --prefix 'a,b;c' --cycle 'b'
    ltlswarm ltl check 'FORMULA' --known a,b,c

`translate` prints the mission's automata (one per conjunct, one after another) or, with
`--whole`, one automaton for the whole formula, or with `--product` the explicit product
(bounded by `--state-limit`). Lasso words: letters separated by `;`, the true
propositions of a letter by `,`, an empty letter as nothing between `;`. An empty
`--prefix` is no letter; an empty `--cycle` is one empty letter. Letter names must be
propositions (`ltlswarm.planners.ltl.parser.is_proposition_name`). `poset` warns on stderr when the
relaxed precedence has a cycle.

Exit status: 0 done (`accepts`: accepted; `check`: every proposition defined); 1 `accepts`
rejected or `check` found undefined propositions; 2 bad input (unparsable formula, with the
column; a letter name that is no proposition; a bad option); 3 a size limit was exceeded
(`TranslationTooLarge`, `ProductTooLarge`).
"""

from __future__ import annotations

import argparse
import sys

from ltlswarm.planners.ltl import (
    LtlSyntaxError,
    MissionAutomata,
    ProductTooLarge,
    TranslationTooLarge,
    parse,
    translate,
)
from ltlswarm.planners.ltl.buchi import Buchi
from ltlswarm.planners.ltl.dot import to_dot
from ltlswarm.planners.ltl.hoa import to_hoa
from ltlswarm.planners.ltl.parser import is_proposition_name
from ltlswarm.planners.ltl.rposet import rposet


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    tr = sub.add_parser("translate", help="print the automata of a formula")
    tr.add_argument("formula")
    style = tr.add_mutually_exclusive_group()
    style.add_argument("--hoa", action="store_true", help="Hanoi Omega-Automata v1 output")
    style.add_argument("--dot", action="store_true", help="GraphViz dot output")
    scope = tr.add_mutually_exclusive_group()
    scope.add_argument("--whole", action="store_true", help="one automaton, no decomposition")
    scope.add_argument("--product", action="store_true", help="explicit product of conjuncts")
    tr.add_argument("--state-limit", type=_positive_int, default=20000,
                    help="most states (and, scaled, tableau work) allowed (default 20000)")
    po = sub.add_parser("poset", help="print the R-poset (tasks, precedence, exclusion)")
    po.add_argument("formula")
    po.add_argument("--tasks", default=None, help="comma-separated task atoms (default: all)")
    po.add_argument("--json", action="store_true", help="JSON output")
    ac = sub.add_parser("accepts", help="does prefix·cycle^ω satisfy the formula?")
    ac.add_argument("formula")
    ac.add_argument("--prefix", default="", help="letters of the finite prefix ('a,b;;c')")
    ac.add_argument("--cycle", required=True, help="letters repeated forever ('b' or 'a;')")
    ch = sub.add_parser("check", help="report propositions no known task defines")
    ch.add_argument("formula")
    ch.add_argument("--known", required=True, help="comma-separated known propositions")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def parse_word(text: str, empty_means_one_letter: bool) -> list[frozenset[str]]:
    """'a,b;;c' -> [{a,b}, {}, {c}]; '' -> [] (or [{}] for a cycle).

    A name that is not a proposition (`3x`, `a b`, `G`) raises ValueError naming it."""
    if text.strip() == "":
        return [frozenset()] if empty_means_one_letter else []
    letters = []
    for position, chunk in enumerate(text.split(";"), start=1):
        names = [name.strip() for name in chunk.split(",") if name.strip()]
        for name in names:
            if not is_proposition_name(name):
                raise ValueError(f"letter {position} of {text!r}: {name!r} is not a "
                                 "proposition name")
        letters.append(frozenset(names))
    return letters


def _split(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [name.strip() for name in text.split(",") if name.strip()]


def _automata(args: argparse.Namespace) -> list[tuple[str, Buchi]]:
    if args.whole:
        return [(args.formula, translate(parse(args.formula), args.state_limit))]
    mission = MissionAutomata.from_formula(args.formula, args.state_limit)
    if args.product:
        return [(args.formula, mission.product(args.state_limit))]
    return [(str(c), a) for c, a in zip(mission.conjuncts, mission.automata, strict=True)]


def _print_translation(args: argparse.Namespace) -> None:
    for name, automaton in _automata(args):
        if args.hoa:
            sys.stdout.write(to_hoa(automaton, name))
        elif args.dot:
            sys.stdout.write(to_dot(automaton, name))
        else:
            print(f"# {name}: {len(automaton.states)} states, {len(automaton.edges)} edges, "
                  f"accepting {sorted(automaton.accepting)}")
            for edge in automaton.edges:
                print(f"  {edge.source} -> {edge.target}  [{edge.guard}]")


def run(args: argparse.Namespace) -> int:
    try:
        if args.action == "translate":
            _print_translation(args)
        elif args.action == "poset":
            poset = rposet(MissionAutomata.from_formula(args.formula), _split(args.tasks))
            if not poset.is_acyclic():
                print("ltlswarm ltl poset: warning: the precedence relation has a cycle (the "
                      "relaxed reading over this task vocabulary; see planners/ltl/rposet.py)",
                      file=sys.stderr)
            if args.json:
                print(poset.to_json())
            else:
                print("tasks:", ", ".join(poset.tasks))
                print("precedence:", ", ".join(f"{a} < {b}" for a, b in sorted(poset.precedence)))
                print("exclusion:", ", ".join(f"{a} # {b}" for a, b in sorted(poset.exclusion)))
        elif args.action == "accepts":
            mission = MissionAutomata.from_formula(args.formula)
            try:
                prefix = parse_word(args.prefix, empty_means_one_letter=False)
                cycle = parse_word(args.cycle, empty_means_one_letter=True)
            except ValueError as error:
                print(f"ltlswarm ltl accepts: {error}", file=sys.stderr)
                return 2
            accepted = mission.accepts_lasso(prefix, cycle)
            print("accepted" if accepted else "rejected")
            return 0 if accepted else 1
        elif args.action == "check":
            mission = MissionAutomata.from_formula(args.formula)
            missing = sorted(mission.undefined_propositions(_split(args.known) or []))
            if missing:
                print("undefined propositions:", ", ".join(missing))
                return 1
            print("all propositions defined")
    except LtlSyntaxError as error:
        print(f"ltlswarm ltl: {error}", file=sys.stderr)
        print(f"  {error.text}\n  {' ' * (error.column - 1)}^", file=sys.stderr)
        return 2
    except (ProductTooLarge, TranslationTooLarge) as error:
        print(f"ltlswarm ltl: {error}", file=sys.stderr)
        return 3
    return 0
