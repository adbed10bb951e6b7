"""``g2p``: one command line for the tools around the study.

``g2p body --case floor`` prints that case's MJCF (open it with ``python -m mujoco.viewer
--mjcf``); ``g2p body --assets assets`` writes every case of the config there (the committed
``assets/<case>.xml``). ``g2p bench``, ``g2p compare``, ``g2p docs``, ``g2p video``,
``g2p design`` ... are the tools of ``g2p.tools`` and ``g2p.video`` (``g2p <tool> --help``);
their module forms (``python -m g2p.tools.bench``, ...) work too. The study itself runs
through Snakemake.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the command line starts without loading the settings
    from g2p.settings import Settings

#: Subcommand -> (module whose ``main(argv)`` runs it, one line of help).
TOOLS: dict[str, tuple[str, str]] = {
    "bench": ("g2p.tools.bench", "benchmarks that print their figures beside their floor"),
    "boxes": ("g2p.tools.boxes", "task boxes of an MJCF body from its babbling on design seeds"),
    "bridge": ("g2p.tools.bridge", "the authors' preset with one key at a time switched to ours"),
    "compare": ("g2p.tools.compare", "compare two results roots by their data, bit for bit"),
    "design": ("g2p.tools.design", "the body's design pass: screen candidates, tabulate"),
    "docs": ("g2p.tools.docs.command", "write (or --check) the docs' tables from the trees"),
    "video": ("g2p.video", "render one recorded trial to MP4, HTML and a filmstrip"),
}


def write_assets(s: Settings, out: str | Path) -> list[Path]:
    """Every case's MJCF of the settings, as the builder writes it, into ``out/<case>.xml``."""
    from g2p.body.quadruped import case_mjcf
    from g2p.io import atomic_write

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, case in s.cases.items():
        path = out / f"{name}.xml"
        text = case_mjcf(s.body, case)
        atomic_write(path, lambda tmp, text=text: Path(tmp).write_text(text, encoding="utf-8"))
        written.append(path)
    return written


def body_main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="g2p body", description=(
        "Print one case's MJCF as the simulation compiles it, or write every case's."))
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--case", help="the case to print (e.g. floor)")
    which.add_argument("--assets", metavar="DIR", help="write every case to DIR/<case>.xml")
    ap.add_argument("--config", nargs="+",
                    help="config files, later ones win (default: the checkout's "
                         "config/config.yaml, from any directory)")
    a = ap.parse_args(argv)
    from g2p.body import check
    from g2p.body.quadruped import case_mjcf
    from g2p.config import DEFAULT_CONFIG, ConfigError, error_line, project_file

    a.config = a.config or [project_file(DEFAULT_CONFIG)]

    try:
        s = check.load(*a.config)
        if a.assets and s.body.mjcf is not None:
            raise ConfigError("--assets writes the quadruped's cases; an MJCF body's model is "
                              f"its own file, {s.body.mjcf.model!r} (print a case with --case)")
        if a.assets:
            for path in write_assets(s, a.assets):
                print(path)
            return 0
        case = s.case(a.case)
    except (ConfigError, KeyError) as e:
        print(error_line(e), file=sys.stderr)
        return 2
    if s.body.mjcf is not None:  # the user's model with the case's load, as compiled
        from g2p.body import mjcf

        spec = mjcf.spec(s.body.mjcf, case)
        spec.compile()
        sys.stdout.write(spec.to_xml())
        return 0
    sys.stdout.write(case_mjcf(s.body, case))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = {"body": "print a case's MJCF (or write them all: --assets DIR)",
                **{k: h for k, (_, h) in TOOLS.items()}}
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in commands:
        ap = argparse.ArgumentParser(prog="g2p", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
        sub = ap.add_subparsers(dest="command", metavar="COMMAND")
        for name, text in commands.items():
            sub.add_parser(name, help=text, add_help=False)
        if not argv or argv[0] in ("-h", "--help"):
            ap.print_help()
            return 0
        ap.parse_args(argv[:1])  # an unknown command: argparse names it and the choices
    name, rest = argv[0], argv[1:]
    from g2p.config import ConfigError, error_line

    try:
        if name == "body":
            return body_main(rest)
        module = importlib.import_module(TOOLS[name][0])
        return int(module.main(rest) or 0)
    except (ConfigError, FileNotFoundError) as e:  # a bad config or a missing file: one line
        print(error_line(e), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
