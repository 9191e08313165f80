"""No domain knowledge in product code: the plant's words live in configs/, not in Python.

Every Python file of actors/, planners/, protocols/, drivers/ and tools/ is tokenized.
A string literal (docstrings aside) may not name any of the plant's task types, their
propositions and categories, robot types, skills or resources; an identifier, comment or
docstring may not name the distinctive ones (the type names, propositions, categories,
robot types, and skill and resource names of more than one word — common English words
such as "monitoring", "rescue" or "water" are allowed there, as prose). A second domain
(configs/domain/urban_flood) runs from data only, which is what this guards.
"""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

from ltlswarm.planners.subtasks.domain import load_domain

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("actors", "planners", "protocols", "drivers", "tools")
# the product's own vocabulary that a plant skill or alias happens to share: exploration
# tasks and steps, feature detections, the LTL monitor and the cloud's monitoring module,
# the "operate" primitive
PRODUCT_TERMS = frozenset({"exploration", "explore", "detection", "monitoring", "monitor",
                           "operate"})


def _plant_words() -> tuple[frozenset[str], frozenset[str]]:
    """(every plant word, the distinctive ones)."""
    plant = load_domain(ROOT / "configs" / "domain" / "chemical_plant")
    tasks = [f for f in plant.feature_types.values() if f.kind == "task"]
    distinctive = {f.name for f in tasks} | {a for f in tasks for a in f.aliases}
    distinctive |= {f.proposition for f in tasks if f.proposition}
    distinctive |= {f.category for f in tasks if f.category}
    distinctive |= set(plant.robot_types)
    resources = set(plant.resources) | {a for r in plant.resources.values() for a in r.aliases}
    skills = set(plant.skills) | {a for s in plant.skills.values() for a in s.aliases}
    distinctive |= {w for w in resources | skills if "_" in w}
    every = distinctive | skills | {r for r in resources if " " not in r}
    return frozenset(every - PRODUCT_TERMS), frozenset(distinctive)


def _pattern(words: frozenset[str]) -> re.Pattern[str]:
    alternatives = "|".join(sorted(map(re.escape, words), key=len, reverse=True))
    return re.compile(rf"(?<![A-Za-z0-9_-])({alternatives})(?![A-Za-z0-9_])")


def _hits(path: Path, every: re.Pattern[str], distinctive: re.Pattern[str]) -> list[str]:
    found = []
    tokens = list(tokenize.generate_tokens(io.StringIO(path.read_text()).readline))
    previous = tokenize.NEWLINE
    for token in tokens:
        text = token.string
        docstring = token.type == tokenize.STRING and previous in (
            tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.NL)
        if token.type == tokenize.STRING and not docstring:
            pattern = every
        elif token.type in (tokenize.STRING, tokenize.COMMENT, tokenize.NAME):
            pattern = distinctive
        else:
            pattern = None
        if pattern is not None:
            for match in pattern.finditer(text):
                found.append(f"{path.relative_to(ROOT)}:{token.start[0]}: {match.group(0)!r}")
        if token.type not in (tokenize.COMMENT, tokenize.NL):
            previous = token.type
    return found


def test_product_code_names_no_plant_word() -> None:
    every, distinctive = (_pattern(words) for words in _plant_words())
    hits = [hit for top in PRODUCT for path in sorted((ROOT / top).rglob("*.py"))
            for hit in _hits(path, every, distinctive)]
    assert not hits, "plant words in product code:\n" + "\n".join(hits)


def test_the_check_sees_a_plant_word() -> None:
    every, distinctive = (_pattern(words) for words in _plant_words())
    sample = ROOT / "tests" / "_domain_words_sample.py"
    sample.write_text('"""A docstring may say monitoring."""\nSPEEDS = {"uav": 2.0}\n'
                      'x = "transportation"\n# the af task\nname = "monitoring_loop"\n')
    try:
        hits = _hits(sample, every, distinctive)
    finally:
        sample.unlink()
    assert [h.split(": ", 1)[1] for h in hits] == ["'uav'", "'transportation'", "'af'"]
