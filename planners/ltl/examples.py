"""Example missions from the paper, read from a domain's data.

`paper_example(domain)` is the domain's example formula in our syntax, from `EXAMPLE_FILE`
in its folder — for the plant the paper's S1 (Supplementary eq. S1, verbatim up to
notation), configs/domain/chemical_plant/s1_paper.ltl — with the domain's task
propositions (`tasks`: the task atoms of Fig. S2, bold in table S1; the formula's other
propositions are response actions), split by the domain's declared missions into `first`
(the types that others wait for and that wait for none: S1's rescues) and `rest`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ltlswarm.planners.ltl.parametric import type_order
from ltlswarm.planners.subtasks.domain import DEFAULT_DOMAIN_DIR, load_domain
from ltlswarm.planners.subtasks.domain_model import Domain

EXAMPLE_FILE = "s1_paper.ltl"


@dataclass(frozen=True)
class PaperExample:
    """A domain's example formula and its task propositions."""

    formula: str
    tasks: frozenset[str]
    first: frozenset[str]  # waited for by other types, waiting for none
    rest: frozenset[str]


def read_formula(path: str | Path) -> str:
    """The formula text of an `.ltl` file: its lines joined, `#` comment lines left out."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    return " ".join(line.strip() for line in lines
                    if line.strip() and not line.lstrip().startswith("#"))


def example_of(domain: Domain) -> PaperExample:
    """The example of `domain` (FileNotFoundError naming the file when it has none)."""
    formula = read_formula(Path(domain.source) / EXAMPLE_FILE)
    tasks = domain.task_propositions()
    order = type_order(domain.missions, tasks)
    first = frozenset(a for a, _ in order) - {b for _, b in order}
    return PaperExample(formula, tasks, first, tasks - first)


@lru_cache(maxsize=1)
def paper_example() -> PaperExample:
    """The shipped domain's example: the paper's S1 over the plant's task types."""
    return example_of(load_domain(DEFAULT_DOMAIN_DIR))
