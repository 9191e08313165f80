"""The paper's example formula is data: read from the domain's folder, split by its missions."""

from __future__ import annotations

import pytest

from ltlswarm.planners.ltl import parse
from ltlswarm.planners.ltl.examples import EXAMPLE_FILE, example_of, paper_example
from ltlswarm.planners.subtasks.domain import build_domain

ORCHARD = {
    "skills": {"sniff": {}, "spray": {}, "haul": {"primitive": "carry"}},
    "robot_types": {"crawler": {"skills": ["sniff", "spray", "haul"]}},
    "tasks": {
        "blight": {"proposition": "bl", "required_skills": {"sniff": 1, "spray": 1}},
        "windfall": {"proposition": "wf", "required_skills": {"haul": 1}},
        "overgrowth": {"proposition": "og", "required_skills": {"sniff": 1}},
    },
    "missions": [{"name": "blight_first",
                  "formula": "G(found_bl -> (!start_og W (start_bl | ended_bl)))"}],
}


def test_a_domain_s_example_is_read_and_split(tmp_path) -> None:
    """Comment lines are left out; `first` are the types others wait for, `rest` the others."""
    (tmp_path / EXAMPLE_FILE).write_text("# blight before overgrowth\nG(og ->\n  bl)\n")
    example = example_of(build_domain(ORCHARD, source=str(tmp_path)))
    assert parse(example.formula) == parse("G(og -> bl)")
    assert example.tasks == {"bl", "wf", "og"}
    assert (example.first, example.rest) == ({"bl"}, {"wf", "og"})


def test_a_domain_without_an_example_says_which_file(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match=EXAMPLE_FILE):
        example_of(build_domain(ORCHARD, source=str(tmp_path)))


def test_the_plant_s_example_is_s1_over_its_task_types() -> None:
    """S1 names every task proposition of the plant; two of them (the rescues) come first."""
    example = paper_example()
    assert example.tasks <= parse(example.formula).propositions()
    assert len(example.first) == 2 and example.first | example.rest == example.tasks
