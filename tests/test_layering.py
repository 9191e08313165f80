"""Pure layers stay pure: planners/ and protocols/ import no I/O frameworks."""

from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
FORBIDDEN = {"asyncio", "zenoh", "pymavlink", "httpx", "socket", "actors", "drivers"}
# The HTTP clients of the LLM backends (planners/subtasks/backends/) are the one exception.
ALLOWED_PREFIXES = {"planners/subtasks/backends/": {"httpx", "asyncio"}}


def _imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


PURE_FILES = sorted(
    p for layer in ("planners", "protocols") for p in (ROOT / layer).rglob("*.py")
)


@pytest.mark.parametrize("path", PURE_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_pure_layer_imports_no_io(path: pathlib.Path) -> None:
    """A module of planners/ or protocols/ imports neither asyncio, zenoh, pymavlink nor sockets."""
    relative = str(path.relative_to(ROOT))
    allowed: set[str] = set()
    for prefix, names in ALLOWED_PREFIXES.items():
        if relative.startswith(prefix):
            allowed |= names
    bad = (_imports(path) & FORBIDDEN) - allowed
    assert not bad, f"{relative} imports {sorted(bad)}"
