"""The replication table: our median per cell with its bootstrap interval, beside the
authors' medians for their best and worst configurations (E2H), diverged runs kept."""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest

from g2p.analysis.replication import (
    bootstrap_median,
    replication_markdown,
    replication_table,
    verdict,
)
from g2p.analysis.tables import BACKWARD_SCHEMA

AUTHORS = {"best": {"cyclical": {"air": 3.0}}, "worst": {"cyclical": {"air": 5.0}}}


def _backward(degs: dict[tuple[str, bool, bool, str], list[float]]) -> pl.DataFrame:
    rows = []
    for (cur, fb, tac, ann), values in degs.items():
        for seed, d in enumerate(values):
            rows.append({"curriculum": cur, "task": "cyclical", "feedback": fb, "tactile": tac,
                         "ann": ann, "seed": seed, "case": "air",
                         "rmse_rad": d * math.pi / 180, "rmse_rel": 0.1,
                         "lsq_rmse_rad": 0.0, "lsq_rmse_rel": 0.0})
    return pl.DataFrame(rows, schema=BACKWARD_SCHEMA)


@pytest.mark.parametrize(("ours", "want"), [(3.4, "within"), (2.5, "better"), (3.5, "worse")])
def test_verdict(ours, want):
    assert verdict(ours, 3.0, 0.15) == want


def test_bootstrap_interval_holds_the_median_and_is_seeded():
    x = np.random.default_rng(0).normal(3, 0.3, size=14)
    a = bootstrap_median(x, 2000, np.random.default_rng(1))
    b = bootstrap_median(x, 2000, np.random.default_rng(1))
    assert a == b and a[1] <= a[0] <= a[2] and a[0] == np.median(x)


def test_table_joins_the_authors_cells_and_keeps_diverged_runs():
    df = _backward({("E2H", True, True, "multi"): [3.1, 3.2, 3.3, 3.4],
                    ("E2H", False, False, "single"): [5.0, 7.0, float("nan"), float("nan")],
                    ("H2E", True, True, "multi"): [2.0, 2.0, 2.0, 2.0],
                    ("E2H", True, False, "multi"): [4.0, 4.0, 4.0, 4.0]})
    t = replication_table(df, AUTHORS, 0.15, 500, 0)
    rows = {(r["curriculum"], r["configuration"]): r for r in t.iter_rows(named=True)}
    best = rows[("E2H", "fb1-tac1-multi")]
    assert best["authors_deg"] == 3.0 and best["verdict"] == "within"
    assert best["median_deg"] == pytest.approx(3.25)
    worst = rows[("E2H", "fb0-tac0-single")]
    assert worst["n"] == 4 and worst["n_diverged"] == 2 and math.isinf(worst["median_deg"])
    assert worst["verdict"] == "worse"  # the diverged runs count, they are not dropped
    assert rows[("H2E", "fb1-tac1-multi")]["authors_deg"] is None  # theirs are E2H only
    assert rows[("E2H", "fb1-tac0-multi")]["verdict"] is None
    md = replication_markdown(t, 0.15, {"date": "today"})
    assert "**1 of 2**" in md and "2 diverged" in md
