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

from ltlswarm.planners.ltl.buchi import Buchi, Edge
from ltlswarm.planners.ltl.guard import Guard
from ltlswarm.planners.ltl.mission import MissionAutomata, MissionState, decompose
from ltlswarm.planners.ltl.monitor import Monitor, MonitorStatus
from ltlswarm.planners.ltl.parser import LtlSyntaxError, parse
from ltlswarm.planners.ltl.product import ProductTooLarge
from ltlswarm.planners.ltl.rposet import RPoset, rposet
from ltlswarm.planners.ltl.semantics import holds_on_lasso
from ltlswarm.planners.ltl.syntax import Formula
from ltlswarm.planners.ltl.translate import TranslationTooLarge, translate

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
