"""The one atomic writer: every format the pipeline writes gets the umask's mode, leaves no
temporary file behind on an exception, removes a killed writer's stale one, and says a full
disk in one line."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from g2p import io
from g2p.names import QUADRUPED

SRC = Path(__file__).resolve().parents[1] / "src"


def _writers(path: Path):
    """One writer per file format of the pipeline, each through ``io.atomic_write``."""
    from g2p.analysis.figures import _new_figure, save_figure
    from g2p.learning.checkpoint import save_checkpoint
    from g2p.learning.controller import save_affine
    from g2p.learning.net import InverseMap, NetSpec

    model = InverseMap(NetSpec("multi", True, 24, 6, QUADRUPED), np.ones(28), seed=0)
    fig = _new_figure(2, 2)
    z = np.zeros((12, 28))
    return {
        "parquet": (path / "t.parquet",
                    lambda p: io.write_parquet(pl.DataFrame({"a": [1]}), p, {"x": 1})),
        "npz": (path / "a.npz",
                lambda p: save_affine(p, z, z[:, 0], z, z[:, 0], {"seed": 0})),
        "checkpoint": (path / "model.pt", lambda p: save_checkpoint(model, p, {"seed": 0})),
        "figure": (path / "fig.png", lambda p: save_figure(fig, p.with_suffix(""))),
        "text": (path / "summary.md", lambda p: io.write_text(p, "# summary\n")),
    }


@pytest.mark.parametrize("fmt", ["parquet", "npz", "checkpoint", "figure", "text"])
def test_every_format_gets_the_umask_mode_and_replaces_stale_temp(tmp_path, fmt):
    target, write = _writers(tmp_path)[fmt]
    stale = target.with_name(f".{target.name}.killed.tmp")
    stale.write_bytes(b"half a file")
    write(target)
    mode = stat.S_IMODE(target.stat().st_mode)
    assert mode == 0o666 & ~io._UMASK, oct(mode)  # a new file's mode, not mkstemp's 0600
    assert mode & 0o044 or io._UMASK & 0o044, "shared results must be readable to the group"
    assert not stale.exists(), "a stale temporary file survived the rewrite"
    assert not list(tmp_path.glob(".*.tmp")), sorted(tmp_path.iterdir())


def test_exception_leaves_neither_temp_nor_target(tmp_path):
    target = tmp_path / "out.parquet"

    def broken(tmp: str) -> None:
        Path(tmp).write_bytes(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        io.atomic_write(target, broken)
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []



def _full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


#: What each format's writer calls to write its bytes, to be made to find the disk full.
_LOW_WRITERS = {
    "parquet": lambda: (io.pq, "write_table"),
    "npz": lambda: (np, "savez"),
    "checkpoint": lambda: (__import__("torch"), "save"),
    "figure": lambda: (__import__("matplotlib.figure").figure.Figure, "savefig"),
    "text": lambda: (Path, "write_text"),
}


@pytest.mark.parametrize("fmt", list(_LOW_WRITERS))
def test_a_full_disk_is_one_line_naming_file_and_root_and_leaves_the_old_file(
        tmp_path, monkeypatch, fmt):
    root = tmp_path / "results" / "tiny"
    root.mkdir(parents=True)
    (root / io.RUN_LOCK_FILE).touch()
    target, write = _writers(root / "runs")[fmt]
    target.parent.mkdir(parents=True)
    target.write_bytes(b"the finished file of an earlier run")
    monkeypatch.setattr(*_LOW_WRITERS[fmt](), _full)
    with pytest.raises(io.DiskFullError) as e:
        write(target)
    msg = str(e.value)
    assert "\n" not in msg and f"results root {root}" in msg and str(target) in msg, msg
    assert e.value.errno == errno.ENOSPC
    assert target.read_bytes() == b"the finished file of an earlier run"
    assert not list(target.parent.glob(".*.tmp"))


def test_a_quota_and_a_wrapped_full_disk_are_disk_full_too(tmp_path, monkeypatch):
    def quota(tmp: str) -> None:
        Path(tmp).write_bytes(b"partial")
        raise OSError(errno.EDQUOT, os.strerror(errno.EDQUOT))

    with pytest.raises(io.DiskFullError, match="quota") as e:
        io.atomic_write(tmp_path / "a.bin", quota)
    assert e.value.errno == errno.EDQUOT and str(tmp_path) in str(e.value)

    def torch_like(tmp: str) -> None:  # torch's writer: no OSError, only its own message
        raise RuntimeError("PytorchStreamWriter failed writing file data/0: file write failed")

    with pytest.raises(RuntimeError, match="file write failed"):  # room left: not a full disk
        io.atomic_write(tmp_path / "m.pt", torch_like)
    monkeypatch.setattr(io.os, "statvfs", lambda d: os.statvfs_result((4096,) * 3 + (0,) * 7))
    with pytest.raises(io.DiskFullError):
        io.atomic_write(tmp_path / "m.pt", torch_like)
    assert list(tmp_path.iterdir()) == []


def test_other_write_errors_pass_unchanged(tmp_path):
    def denied(tmp: str) -> None:
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))

    with pytest.raises(PermissionError) as e:
        io.atomic_write(tmp_path / "a.bin", denied)
    assert not isinstance(e.value, io.DiskFullError)


def test_the_marker_of_a_results_root_is_the_run_locks_file():
    from g2p.pipeline import runlock

    assert io.RUN_LOCK_FILE == runlock.LOCK


def test_a_job_on_a_full_disk_ends_with_one_line_not_a_traceback(tmp_path):
    """A job script's process: its last words on stderr (Snakemake's console) and in its log
    are one line naming the file; no traceback."""
    log, out = tmp_path / "job.log", tmp_path / "out.parquet"
    code = ("import errno, os, polars as pl\n"
            "from g2p import io\nfrom g2p.pipeline.jobs import job_log\n"
            "def full(*a, **k):\n    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
            "io.pq.write_table = full\n"
            f"with job_log({str(log)!r}):\n"
            f"    io.write_parquet(pl.DataFrame({{'a': [1]}}), {str(out)!r}, {{}})\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(SRC)})
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no space left") and str(out) in (
        lines[0]), proc.stderr
    text = log.read_text()
    assert "Traceback" not in text and "job failed: no space left" in text, text
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))
