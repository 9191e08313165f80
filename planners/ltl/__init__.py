"""LTL task reasoning: parser, LTL→Büchi translation, mission automata, monitor, R-poset.

Public API (the cross-area contract):
- `parse(text) -> Formula`, raising `LtlSyntaxError` (`.column`, `.expected`);
- `decompose(formula) -> list[Formula]`;
- `translate(formula) -> Buchi` (state-based Büchi, guards over propositions);
- `MissionAutomata.from_formula(...)`, `MissionState`, `ProductTooLarge`;
- `Monitor(mission).record(letter_or_proposition) -> MonitorStatus`;
- `rposet(mission) -> RPoset`;
- `holds_on_lasso(formula, prefix, cycle)`: the direct-semantics oracle.
"""

from planners.ltl.buchi import Buchi, Edge
from planners.ltl.guard import Guard
from planners.ltl.mission import MissionAutomata, MissionState, decompose
from planners.ltl.monitor import Monitor, MonitorStatus
from planners.ltl.parser import LtlSyntaxError, parse
from planners.ltl.product import ProductTooLarge
from planners.ltl.rposet import RPoset, rposet
from planners.ltl.semantics import holds_on_lasso
from planners.ltl.syntax import Formula
from planners.ltl.translate import TranslationTooLarge, translate

__all__ = [
    "Buchi",
    "Edge",
    "Formula",
    "Guard",
    "LtlSyntaxError",
    "MissionAutomata",
    "MissionState",
    "Monitor",
    "MonitorStatus",
    "ProductTooLarge",
    "RPoset",
    "TranslationTooLarge",
    "decompose",
    "holds_on_lasso",
    "parse",
    "rposet",
    "translate",
]
