"""Which limit binds a cell: the map's form or the data (the two references side by side).

Per cell (task, curriculum, configuration, case), on the seeds the learnable ceiling ran
(``g2p.learning.ceiling``): G2P's mean backward error, the least-squares affine map's and the
ceiling's. When the ceiling tracks clearly better than the least-squares map, the affine
form limits the paper's net; when it does not, the rows (what babbling and the attempts
explored) do.
"""

from __future__ import annotations

import math

import polars as pl

from g2p.analysis.stats import CASE_ORDER
from g2p.analysis.tables import configuration_name

#: A reference "clearly" better than another: at most this fraction of its error (10 %, the
#: study's other margins), in the mean over the ceiling's seeds.
CLEARLY_BELOW = 0.9


#: ``limits_table``'s columns: per cell, the three maps' mean backward errors over the
#: ceiling's seeds (degrees) and which limit binds.
LIMITS_SCHEMA: dict[str, pl.DataType] = {
    "task": pl.String(), "curriculum": pl.String(), "configuration": pl.String(),
    "case": pl.String(), "n": pl.Int64(), "g2p_deg": pl.Float64(), "lsq_deg": pl.Float64(),
    "ceiling_deg": pl.Float64(), "binds": pl.String(),
}


def binds(lsq_deg: float, ceiling_deg: float) -> str:
    """Which limit binds a cell: ``form`` when the ceiling is clearly below the least-squares
    map (a map of freer form learns more from the same rows), else ``data``."""
    if not (math.isfinite(lsq_deg) and math.isfinite(ceiling_deg)):
        return "undetermined"
    return "form" if ceiling_deg <= CLEARLY_BELOW * lsq_deg else "data"


def limits_table(backward: pl.DataFrame, ceiling: pl.DataFrame) -> pl.DataFrame:
    """Per cell (task, curriculum, configuration, case), on the seeds the ceiling ran: the
    mean backward error of G2P's map, of the least-squares reference and of the ceiling, and
    which limit binds (``binds``). ``backward``: the backward table; ``ceiling``: the ceiling's
    table (``rmse_rad`` per run and case). A diverged reference (NaN) counts as missing."""
    keys = ["curriculum", "task", "configuration", "seed", "case"]
    ceiling = ceiling.with_columns(configuration=configuration_name(ceiling))
    backward = backward.with_columns(configuration=configuration_name(backward))
    joined = ceiling.select(*keys, pl.col("rmse_rad").alias("ceiling")).join(
        backward.select(*keys, pl.col("rmse_rad").alias("g2p"),
                        pl.col("lsq_rmse_rad").alias("lsq")), on=keys, how="inner")

    cells = ["task", "curriculum", "configuration", "case"]
    out = joined.group_by(cells).agg(pl.len().cast(pl.Int64).alias("n"),
                                     *(_mean_deg(c).alias(f"{c}_deg")
                                       for c in ("g2p", "lsq", "ceiling")))
    out = out.with_columns(pl.struct("lsq_deg", "ceiling_deg").map_elements(
        lambda r: binds(r["lsq_deg"], r["ceiling_deg"]), return_dtype=pl.String).alias("binds"))
    return (out.select(list(LIMITS_SCHEMA)).cast(LIMITS_SCHEMA)
            .with_columns(pl.col("case").map_elements(order_of, return_dtype=pl.Int64)
                          .alias("_k"))
            .sort("task", "curriculum", "configuration", "_k", "case").drop("_k"))


def _fmt(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.2f}"


def _mean_deg(col: str) -> pl.Expr:
    """The mean of a column's finite values, in degrees (NaN: none finite)."""
    x = pl.col(col).filter(pl.col(col).is_finite())
    return (x.mean() * 180.0 / math.pi).fill_null(math.nan)


def limits_markdown(backward: pl.DataFrame, limits: pl.DataFrame, best: list[str],
                    meta: dict) -> str:
    """``limits.md``: per task, curriculum and case, each best configuration's mean backward
    error over every seed beside its references', then which limit binds cell by cell
    (``limits_table``), counted over every configuration."""
    bwd = backward.with_columns(configuration=configuration_name(backward))
    lines = ["# Which limit binds: the map's form or the data", "",
             "Two references per cell, on the same rows as G2P's final map: the least-squares "
             "affine map (lsq: the best the paper's linear net can reach) and the learnable "
             "ceiling (a nonlinear net of free form trained to convergence, on the seeds "
             f"{meta.get('ceiling_seeds', 'of ceiling.seeds')}). A cell is bound by the map's "
             f"**form** when the ceiling's mean error is at most {CLEARLY_BELOW:.0%} of the "
             "least-squares map's, else by the **data**.", ""]
    lines += [f"- {k}: `{v}`" for k, v in meta.items() if k != "ceiling_seeds"] + [""]
    for conf in best:
        sel = bwd.filter(pl.col("configuration") == conf)
        if sel.is_empty():
            continue
        lines += [f"## {conf}: backward RMSE (deg), mean over seeds", "",
                  "| task | curriculum | case | G2P (all seeds) | lsq (all seeds) | n | "
                  "G2P / lsq / ceiling (ceiling seeds) | binds |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        cells = sel.group_by("task", "curriculum", "case").agg(
            _mean_deg("rmse_rad").alias("g2p"), _mean_deg("lsq_rmse_rad").alias("lsq"),
            pl.len().alias("n"))
        lim = {(r["task"], r["curriculum"], r["case"]): r
               for r in limits.filter(pl.col("configuration") == conf).iter_rows(named=True)}
        rows = sorted(cells.iter_rows(named=True), key=lambda r: (
            r["task"], r["curriculum"], order_of(r["case"])))
        for r in rows:
            lr = lim.get((r["task"], r["curriculum"], r["case"]))
            refs = ("n/a" if lr is None else
                    f"{_fmt(lr['g2p_deg'])} / {_fmt(lr['lsq_deg'])} / {_fmt(lr['ceiling_deg'])}")
            lines.append(f"| {r['task']} | {r['curriculum']} | {r['case']} | {_fmt(r['g2p'])} "
                         f"| {_fmt(r['lsq'])} | {r['n']} | {refs} | "
                         f"{'n/a' if lr is None else lr['binds']} |")
        finite = [r["g2p"] for r in rows if math.isfinite(r["g2p"])]
        lines += ["", f"Worst cell of {conf}: {_fmt(max(finite, default=math.nan))} deg.", ""]
    form = pl.col("configuration").str.extract(r"-(tanh|logistic)$").fill_null("linear")
    counts = limits.group_by(form.alias("form"), "binds").agg(pl.len().alias("n")).sort(
        "form", "binds")
    lines += ["## Every configuration's cells, by the map's form", "",
              "| map | binds | cells |", "| --- | --- | --- |"]
    lines += [f"| {r['form']} | {r['binds']} | {r['n']} |" for r in counts.iter_rows(named=True)]
    lines += ["", "Per cell: `tables/limits.parquet`; per run and case: "
              "`tables/ceiling.parquet`.", ""]
    return "\n".join(lines)


def order_of(case: str) -> int:
    return CASE_ORDER.index(case) if case in CASE_ORDER else len(CASE_ORDER)
