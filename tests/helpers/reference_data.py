"""Where the paper's authors' data (DEXTER-LLM-Plus, GPL-3.0, not part of ltlswarm) lies.

It is not vendored: it sits beside the checkout, in `../shared/reference/dexter-llm-plus`
(the layout of the project's workspace), or wherever `LTLSWARM_REFERENCE` points. Tests
that need it skip with that reason when neither holds it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

CHECKOUT = Path(__file__).resolve().parents[2]


def reference_dir() -> Path:
    """The folder holding the authors' config.json and knowledge_base.json."""
    override = os.environ.get("LTLSWARM_REFERENCE")
    if override:
        return Path(override)
    return CHECKOUT.parent / "shared" / "reference" / "dexter-llm-plus"


REFERENCE = reference_dir()
needs_reference = pytest.mark.skipif(
    not (REFERENCE / "config.json").is_file(),
    reason=f"the authors' reference data is not at {REFERENCE} (set LTLSWARM_REFERENCE)",
)
