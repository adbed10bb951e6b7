"""The results trees a block is read from, their provenance, and the Markdown formatting the
blocks share."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import polars as pl

from g2p import io
from g2p.config import ConfigError

if TYPE_CHECKING:
    pass


DEG = 180.0 / math.pi
TASKS = ("cyclical", "p2p")
BEST = "fb1-tac1-multi"

BEGIN = re.compile(r"^(?P<indent>\s*)<!-- g2p:begin (?P<name>\S+) -->\s*$")
END = re.compile(r"^\s*<!-- g2p:end (?P<name>\S+) -->\s*$")
VALUE = re.compile(r"<!-- g2p:value (?P<name>\S+) -->(?P<text>.*?)<!-- g2p:/value -->")
ANY_MARK = re.compile(r"<!-- g2p:(?!value |/value)")
#: The commit in a provenance line: not compared by ``--check``.
COMMIT = re.compile(r"commit [0-9a-f]+(\+dirty)?")


class DocsError(ValueError):
    """A Markdown file or a tree ``g2p docs`` cannot use: one line naming file and line."""


# --- trees ---------------------------------------------------------------------------------------

#: What a study's blocks read: its summary (provenance), backward and ANOVA tables.
STUDY = ("summary.md", "tables/backward.parquet", "tables/anova.parquet")


@dataclass(frozen=True)
class TreeSpec:
    """A results tree as the registry names it: its root relative to the project, the config
    files of the command that makes it, the files a block needs there, and where its
    provenance is written (a Markdown page's header or a Parquet file's metadata)."""

    root: str
    configs: tuple[str, ...] = ("config/config.yaml",)
    needs: tuple[str, ...] = STUDY
    provenance: str | None = "summary.md"
    command: str | None = None
    in_project: bool = False  # committed files of the project (design runs), not under --root

    def make(self) -> str:
        """The command that makes the tree."""
        if self.command:
            return self.command
        if self.configs == ("config/config.yaml",):
            return "snakemake --cores 2"
        return "snakemake --cores 2 --configfile " + " ".join(self.configs)


@dataclass
class Tree:
    """A tree found on disk, read once per run of ``g2p docs``."""

    spec: TreeSpec
    path: Path
    config_dirs: tuple[Path, ...]
    _memo: dict[tuple, Any] = field(default_factory=dict)

    def memo(self, key: tuple, make: Callable[[], Any]) -> Any:
        """``make()`` once per tree and key: the blocks of a tree share its tables."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    def read(self, rel: str) -> pl.DataFrame:
        """A Parquet table of the tree (``io.read_parquet``: an unreadable file names itself)."""
        return self.memo(("read", rel), lambda: io.read_parquet(self.path / rel))

    def cfg(self, files: Sequence[str] | None = None) -> dict:
        """The merged config of the tree's command (or of ``files``), from the first of
        ``config_dirs`` that holds its files (the root read from, then this project)."""
        from g2p.config import load

        files = tuple(files or self.spec.configs)
        for d in self.config_dirs:
            if all((d / c).is_file() for c in files):
                return self.memo(("cfg", d, files), lambda d=d: load(*(d / c for c in files)))
        raise ConfigError(f"config files {list(files)} of {self.spec.root} not found under "
                          f"{', '.join(map(str, self.config_dirs))}")


def _header(path: Path) -> dict[str, str]:
    """Provenance of a page the pipeline wrote: its ``- key: value`` lines up to the first
    heading after the title (``summary.md``, ``limits.md``, ``injury/summary.md``)."""
    out: dict[str, str] = {}
    for line in path.read_text(encoding="utf-8").splitlines()[1:]:
        if line.startswith("#"):
            break
        m = re.match(r"^- ([\w ]+): `?([^`]*?)`?\s*$", line)
        if m:
            out[m.group(1).replace(" ", "_")] = m.group(2)
    return out


def provenance_text(tree: Tree) -> str:
    """``results/quick (config hash …, code hash …, commit …)``: what the tree says of itself;
    fields it does not record are left out."""
    name = tree.spec.root
    if tree.spec.provenance is None:
        return name
    path = tree.path / tree.spec.provenance
    if path.suffix == ".parquet":
        meta = io.read_meta(path)
        fields = {"config_hash": meta.get("config_hash"), "code_hash": meta.get("code_hash"),
                  "commit": meta.get("git_commit")}
    else:
        fields = _header(path)
    parts = []
    for key, label in (("config_hash", "config hash"), ("code_hash", "code hash"),
                       ("commit", "commit")):
        value = fields.get(key)
        if not value or value in ("unknown", "None"):
            continue
        if key == "commit":
            head, dirty = value.split("+", 1) if "+" in value else (value, "")
            value = head[:7] + (f"+{dirty}" if dirty else "")
        parts.append(f"{label} {value}")
    return f"{name} ({', '.join(parts)})" if parts else name


# --- entries --------------------------------------------------------------------------------

Render = Callable[[Sequence[Tree]], str]


@dataclass(frozen=True)
class Entry:
    """A named block or inline value: the trees it is read from and the function that renders
    it (Markdown for a block, a few characters for a value)."""

    trees: tuple[TreeSpec, ...]
    render: Render
    value: bool = False


def _preset(root: str, *files: str, needs: tuple[str, ...] | None = None) -> TreeSpec:
    kw = {} if needs is None else {"needs": needs}
    return TreeSpec(root, ("config/config.yaml", *files), **kw)


LIMITS = (*STUDY, "tables/ceiling.parquet", "tables/limits.parquet")
DEFAULT = TreeSpec("results/")
QUICK = _preset("results/quick", "config/quick.yaml")
TINY = _preset("results/tiny", "config/tiny.yaml")
WIDE = _preset("results/wide", "config/wide.yaml")
NONLINEAR = _preset("results/nonlinear", "config/nonlinear.yaml", needs=LIMITS)
WIDE_NONLINEAR = _preset("results/wide_nonlinear", "config/wide.yaml", "config/nonlinear.yaml",
                         "config/wide_nonlinear.yaml", needs=LIMITS)
AUTHORS = _preset("results/authors", "config/authors.yaml",
                  needs=(*STUDY, "tables/replication.parquet"))
BRIDGE = TreeSpec("results/authors", ("config/config.yaml", "config/authors.yaml"),
                  needs=("bridge.parquet",), provenance="bridge.parquet",
                  command="g2p bridge run results/authors/bridge.parquet")
INJURY = TreeSpec("results/injury", ("config/config.yaml", "config/injury.yaml"), needs=(
    "injury/summary.md", "injury/recovery_summary.parquet", "injury/equivalence.parquet",
    "injury/survival.parquet"), provenance="injury/summary.md")
AUDIT = TreeSpec("results/", needs=("audit/body.parquet",), provenance="audit/body.parquet",
                 command="snakemake --cores 2 audit")
MYOFINGER = _preset("results/myofinger", "config/myofinger.yaml")
MYOELBOW = _preset("results/myoelbow", "config/myoelbow.yaml")
DESIGN_MAPS = TreeSpec("docs/design_maps.jsonl", (), needs=(), provenance=None,
                       in_project=True,
                       command="g2p design maps docs/design/maps/*.yaml > docs/design_maps.jsonl")
DESIGN_MAPS_WIDE = TreeSpec(
    "docs/design_maps_wide.jsonl", (), needs=(), provenance=None, in_project=True,
    command="g2p design maps docs/design/maps/m[123]*.yaml --base config/config.yaml "
            "config/wide.yaml > docs/design_maps_wide.jsonl")


# --- formatting ----------------------------------------------------------------------------------

def fmt(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def count_of(k: int, n: int) -> str:
    return f"{k} of {n}" if n else "n/a"


def md_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "| --- " * len(head) + "|",
            *("| " + " | ".join(r) + " |" for r in rows)]


def task_names(df: pl.DataFrame) -> list[str]:
    found = set(df["task"].to_list())
    return [t for t in TASKS if t in found] + sorted(found - set(TASKS))
