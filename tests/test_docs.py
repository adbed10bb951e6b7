"""The documentation a reader follows: its commands and its links."""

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
