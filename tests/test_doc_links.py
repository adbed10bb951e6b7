"""The documentation a reader follows: its commands, its links and their anchors."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "config" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
CONFIG_WORD = re.compile(r"[\w./<>$()-]+\.(yaml|yml|json)|\.\.\.|\$\(CONFIG\)\)?|my\w*\.yaml")


def test_documented_commands_put_targets_before_configfile():
    """Snakemake reads every word after ``--configfile`` as a config file (README.md): no
    documented command has a target there."""
    bad = []
    for path in [*DOCS, ROOT / "Makefile"]:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            head, sep, tail = line.partition("--configfile")
            if not sep or "snakemake" not in head:  # a command, not prose about the option
                continue
            after = re.split(r"[`#]", tail)[0].split()
            for word in after:
                if word.startswith("-"):
                    break
                if not CONFIG_WORD.fullmatch(word.strip("`,;")):
                    bad.append(f"{path.relative_to(ROOT)}:{n}: {word!r} after --configfile")
    assert not bad, "\n".join(bad)


LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _prose(path: Path) -> str:
    """A Markdown file without its code blocks and code spans (no links there)."""
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return re.sub(r"`[^`\n]*`", "", text)


def relative_links(path: Path, anchors: bool = False) -> list[str]:
    """The link targets of a Markdown file that name a file of the repository or a heading (no
    scheme); without their anchors unless ``anchors``, and then bare anchors too."""
    out = []
    for target in LINK.findall(_prose(path)):
        if re.match(r"[a-z][a-z0-9+.-]*:", target) or (target.startswith("#") and not anchors):
            continue
        out.append(target if anchors else target.split("#", 1)[0])
    return out


def headings(path: Path) -> set[str]:
    """The anchors of a Markdown file's headings, as GitHub makes them (lower case, spaces to
    hyphens, other punctuation dropped; a repeated heading gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path).splitlines():
        m = re.match(r"#{1,6}\s+(.*)", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(f"{slug}-{n}" if n else slug)
    return out


def test_every_relative_markdown_link_points_to_an_existing_file():
    broken = [f"{path.relative_to(ROOT)}: {target}" for path in DOCS
              for target in relative_links(path) if not (path.parent / target).exists()]
    assert not broken, "links to no file:\n" + "\n".join(broken)


def test_every_anchor_of_a_markdown_link_is_a_heading_there():
    broken = []
    for path in DOCS:
        for target in relative_links(path, anchors=True):
            name, _, anchor = target.partition("#")
            dest = path.parent / name if name else path
            if anchor and dest.suffix == ".md" and dest.is_file() and anchor not in headings(
                    dest):
                broken.append(f"{path.relative_to(ROOT)}: {target}")
    assert not broken, "links to no heading:\n" + "\n".join(broken)


def test_the_link_check_sees_the_links():
    """The check is not vacuous: README.md links into docs/ and config/."""
    links = relative_links(ROOT / "README.md")
    assert "docs/methods.md" in links and "config/README.md" in links


# What a reader of the code, the workflow, the config or the docs cannot open: the study's
# private notes, the shared folder beside the repository, the project's own issue numbers
# (an upstream one, owner/repo#N or its URL, opens).
UNOPENABLE = re.compile(r"\bSTUDY(\.md|\s+section)\b|\.\./shared\b|\bshared/reference\b"
                        r"|[Ii]ssue\s*#\s*\d+|(?<![\w/.-])#\d+\b(?!-)")
SCANNED = ("src", "workflow", "config", "docs")
SCANNED_FILES = ("README.md", "CHANGELOG.md", "Makefile", "Snakefile", "CITATION.cff",
                 "pyproject.toml")


def unopenable_references(text: str) -> list[str]:
    return [m.group(0) for m in UNOPENABLE.finditer(text)]


def test_no_file_cites_what_a_reader_cannot_open():
    files = [ROOT / f for f in SCANNED_FILES] + [
        p for d in SCANNED for p in sorted((ROOT / d).rglob("*"))
        if p.is_file() and p.suffix in (".py", ".smk", ".md", ".yaml", ".yml", ".rst", ".txt")]
    found = [f"{p.relative_to(ROOT)}:{n}: {hit!r}" for p in files
             for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             for hit in unopenable_references(line)]
    assert not found, "\n".join(found)


def test_the_scan_finds_what_it_looks_for():
    assert unopenable_references("ANOVAs (STUDY section 6); see STUDY.md") == [
        "STUDY section", "STUDY.md"]
    assert unopenable_references("../shared/reference and issue #12, or just #7") == [
        "../shared", "issue #12", "#7"]
    assert unopenable_references("snakemake/snakemake#3955, [a](#8-statistics), x.html#3") == []


def _injury_rows() -> list[dict[str, str]]:
    """The injured stages' rows of docs/results.md's tables at 30 refinements (both maps)."""
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    section = text.split("### Injury at 30 refinements", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and cells[1] in ("weak", "cut") and cells[0] in ("cyclical", "p2p"):
            rows.append(dict(zip(("task", "case", "recovered", "median", "reference", "last",
                                  "ratio", "tost"), cells, strict=True)))
    return rows


def test_the_readmes_injury_sentence_says_what_docs_results_measured():
    """README.md's injury claim (inline values of ``g2p docs``) agrees with the injury tables
    of docs/results.md (30 refinements, both maps) and names its reference, the healthy
    floor's error."""
    rows = _injury_rows()
    assert len(rows) == 8, rows  # two maps x two tasks x weak, cut
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    claim = readme.split("**After an injury**", 1)[1].split("Every table", 1)[0]
    claim = re.sub(r"<!-- g2p:/?value ?\S* ?-->", "", claim)
    ratios = [float(r["ratio"].split()[0]) for r in rows]
    assert f"{min(ratios):.1f}-{max(ratios):.1f} times" in claim, claim
    k = sum(int(r["recovered"].split("/")[0]) for r in rows)
    n = sum(int(r["recovered"].split("/")[1]) for r in rows)
    assert f"{k} of {n} seed-stages" in claim, claim
    assert "within 10 %" in claim and "healthy floor" in claim and "30 refinements" in claim
