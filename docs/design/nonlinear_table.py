"""The results page's tables of a nonlinear preset (docs/results.md, Past the affine ceiling),
read from a results root's per-run files, so a study still running can be tabulated too (each
cell says its seeds):

    python docs/design/nonlinear_table.py results/nonlinear [fb1-tac1-multi]

Per task, curriculum and case, for one configuration in both map forms: the mean backward
error (deg) over every finished seed of the linear map and of the tanh map, each beside its
least-squares reference, the one-way ANOVA's p of the map's form (the results root's
tables/anova.parquet, where it exists), and on the ceiling's seeds the learnable ceiling of
the linear map's rows and of the tanh map's.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import polars as pl

from g2p.analysis.stats import form_comparison_name

DEG = 180.0 / math.pi
CASES = ("air", "floor", "light", "heavy")


def runs(root: Path, name: str) -> pl.DataFrame:
    files = sorted(root.glob(f"runs/*/*/*/seed*/{name}"))
    if not files:
        return pl.DataFrame()
    frames = []
    for f in files:
        df = pl.read_parquet(f)
        frames.append(df.with_columns(configuration=pl.lit(f.parent.parent.name)).select(
            "curriculum", "task", "configuration", "seed", "case",
            *[c for c in df.columns if c.endswith("rmse_rad")]))
    return pl.concat(frames)


def mean_deg(df: pl.DataFrame, col: str) -> pl.Expr:
    x = pl.col(col).filter(pl.col(col).is_finite())
    return (x.mean() * DEG).alias(col)


def table(root: Path, conf: str) -> list[str]:
    bwd, ceil = runs(root, "backward.parquet"), runs(root, "ceiling_backward.parquet")
    keys = ["task", "curriculum", "case"]
    anova_path = root / "tables" / "anova.parquet"
    form = form_comparison_name("tanh", conf)
    anova = (pl.read_parquet(anova_path).filter(
        (pl.col("metric") == "backward") & (pl.col("comparison") == form))
        if anova_path.is_file() else pl.DataFrame())
    out = ["| task, curriculum | case | linear (lsq) | tanh (lsq) | seeds | p (form) | ceiling of "
           "the linear / tanh rows | ceiling seeds |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    forms = {f: bwd.filter(pl.col("configuration") == n).group_by(keys).agg(
        mean_deg(bwd, "rmse_rad"), mean_deg(bwd, "lsq_rmse_rad"), pl.len().alias("n"))
        for f, n in (("linear", conf), ("tanh", f"{conf}-tanh"))}
    cf = {f: (ceil.filter(pl.col("configuration") == n).group_by(keys).agg(
        mean_deg(ceil, "rmse_rad"), pl.len().alias("n")) if ceil.height else pl.DataFrame())
        for f, n in (("linear", conf), ("tanh", f"{conf}-tanh"))}

    def get(df: pl.DataFrame, key: tuple, col: str) -> float:
        if df.is_empty():
            return math.nan
        r = df.filter((pl.col("task") == key[0]) & (pl.col("curriculum") == key[1])
                      & (pl.col("case") == key[2]))
        return float(r[col][0]) if r.height else math.nan

    def f(x: float) -> str:
        return "n/a" if not math.isfinite(x) else f"{x:.2f}"

    cells = sorted({tuple(k) for k in bwd.select(keys).unique().rows()},
                   key=lambda k: (k[0], k[1], CASES.index(k[2]) if k[2] in CASES else 9))
    def p_form(k: tuple) -> str:
        p = get(anova, k, "p")
        return "n/a" if not math.isfinite(p) else f"{p:.2g}"

    for k in cells:
        n = [get(forms[x], k, "n") for x in ("linear", "tanh")]
        nc = [get(cf[x], k, "n") for x in ("linear", "tanh")]
        out.append(
            f"| {k[0]}, {k[1]} | {k[2]} | {f(get(forms['linear'], k, 'rmse_rad'))} "
            f"({f(get(forms['linear'], k, 'lsq_rmse_rad'))}) | "
            f"{f(get(forms['tanh'], k, 'rmse_rad'))} ({f(get(forms['tanh'], k, 'lsq_rmse_rad'))})"
            f" | {'/'.join('0' if not math.isfinite(x) else str(int(x)) for x in n)} | "
            f"{p_form(k)} | {f(get(cf['linear'], k, 'rmse_rad'))} / "
            f"{f(get(cf['tanh'], k, 'rmse_rad'))} | "
            f"{'/'.join('0' if not math.isfinite(x) else str(int(x)) for x in nc)} |")
    return out


if __name__ == "__main__":
    print("\n".join(table(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else
                          "fb1-tac1-multi")))
