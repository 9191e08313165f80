"""The layer contract: protocols <- planners <- drivers <- actors <- tools, checked on the source.

- a module imports product modules of its own layer or of the layers before it only;
- Zenoh is imported by the one bus adapter (and by `bench bus`, whose baseline is plain
  zenoh-python);
- planners/ and protocols/ start no threads or processes, open no sockets, write no files
  and no environment variables, and import neither asyncio, zenoh, pymavlink nor httpx;
- no import circle among product modules, counting every import (lazy ones and those under
  TYPE_CHECKING too: a circle is a design knot whether Python trips on it or not);
- no module of actors/ is longer than 400 lines.
Imports are read with `ast`, nothing is imported.
"""

from __future__ import annotations

import ast
import pathlib
from collections.abc import Iterator

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
LAYERS = ("protocols", "planners", "drivers", "actors", "tools")
ZENOH_ALLOWED = {"actors/runtime/bus.py", "tools/bench/bus.py"}
IMPURE_MODULES = {
    "asyncio", "zenoh", "pymavlink", "httpx", "socket", "threading", "subprocess",
    "multiprocessing", "concurrent", "sqlite3", "tempfile", "shutil",
}
FILE_WRITES = {"write_text", "write_bytes", "mkdir", "unlink", "rename", "replace", "touch",
               "rmdir", "save", "savez", "putenv", "setdefault", "remove", "makedirs"}
MAX_ACTOR_LINES = 400


def product_files() -> list[pathlib.Path]:
    """Every Python file of the five layers."""
    return sorted(p for layer in LAYERS for p in (ROOT / layer).rglob("*.py"))


def module_name(path: pathlib.Path) -> str:
    """`ltlswarm.<dotted path>` of a product file (packages by their __init__)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["ltlswarm", *parts])


def imported(path: pathlib.Path) -> Iterator[str]:
    """Every module `path` imports, absolute (relative imports resolved), at any depth."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package.pop()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], base]).rstrip(".")
            yield base
            for alias in node.names:
                yield f"{base}.{alias.name}"


def layer_of(module: str) -> str | None:
    """The layer of a product module name, None for anything else."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "ltlswarm" and parts[1] in LAYERS else None


def relative(path: pathlib.Path) -> str:
    return str(path.relative_to(ROOT))


FILES = product_files()
MODULES = {module_name(p): p for p in FILES}


@pytest.mark.parametrize("path", FILES, ids=relative)
def test_imports_follow_the_layer_order(path: pathlib.Path) -> None:
    """A module imports product code of its own layer or an earlier one, never a later."""
    own = LAYERS.index(layer_of(module_name(path)) or "tools")
    later = sorted({name for name in imported(path)
                    if (layer := layer_of(name)) is not None and LAYERS.index(layer) > own})
    assert not later, f"{relative(path)} imports later layers: {later}"


@pytest.mark.parametrize("path", FILES, ids=relative)
def test_zenoh_only_in_the_bus_adapter(path: pathlib.Path) -> None:
    """Only the bus adapter (and the plain-Zenoh baseline of `bench bus`) imports zenoh."""
    uses = any(name.split(".")[0] == "zenoh" for name in imported(path))
    assert not uses or relative(path) in ZENOH_ALLOWED, f"{relative(path)} imports zenoh"


PURE = [p for p in FILES if layer_of(module_name(p)) in ("protocols", "planners")]


@pytest.mark.parametrize("path", PURE, ids=relative)
def test_pure_layers_do_no_io(path: pathlib.Path) -> None:
    """planners/ and protocols/: no I/O frameworks, threads, sockets, file or env writes."""
    bad = sorted({n.split(".")[0] for n in imported(path)} & IMPURE_MODULES)
    assert not bad, f"{relative(path)} imports {bad}"
    tree = ast.parse(path.read_text())
    writes = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in FILE_WRITES:
            target = ast.unparse(node.func.value)
            if node.func.attr == "setdefault" and "environ" not in target:
                continue  # dict.setdefault
            if node.func.attr in ("replace", "remove", "save") and not (
                    target in ("os", "np", "numpy") or target.endswith("path")):
                continue  # str.replace, list.remove, dataclasses.replace
            writes.append(ast.unparse(node))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "open":
            mode = node.args[1] if len(node.args) > 1 else next(
                (k.value for k in node.keywords if k.arg == "mode"), None)
            if isinstance(mode, ast.Constant) and set(str(mode.value)) & set("wax+"):
                writes.append(ast.unparse(node))
        elif isinstance(node, ast.Subscript | ast.Attribute) and isinstance(
                getattr(node, "ctx", None), ast.Store) and "environ" in ast.unparse(node):
            writes.append(ast.unparse(node))
    assert not writes, f"{relative(path)} writes files or the environment: {writes}"


def import_graph() -> dict[str, set[str]]:
    """Product module -> the product modules it imports (a name that is an attribute of a
    module counts as that module)."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        targets = set()
        for target in imported(path):
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name and not name.startswith(target + "."):
                targets.add(target)
        graph[name] = targets
    return graph


def test_no_import_circles() -> None:
    """No product module reaches itself through imports (a parent package importing its
    own children is not a circle: children never import their package's __init__)."""
    graph = import_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(node: str) -> None:  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    assert not circles, f"import circles: {circles}"


@pytest.mark.parametrize("path", [p for p in FILES if relative(p).startswith("actors/")],
                         ids=relative)
def test_actor_modules_stay_small(path: pathlib.Path) -> None:
    """An actor shell is a few hundred lines: no module of actors/ over 400."""
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_ACTOR_LINES, f"{relative(path)} has {lines} lines"


def _swallowed_import_errors(tree: ast.AST) -> list[int]:
    """Lines of `except ImportError` (or ModuleNotFoundError) handlers that do not raise."""
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ExceptHandler) or node.type is None:
            continue
        caught = node.type.elts if isinstance(node.type, ast.Tuple) else [node.type]
        names = {c.id for c in caught if isinstance(c, ast.Name)}
        if names & {"ImportError", "ModuleNotFoundError"} and not any(
            isinstance(inner, ast.Raise) for inner in ast.walk(node)
        ):
            lines.append(node.lineno)
    return lines


@pytest.mark.parametrize("path", FILES, ids=relative)
def test_a_missing_module_is_never_swallowed(path: pathlib.Path) -> None:
    """A product module that catches ImportError raises a clear error of its own: a broken
    or missing module never quietly gives a run without its part."""
    lines = _swallowed_import_errors(ast.parse(path.read_text()))
    assert not lines, f"{relative(path)} swallows ImportError at lines {lines}"


def test_the_import_error_check_sees_a_swallow() -> None:
    """The check above flags a handler that carries on and passes one that raises."""
    swallow = "try:\n    import x\nexcept (ValueError, ImportError):\n    x = None\n"
    reraise = "try:\n    import x\nexcept ImportError as e:\n    raise RuntimeError('x') from e\n"
    assert _swallowed_import_errors(ast.parse(swallow)) == [3]
    assert _swallowed_import_errors(ast.parse(reraise)) == []
