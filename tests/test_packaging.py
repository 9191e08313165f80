"""The distribution is one package, `ltlswarm`: what pyproject lists is what the tree holds."""

from __future__ import annotations

import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent
LAYERS = ("protocols", "planners", "drivers", "actors", "tools")


def test_every_product_package_is_listed_and_nothing_else() -> None:
    """pyproject's explicit package list equals the folders of the five layers that hold an
    __init__.py (setuptools cannot discover packages under the renamed root)."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {"ltlswarm"} | {
        "ltlswarm." + ".".join(init.parent.relative_to(ROOT).parts)
        for layer in LAYERS for init in (ROOT / layer).rglob("__init__.py")
    }
    assert listed == found


def test_every_folder_with_python_code_is_a_package() -> None:
    """No namespace package by accident: a folder with modules has an __init__.py."""
    missing = sorted(
        str(folder.relative_to(ROOT))
        for layer in LAYERS for folder in [ROOT / layer, *(ROOT / layer).rglob("*")]
        if folder.is_dir() and any(folder.glob("*.py")) and not (folder / "__init__.py").exists()
    )
    assert not missing
