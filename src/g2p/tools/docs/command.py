"""The Markdown side: the markers parsed, the blocks rendered and written or checked, the
command line (``g2p docs``)."""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from g2p import io
from g2p.config import project_root
from g2p.tools.docs.registry import REGISTRY
from g2p.tools.docs.trees import (
    ANY_MARK,
    BEGIN,
    COMMIT,
    END,
    VALUE,
    DocsError,
    Entry,
    Tree,
    TreeSpec,
    provenance_text,
)

if TYPE_CHECKING:
    pass


# --- the Markdown --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Block:
    """A generated block of a file: its name, its marker lines (0-based) and indentation."""

    name: str
    begin: int
    end: int
    indent: str


@dataclass(frozen=True)
class Value:
    """An inline value: its name, its line (0-based) and the text it holds now."""

    name: str
    line: int
    text: str


def parse(path: Path, text: str, registry: Mapping[str, Entry]) -> tuple[list[Block], list[Value]]:
    """The blocks and values of one file; a malformed marker or an unknown name raises
    ``DocsError`` naming the file and line."""
    blocks: list[Block] = []
    values: list[Value] = []
    open_: tuple[str, int, str] | None = None

    def known(name: str, i: int, value: bool) -> None:
        entry = registry.get(name)
        kind = "value" if value else "block"
        if entry is None:
            raise DocsError(f"{path}:{i + 1}: unknown {kind} name '{name}' (g2p docs --list "
                            "names them all)")
        if entry.value != value:
            what = ("an inline value, not a block" if entry.value
                    else "a block, not an inline value")
            raise DocsError(f"{path}:{i + 1}: '{name}' is {what}")

    for i, line in enumerate(text.splitlines()):
        if m := BEGIN.match(line):
            if open_ is not None:
                raise DocsError(f"{path}:{i + 1}: block '{m['name']}' begins inside block "
                                f"'{open_[0]}' (line {open_[1] + 1}), which has no end marker")
            known(m["name"], i, False)
            open_ = (m["name"], i, m["indent"])
        elif m := END.match(line):
            if open_ is None or open_[0] != m["name"]:
                raise DocsError(f"{path}:{i + 1}: end of block '{m['name']}' without its "
                                "begin marker")
            blocks.append(Block(open_[0], open_[1], i, open_[2]))
            open_ = None
        else:
            if ANY_MARK.search(line):
                raise DocsError(f"{path}:{i + 1}: malformed g2p marker: {line.strip()!r}")
            for v in VALUE.finditer(line):
                known(v["name"], i, True)
                values.append(Value(v["name"], i, v["text"]))
            if "g2p:value" in VALUE.sub("", line) or "g2p:/value" in VALUE.sub("", line):
                raise DocsError(f"{path}:{i + 1}: inline value without its end marker "
                                "(<!-- g2p:/value --> on the same line)")
    if open_ is not None:
        raise DocsError(f"{path}:{open_[1] + 1}: block '{open_[0]}' has no end marker")
    return blocks, values


@dataclass
class Outcome:
    """What ``render_all`` found: the rendered text of each name whose trees exist, and for
    each name whose trees are missing, (tree, what is missing, the command that makes it)."""

    rendered: dict[str, str] = field(default_factory=dict)
    missing: dict[str, list[tuple[str, str, str]]] = field(default_factory=dict)


def locate(spec: TreeSpec, root: Path, project: Path) -> tuple[Path, str | None]:
    """Where a tree is on disk, and what of it is missing (None: everything is there)."""
    path = (project if spec.in_project else root) / spec.root
    if not path.exists():
        return path, "is missing"
    absent = [n for n in spec.needs if not (path / n).exists()]
    return path, (f"is incomplete (no {', '.join(absent)})" if absent else None)


def render_all(names: Sequence[str], registry: Mapping[str, Entry], root: Path,
               project: Path) -> Outcome:
    """Render every name whose trees all exist; a tree that exists but cannot be read raises
    ``DocsError`` naming the name and the file."""
    out = Outcome()
    trees: dict[TreeSpec, Tree] = {}
    for name in dict.fromkeys(names):
        entry = registry[name]
        found, missing = [], []
        for spec in entry.trees:
            path, why = locate(spec, root, project)
            if why is not None:
                missing.append((_shown(path, spec, root), why, spec.make()))
                continue
            found.append(trees.setdefault(spec, Tree(spec, path, (root, project))))
        if missing:
            out.missing[name] = missing
            continue
        try:
            body = entry.render(found).strip("\n")
            if not entry.value:
                prov = " and ".join(provenance_text(t) for t in found)
                body = f"_Generated by `g2p docs` from {prov}._\n\n{body}"
        except (ValueError, KeyError, OSError) as e:  # ConfigError, io's errors name the file
            where = ", ".join(str(t.path) for t in found)
            raise DocsError(f"'{name}' from {where}: {e}") from e
        out.rendered[name] = body
    return out


def _shown(path: Path, spec: TreeSpec, root: Path) -> str:
    """A tree as messages name it: as the registry does when read from here, else its path."""
    return spec.root if spec.in_project or root.resolve() == Path.cwd().resolve() else str(path)


def apply(text: str, blocks: Sequence[Block], values: Sequence[Value],
          rendered: Mapping[str, str]) -> str:
    """The file's text with every rendered block and value in place (others as they are)."""
    lines = text.splitlines(keepends=True)
    for b in sorted(blocks, key=lambda b: b.begin, reverse=True):
        if b.name not in rendered:
            continue
        new = [(b.indent + ln if ln else "") + "\n" for ln in rendered[b.name].split("\n")]
        lines[b.begin + 1:b.end] = new
    out = "".join(lines)  # values are found again by their markers: blocks moved their lines
    if not values:
        return out

    def sub(m: re.Match) -> str:
        name = m["name"]
        text = rendered.get(name, m["text"])
        return f"<!-- g2p:value {name} -->{text}<!-- g2p:/value -->"

    return VALUE.sub(sub, out)


def block_text(text: str, b: Block) -> str:
    """A block's current content, without the indentation its markers set."""
    lines = text.splitlines()[b.begin + 1:b.end]
    return "\n".join(ln[len(b.indent):] if ln.startswith(b.indent) else ln.lstrip()
                     for ln in lines)


def _same(a: str, b: str) -> bool:
    return COMMIT.sub("commit …", a) == COMMIT.sub("commit …", b)


def default_files(project: Path) -> list[Path]:
    """README.md and docs/*.md of the project."""
    if not (project / "README.md").is_file():
        raise DocsError(f"no README.md in {project}: run g2p docs in the project's root, or "
                        "name the files")
    return [project / "README.md", *sorted((project / "docs").glob("*.md"))]


def run(files: Sequence[Path], root: Path, check: bool, strict: bool = False,
        registry: Mapping[str, Entry] = REGISTRY, project: Path = Path("."),
        out: Callable[[str], None] = print) -> int:
    """Rewrite (or with ``check`` compare) every block and value of ``files``; the exit code:
    0 done (or equal), 1 a block differs (``check``) or, with ``strict``, a tree is missing."""
    texts, parsed = {}, {}
    for f in files:
        if not f.is_file():
            raise DocsError(f"{f}: no such file")
        texts[f] = f.read_text(encoding="utf-8")
        parsed[f] = parse(f, texts[f], registry)
    names = [x.name for bs, vs in parsed.values() for x in (*bs, *vs)]
    result = render_all(names, registry, root, project)
    differ, changed = [], {}
    for f in files:
        blocks, values = parsed[f]
        for b in blocks:
            new = result.rendered.get(b.name)
            if new is not None and not _same(block_text(texts[f], b), new):
                where = " and ".join(_shown(root / s.root, s, root) for s in registry[b.name].trees)
                differ.append(f"{f}: block '{b.name}' differs from {where}")
                if check:
                    diff = difflib.unified_diff(block_text(texts[f], b).splitlines(),
                                                new.splitlines(), "committed", "tree", n=0,
                                                lineterm="")
                    differ += [f"    {d}" for d in list(diff)[2:14]]
        for v in values:
            new = result.rendered.get(v.name)
            if new is not None and new != v.text:
                where = " and ".join(_shown(root / s.root, s, root) for s in registry[v.name].trees)
                differ.append(f"{f}:{v.line + 1}: value '{v.name}' differs from {where} "
                              f"({v.text!r}; the tree gives {new!r})")
        new_text = apply(texts[f], blocks, values, result.rendered)
        if new_text != texts[f]:
            changed[f] = new_text
    by_tree: dict[tuple[str, str, str], list[str]] = defaultdict(list)
    for f in files:
        for x in (*parsed[f][0], *parsed[f][1]):
            for miss in result.missing.get(x.name, ()):
                by_tree[miss].append(f"{f}: {'value' if registry[x.name].value else 'block'} "
                                     f"'{x.name}'")
    for (tree, why, command), where in by_tree.items():
        out(f"{tree} {why}; make it with: {command}")
        out("\n".join(f"    {w}" for w in dict.fromkeys(where)))
    if check:
        for line in differ:
            out(line)
        if not differ:
            n = len(set(names) - set(result.missing))
            out(f"docs: {n} blocks and values equal their trees"
                + (f"; {len(by_tree)} trees missing" if by_tree else ""))
        return 1 if differ or (strict and by_tree) else 0
    for f, new_text in changed.items():
        io.write_text(f, new_text)
        out(f"{f}: rewritten")
    return 1 if strict and by_tree else 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="g2p docs", formatter_class=argparse.RawDescriptionHelpFormatter,
        description=__doc__)
    ap.add_argument("files", nargs="*", type=Path,
                    help="Markdown files (default: README.md and docs/*.md)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a block differs from its tree (a missing "
                         "tree is listed, and fails only with --strict)")
    ap.add_argument("--strict", action="store_true",
                    help="a missing tree fails too (exit 1)")
    ap.add_argument("--root", type=Path, default=None,
                    help="the folder holding the results trees (default: here if this is a "
                         "checkout, else the checkout holding this package)")
    ap.add_argument("--list", action="store_true",
                    help="list every block and value name, its trees and their commands")
    a = ap.parse_args(argv)
    if a.list:
        for name, e in REGISTRY.items():
            kind = "value" if e.value else "block"
            print(f"{name} ({kind}): " + "; ".join(f"{s.root} <- {s.make()}" for s in e.trees))
        return 0
    here = Path.cwd()
    checkout = project_root()
    try:
        files = a.files or default_files(here if (here / "README.md").is_file() else checkout)
        root = a.root or (here if (here / "Snakefile").is_file() else checkout)
        return run(files, root, a.check, a.strict)
    except DocsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
