"""``g2p compare`` from the command line: identical trees and a root that is not there."""

from __future__ import annotations

import numpy as np
import polars as pl

from g2p import io
from g2p.tools import compare


def _tables(root, rng) -> None:
    """A preset's three tables, small: two groups of five seeds."""
    forward = pl.DataFrame({"task": ["a"] * 5 + ["b"] * 5, "case": "floor",
                            "seed": list(range(5)) * 2, "rmse_rad": rng.normal(1.0, 0.1, 10)})
    backward = forward.with_columns(pl.col("rmse_rad") * 2, lsq_rmse_rad=pl.col("rmse_rad"))
    anova = pl.DataFrame({k: ["x"] for k in compare.ANOVA_KEYS}).with_columns(
        p=pl.lit(0.01), stars=pl.lit("*"))
    for name, df in (("forward", forward), ("backward", backward), ("anova", anova)):
        io.write_parquet(df, root / "tables" / f"{name}.parquet", {})


def test_spread_of_identical_trees_reports_nothing_moved(tmp_path, capsys):
    ref, new = tmp_path / "ref", tmp_path / "new"
    _tables(ref, np.random.default_rng(0))
    _tables(new, np.random.default_rng(0))
    assert compare.main([str(ref), str(new), "--spread"]) == 0
    out = capsys.readouterr().out
    assert "None" not in out and "unchanged groups 2" in out
    assert "largest shift: none" in out and "stars changed in 0" in out
    assert compare.main([str(ref), str(new)]) == 0
    assert "equal data: 3 files" in capsys.readouterr().out


def test_a_missing_root_is_one_line_naming_it(tmp_path, capsys):
    ref = tmp_path / "ref"
    _tables(ref, np.random.default_rng(0))
    gone = tmp_path / "gone"
    for args in ([str(ref), str(gone)], [str(gone), str(ref)], [str(ref), str(gone), "--spread"]):
        assert compare.main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(gone) in err[0] and "does not exist" in err[0]


def test_spread_names_a_table_one_side_lacks(tmp_path, capsys):
    ref, new = tmp_path / "ref", tmp_path / "new"
    _tables(ref, np.random.default_rng(0))
    _tables(new, np.random.default_rng(0))
    (new / "tables" / "backward.parquet").unlink()
    assert compare.main([str(ref), str(new), "--spread"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"g2p compare: {new / 'tables' / 'backward.parquet'} does not exist"]
