"""The one atomic writer: every format the pipeline writes gets the umask's mode, leaves no
temporary file behind on an exception, and removes a killed writer's stale one."""

from __future__ import annotations

import stat
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from g2p import io
from g2p.names import QUADRUPED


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

