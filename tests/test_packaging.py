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


def test_a_built_wheel_installs_only_ltlswarm(tmp_path: pathlib.Path) -> None:
    """The wheel built from the tree holds the package `ltlswarm` (with its configs, so an
    installed copy runs the demo) and its dist-info, nothing else: no `actors`, `tests` or
    `tools` at the top of site-packages."""
    import subprocess
    import sys
    import zipfile

    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(tmp_path), str(ROOT)],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = tmp_path.glob("ltlswarm-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names}
    assert tops == {"ltlswarm", wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1]
                    + ".dist-info"}
    assert "ltlswarm/configs/scenarios/plant_hard.toml" in names
    assert "ltlswarm/actors/runtime/bus.py" in names
    assert not [n for n in names if n.startswith("ltlswarm/tests/")]
