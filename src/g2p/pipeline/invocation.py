"""The command line of the Snakemake run that wrote a page (``summary.md``, ``replication.md``,
``injury/summary.md``), as it was typed, not rebuilt from the config files.

Snakemake's head process records its own ``sys.argv`` at parse time and leaves it in the
environment (``COMMAND_ENV``) for its job processes (cluster and group jobs re-parse the
Snakefile with a command line of their own). The rules pass it as a param of type
:class:`Command`, not ``str``: Snakemake's params rerun trigger compares only values of plain
types (str, numbers, lists, dicts, ...) and leaves any other out, so running the same study with
another command line (``--cores 1``) does not make its pages stale.
"""

from __future__ import annotations

import os
import shlex
from collections.abc import Sequence
from dataclasses import dataclass

COMMAND_ENV = "G2P_SNAKEMAKE_COMMAND"


@dataclass(frozen=True)
class Command:
    """A command line as a page prints it; ``str()`` gives the text."""

    text: str

    def __str__(self) -> str:
        return self.text


def command_line(argv: Sequence[str], main_process: bool = True) -> Command:
    """The head process's command line (``argv`` is its ``sys.argv``; the program is written
    ``snakemake``, however it was started), which it also leaves in the environment; a job
    process reads the head's from there."""
    if not main_process:
        return Command(os.environ.get(COMMAND_ENV, "snakemake"))
    text = shlex.join(["snakemake", *argv[1:]])
    os.environ[COMMAND_ENV] = text
    return Command(text)
