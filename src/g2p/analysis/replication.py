"""The replication against the authors' own numbers: our median per cell beside theirs.

The authors report the median backward error over 64 runs of the E2H curriculum for their
best and worst configurations (the paper's Figure 3; their repository marjanin/quadruped,
results ``cur4_xmlVer11_TD_V4``). For every configuration, task, curriculum and case this
module gives our median over the seeds with a 95 % percentile-bootstrap interval, and where
the authors have a median, a verdict: within ``tolerance`` of theirs (relative), better or
worse. A run whose backward test diverged counts in its cell as an infinite error, so it can
only raise the median; it is never dropped.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import polars as pl

from g2p.analysis.stats import config_cols
from g2p.config import Configuration, rng

RAD_TO_DEG = 180.0 / math.pi
CELL = ("curriculum", "task", "feedback", "tactile", "ann", "case")

#: The authors' two configurations by their names in the paper.
NAMED = {"best": Configuration(True, True, "multi"), "worst": Configuration(False, False,
                                                                            "single")}

REPLICATION_SCHEMA = {
    "curriculum": pl.Utf8, "task": pl.Utf8, "configuration": pl.Utf8, "case": pl.Utf8,
    "n": pl.Int64, "n_diverged": pl.Int64, "median_deg": pl.Float64, "ci_low_deg": pl.Float64,
    "ci_high_deg": pl.Float64, "authors_deg": pl.Float64, "ratio": pl.Float64,
    "verdict": pl.Utf8,
}


def bootstrap_median(x: np.ndarray, resamples: int, gen: np.random.Generator
                     ) -> tuple[float, float, float]:
    """(median, 2.5 % and 97.5 % percentiles of the medians of ``resamples`` resamples).

    The percentiles are order statistics of the resampled medians (no interpolation), so a
    cell with diverged (infinite) runs still has an interval."""
    x = np.asarray(x, dtype=float)
    idx = gen.integers(0, len(x), size=(resamples, len(x)))
    meds = np.median(x[idx], axis=1)
    lo, hi = np.quantile(meds, [0.025, 0.975], method="inverted_cdf")
    return float(np.median(x)), float(lo), float(hi)


def verdict(ours: float, theirs: float, tolerance: float) -> str:
    """"within" when ours is within ``tolerance`` (relative) of theirs, else better/worse."""
    ratio = ours / theirs
    if abs(ratio - 1) <= tolerance:
        return "within"
    return "better" if ratio < 1 else "worse"


def replication_table(backward: pl.DataFrame, authors: Mapping[str, Mapping] | None,
                      tolerance: float, resamples: int, seed: int) -> pl.DataFrame:
    """One row per cell of the backward table (G2P's errors), with the authors' median where
    they report one (``authors``: best/worst -> task -> case -> degrees; E2H)."""
    deg = backward.with_columns(
        pl.when(pl.col("rmse_rad").is_nan()).then(math.inf).otherwise(pl.col("rmse_rad"))
        .mul(RAD_TO_DEG).alias("deg"))
    rows = []
    cells = config_cols(backward, CELL)  # a study of both map forms: each form its own cell
    for key, grp in deg.group_by(cells, maintain_order=True):
        cell = dict(zip(cells, key, strict=True))
        conf = Configuration(bool(cell["feedback"]), bool(cell["tactile"]), str(cell["ann"]),
                             str(cell.get("activation", "linear")),
                             str(cell.get("data", "keep_all")))
        x = grp.sort("seed")["deg"].to_numpy()
        gen = rng(seed, "bootstrap", cell["curriculum"], cell["task"], conf.name, cell["case"])
        med, lo, hi = bootstrap_median(x, resamples, gen)
        theirs = None
        if authors and cell["curriculum"] == "E2H":
            for name, c in NAMED.items():
                if c == conf:
                    theirs = (authors.get(name) or {}).get(cell["task"], {}).get(cell["case"])
        rows.append({"curriculum": cell["curriculum"], "task": cell["task"],
                     "configuration": conf.name, "case": cell["case"], "n": len(x),
                     "n_diverged": int(np.isinf(x).sum()), "median_deg": med,
                     "ci_low_deg": lo, "ci_high_deg": hi, "authors_deg": theirs,
                     "ratio": None if theirs is None else med / theirs,
                     "verdict": None if theirs is None else verdict(med, theirs, tolerance)})
    return pl.DataFrame(rows, schema=REPLICATION_SCHEMA)


def replication_markdown(table: pl.DataFrame, tolerance: float, meta: Mapping[str, object]
                         ) -> str:
    """The authors' cells first (ours beside theirs, the verdict), then every cell."""
    out = ["# Replication against the authors' medians", ""]
    out += [f"- {k}: `{v}`" for k, v in meta.items()]
    named = table.filter(pl.col("authors_deg").is_not_null())
    cases = list(dict.fromkeys(table["case"].to_list()))
    if len(named):
        k = int((named["verdict"] == "within").sum())
        out += ["", f"Cells within {tolerance:.0%} of the authors' median: **{k} of "
                f"{len(named)}** (better: {int((named['verdict'] == 'better').sum())}, worse: "
                f"{int((named['verdict'] == 'worse').sum())}). Ours: median over seeds "
                "[95 % bootstrap interval]; theirs: median of 64 runs.", "",
                "| task, configuration | " + " | ".join(cases) + " |",
                "| --- " * (1 + len(cases)) + "|"]
        for (task, conf), g in named.group_by("task", "configuration", maintain_order=True):
            cells = {r["case"]: r for r in g.iter_rows(named=True)}
            out.append(f"| {task}, {conf} | " + " | ".join(
                _cell(cells[c]) if c in cells else "" for c in cases) + " |")
    out += ["", "Every cell: median [95 % bootstrap interval], degrees (diverged runs count as "
            "infinite).", "", "| curriculum, task, configuration | " + " | ".join(cases) + " |",
            "| --- " * (1 + len(cases)) + "|"]
    for (cur, task, conf), g in table.group_by("curriculum", "task", "configuration",
                                               maintain_order=True):
        cells = {r["case"]: r for r in g.iter_rows(named=True)}
        out.append(f"| {cur}, {task}, {conf} | " + " | ".join(
            _interval(cells[c]) if c in cells else "" for c in cases) + " |")
    return "\n".join(out) + "\n"


def _interval(r: Mapping) -> str:
    div = f", {r['n_diverged']} diverged" if r["n_diverged"] else ""
    return f"{r['median_deg']:.2f} [{r['ci_low_deg']:.2f}, {r['ci_high_deg']:.2f}]{div}"


def _cell(r: Mapping) -> str:
    return f"{_interval(r)} vs {r['authors_deg']:.2f}: {r['verdict']}"
