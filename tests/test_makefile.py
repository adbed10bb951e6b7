"""``make clean`` and ``make clean-all`` in a scratch copy of the Makefile: they say what they
delete, delete one results root only when named, and every preset's only when confirmed."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from g2p.pipeline import runlock

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="no make")


@pytest.fixture
def checkout(tmp_path) -> Path:
    """The Makefile beside a Snakefile, two presets' results, logs/ and .snakemake/."""
    shutil.copy2(ROOT / "Makefile", tmp_path / "Makefile")
    (tmp_path / "Snakefile").write_text("")
    for preset in ("quick", "tiny"):
        (tmp_path / "results" / preset / "logs").mkdir(parents=True)
        (tmp_path / "results" / preset / "summary.md").write_text("x\n")
    (tmp_path / "src").mkdir()
    (tmp_path / "logs").mkdir()
    (tmp_path / ".snakemake").mkdir()
    return tmp_path


def make(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=60)


def _left(cwd: Path) -> set[str]:
    return {str(p.relative_to(cwd)) for p in cwd.rglob("*")}


def test_clean_deletes_the_named_root_only_and_says_so(checkout):
    proc = make(checkout, "clean", "ROOT=results/quick")
    assert proc.returncode == 0, proc.stderr
    assert "make clean: deleting results/quick" in proc.stdout
    assert not (checkout / "results" / "quick").exists()
    assert (checkout / "results" / "tiny" / "summary.md").is_file()
    assert (checkout / ".snakemake").is_dir() and (checkout / "src").is_dir()


@pytest.mark.parametrize(("args", "says"), [
    ((), "name the results root"),
    (("ROOT=results",), "make clean-all CONFIRM=yes"),
    (("ROOT=.",), "is the checkout"),
    (("ROOT=src",), "src is no results root"),
    (("ROOT=results/nope",), "results/nope does not exist"),
], ids=["no-root", "every-preset", "checkout", "not-a-root", "missing"])
def test_clean_refuses_in_one_line_and_deletes_nothing(checkout, args, says):
    before = _left(checkout)
    proc = make(checkout, "clean", *args)
    assert proc.returncode != 0
    ours = [line for line in proc.stderr.splitlines() if line.startswith("make clean:")]
    assert len(ours) == 1 and says in ours[0] and "nothing deleted" in ours[0], proc.stderr
    assert _left(checkout) == before


def test_clean_refuses_a_root_with_a_live_run(checkout):
    lock = runlock.hold("results/tiny", checkout)
    try:
        proc = make(checkout, "clean", "ROOT=results/tiny")
    finally:
        os.close(lock.fd)
    assert proc.returncode != 0 and "in progress" in proc.stderr and f"pid {os.getpid()}" in (
        proc.stderr)
    assert (checkout / "results" / "tiny" / "summary.md").is_file()
    assert make(checkout, "clean", "ROOT=results/tiny").returncode == 0  # released


def test_clean_all_lists_what_it_deletes_and_needs_confirm(checkout):
    before = _left(checkout)
    proc = make(checkout, "clean-all")
    assert proc.returncode != 0 and "CONFIRM=yes" in proc.stderr
    assert "results/" in proc.stdout and "logs/" in proc.stdout and ".snakemake/" in proc.stdout
    assert _left(checkout) == before
    proc = make(checkout, "clean-all", "CONFIRM=yes")
    assert proc.returncode == 0, proc.stderr
    assert _left(checkout) == {"Makefile", "Snakefile", "src"}
