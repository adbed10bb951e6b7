"""The package's rooms: every import arrow runs one way (no circle, nothing upward), no module
is over 500 lines, and the README's layout names every room and module.

The arrows are the imports that run (function-level ones included, ``if TYPE_CHECKING:``
blocks not), read from the code as the code hash reads them."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "g2p"
#: The layers, bottom first: a module may import its own layer and those below it.
LAYERS = {
    "base": 0, "body": 1, "learning": 2, "analysis": 3, "top": 4,
}


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return LAYERS["base"]
    room = parts[1]
    if room in ("config", "io", "names", "settings", "schemas"):
        return LAYERS["base"]
    if room in ("body", "learning", "analysis"):
        return LAYERS[room]
    return LAYERS["top"]  # cli, pipeline, tools, video


def modules() -> dict[str, Path]:
    out = {}
    for path in PKG.rglob("*.py"):
        parts = path.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports(path: Path, module: str, is_pkg: bool) -> set[str]:
    """The g2p modules an import statement of ``path`` names (running ones only)."""
    out: set[str] = set()
    stack: list[ast.AST] = [ast.parse(path.read_text(encoding="utf-8"))]
    package = module if is_pkg else module.rsplit(".", 1)[0]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) \
                and node.test.id == "TYPE_CHECKING":
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "g2p"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "g2p":
                out.add(target)
                out |= {f"{target}.{a.name}" for a in node.names}
        stack.extend(ast.iter_child_nodes(node))
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {m: {t for t in imports(p, m, p.name == "__init__.py") if t in mods and t != m}
            for m, p in mods.items()}


def test_no_arrow_runs_upward():
    g = graph()
    assert {"g2p.body.model", "g2p.learning.net", "g2p.analysis.stats"} <= g[
        "g2p.pipeline.jobs"] | {t for ts in g.values() for t in ts}, "the graph reads no arrows"
    upward = [f"{m} -> {t}" for m, targets in g.items() for t in targets
              if layer(t) > layer(m)]
    assert not upward, upward


def test_the_import_graph_has_no_circle():
    g = graph()
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(g[m]):
            if state.get(t) == 1:
                pytest.fail("import circle: " + " -> ".join([*path[path.index(t):], t]))
            if t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])


def test_no_module_is_over_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in PKG.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500}
    assert not long, long


def test_each_room_says_what_it_holds_and_imports_nothing():
    """A room's ``__init__`` is its docstring: importing one of its modules runs (and
    hashes) only that module."""
    for room in ("body", "learning", "analysis"):
        tree = ast.parse((PKG / room / "__init__.py").read_text(encoding="utf-8"))
        assert ast.get_docstring(tree), room
        assert len(tree.body) == 1, f"g2p.{room}/__init__.py holds more than its docstring"


def test_the_readme_layout_names_every_room_and_module():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    layout = text[text.index("## Layout"):text.index("## How to cite")]
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `src/g2p/([\w/]*)` \| (.*)$",
                                                         layout, re.M)}
    for room in ("body", "learning", "analysis", "pipeline", "tools", "video"):
        row = rows.get(f"{room}/")
        assert row is not None, f"the README's layout has no row for src/g2p/{room}/"
        names = {p.stem for p in (PKG / room).glob("*.py") if p.stem not in ("__init__",
                                                                           "__main__")}
        missing = {n for n in names if f"`{n}`" not in row}
        assert not missing, f"src/g2p/{room}/: the README's layout omits {sorted(missing)}"
    top = rows[""]
    for name in ("settings", "config", "io", "names", "cli"):
        assert f"`{name}`" in top, name
