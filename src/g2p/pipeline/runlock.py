"""One run at a time per results root, and hands-free resume after a kill.

Snakemake's lock files hold no process id, so after a SIGKILL (a laptop lid, an OOM kill, a
cluster preemption) it cannot tell a stale lock from a live run, and the next run refuses
until ``snakemake --unlock``. An OS lock can tell: every executing run takes ``flock`` on
``.g2p-run.lock`` in its results root for its whole life (the kernel drops it when the
process dies, however it dies). Whoever gets it knows no other run of that root is alive, so
the Snakemake locks that name that root's files are stale and are removed, and the workflow
profile's ``rerun-incomplete`` redoes the jobs that were in flight. A second run of the same
root while one is alive fails at once, naming the live one.

Presets keep their results under roots of their own (``results/tiny``, ``results``), so two
presets can run side by side in one checkout: their lock files differ, and Snakemake itself
lets two runs with disjoint outputs share ``.snakemake``. A lock file of Snakemake's is another
root's when a file it names lies in that root (the nearest directory holding a
``.g2p-run.lock``, so a root nested in another is told apart), and is left alone: it may be a
live run's. (Snakemake removes its whole lock directory when any run ends; each root's run
lock still keeps that root to one run.)

The Snakefile takes the lock at parse time in Snakemake's head process only: jobs re-parse the
Snakefile in their own processes (cluster jobs, group jobs) and must not wait on their own
head.
"""

from __future__ import annotations

import datetime
import fcntl
import os
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

LOCK = ".g2p-run.lock"
HOLDER = ".g2p-run.holder"
SNAKEMAKE_LOCKS = Path(".snakemake") / "locks"

# Snakemake options after which it runs no job and writes no output: they take no lock, so
# a dry run or a lint beside a live run still works.
READ_ONLY = frozenset({
    "-n", "--dry-run", "--dryrun", "--lint", "--unlock", "-l", "--list", "--list-rules",
    "--list-target-rules", "--lt", "-S", "--summary", "-D", "--detailed-summary", "--dag",
    "--rulegraph", "--filegraph", "--d3dag", "--report", "--lc", "--list-changes",
    "--li", "--list-input-changes", "--lp", "--list-params-changes", "--list-code-changes",
    "--lu", "--list-untracked", "--print-compilation", "--containerize", "--archive",
    "--cm", "--cleanup-metadata", "--cleanup-shadow", "-v", "--version", "-h", "--help",
    "--generate-unit-tests", "--export-cwl", "--list-conda-envs", "--conda-create-envs-only",
    "--list-resources",
})


class RunBusyError(RuntimeError):
    """Another run holds the results root."""


@dataclass(frozen=True)
class RunLock:
    """A held run lock: the open descriptor (kept for the process's life) and its file."""

    fd: int
    path: Path


def executes(argv: Sequence[str]) -> bool:
    """Whether a Snakemake command line runs jobs (not a dry run, a lint, a listing...)."""
    for arg in argv:
        if arg == "--":
            break
        name = arg.split("=", 1)[0]
        if name in READ_ONLY:
            return False
        if arg.startswith("-") and not arg.startswith("--") and arg[1:].isalpha() and (
                "n" in arg):  # a cluster of short flags such as -pn
            return False
    return True


def hold(root: str | Path, workdir: str | Path = ".") -> RunLock:
    """Take the run lock of the results root ``root`` (relative to ``workdir``, Snakemake's
    working directory), or fail at once naming the live run; then remove the Snakemake locks
    of that root's dead runs. Keep the returned lock referenced: it is released when the
    process ends."""
    workdir = Path(workdir).resolve()
    root = (workdir / root).resolve()
    path = root / LOCK
    root.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)  # not inherited by child processes
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise RunBusyError(f"another run of {root} is in progress ({holder(root)}): "
                           "wait for it to finish (or stop it), then run the same command "
                           "again; it resumes where that run stopped") from None
    from g2p import io  # here: only an executing run pays for its imports

    io.write_text(root / HOLDER,
                  f"pid {os.getpid()} on {socket.gethostname()}, started "
                  f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M:%S} UTC\n")
    clear_stale_locks(root, workdir)
    return RunLock(fd, path)


def holder(root: str | Path) -> str:
    """Who holds (or last held) the run lock of ``root``, as it wrote itself down."""
    try:
        return (Path(root) / HOLDER).read_text().strip() or "unknown process"
    except OSError:
        return "unknown process"


def owner_root(path: Path, workdir: Path, cache: dict[Path, Path | None]) -> Path | None:
    """The results root ``path`` lies in: its nearest directory (up to ``workdir``) that holds
    a run lock file; None outside every root."""
    d = path.parent
    seen = []
    found = None
    while True:
        if d in cache:
            found = cache[d]
            break
        seen.append(d)
        if (d / LOCK).is_file():
            found = d
            break
        if d == workdir or d.parent == d:
            break
        d = d.parent
    for s in seen:
        cache[s] = found
    return found


def clear_stale_locks(root: str | Path, workdir: str | Path = ".") -> list[Path]:
    """Remove the Snakemake lock files of ``workdir`` that name files of the results root
    ``root`` and of no other root: a dead run's, since the caller holds that root's run lock.
    Lock files of other roots (maybe a live run's) are left alone."""
    workdir = Path(workdir).resolve()
    root = Path(root).resolve()
    cache: dict[Path, Path | None] = {}
    removed = []
    for p in sorted((workdir / SNAKEMAKE_LOCKS).glob("*.lock")):
        try:
            names = [n.strip() for n in p.read_text().splitlines() if n.strip()]
        except OSError:  # gone meanwhile (its run ended)
            continue
        roots = {owner_root(Path(os.path.normpath(workdir / n)), workdir, cache)
                 for n in names} - {None}
        if roots == {root}:
            p.unlink(missing_ok=True)
            removed.append(p)
    return removed
