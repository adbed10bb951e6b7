"""The results page's claims table of a study in two map forms (docs/results.md, Past the
affine ceiling), from a finished results root's ANOVA table:

    python docs/design/claims_by_form.py results/nonlinear [tanh]

Per claim of the paper (g2p.analysis.summary.CLAIMS) and task: in how many cases it holds with the
linear map and with the nonlinear one (the claimed level has the lower mean error and
p <= 0.05; backward and final forward error, 2 curricula x 4 cases, claim (c) backward in air
and heavy). Then the map's form per configuration: in how many cases the nonlinear map has
the significantly lower error, and in how many the linear one has. Every count comes from
tables/anova.parquet, by the rules results/summary.md states (g2p.analysis.summary.case_holds).
Last, per configuration and task, each form's backward error (deg, mean over 14 seeds per
cell): the mean over the 2 curricula x 4 cases and the worst cell (tables/backward.parquet).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import polars as pl

from g2p.analysis.stats import form_comparison_name, form_name
from g2p.analysis.summary import CLAIMS, case_holds

TASKS = ("cyclical", "p2p")
DEG = 180.0 / math.pi


def _count(rows: pl.DataFrame, task: str, flip: bool = False) -> tuple[int, int]:
    records = list(rows.filter(pl.col("task") == task).iter_rows(named=True))
    if flip:
        records = [{**r, "mean_a": r["mean_b"], "mean_b": r["mean_a"]} for r in records]
    return sum(case_holds(r) for r in records), len(records)


def table(root: Path, form: str = "tanh") -> list[str]:
    anova = pl.read_parquet(root / "tables" / "anova.parquet")
    out = [f"| claim | cyclical, linear | cyclical, {form} | p2p, linear | p2p, {form} |",
           "| --- | --- | --- | --- | --- |"]
    for claim in CLAIMS:
        cells = []
        for task in TASKS:
            for name in (form_name(claim.comparison, "linear"), form_name(claim.comparison, form)):
                rows = anova.filter((pl.col("comparison") == name)
                                    & pl.col("metric").is_in(list(claim.metrics)))
                if claim.cases is not None:
                    rows = rows.filter(pl.col("case").is_in(list(claim.cases)))
                k, n = _count(rows, task)
                cells.append(f"{k} of {n}" if n else "n/a")
        out.append(f"| ({claim.number}) {claim.title} | " + " | ".join(cells) + " |")
    out += ["", f"| configuration | cyclical: {form} lower / linear lower | "
            f"p2p: {form} lower / linear lower |", "| --- | --- | --- |"]
    prefix = form_comparison_name(form, "")
    for name in sorted(n for n in set(anova["comparison"]) if n.startswith(prefix)):
        rows = anova.filter((pl.col("comparison") == name)
                            & pl.col("metric").is_in(["backward", "forward_final"]))
        cells = []
        for task in TASKS:
            (k, n), (m, _) = _count(rows, task), _count(rows, task, flip=True)
            cells.append(f"{k} / {m} of {n}")
        out.append(f"| {name.removeprefix(prefix)} | " + " | ".join(cells) + " |")
    out += ["", "| configuration | cyclical: linear mean (worst) | cyclical: "
            f"{form} mean (worst) | p2p: linear mean (worst) | p2p: {form} mean (worst) |",
            "| --- | --- | --- | --- | --- |"]
    bwd = pl.read_parquet(root / "tables" / "backward.parquet").with_columns(
        configuration=pl.format("fb{}-tac{}-{}", pl.col("feedback").cast(pl.Int8),
                                pl.col("tactile").cast(pl.Int8), pl.col("ann")))
    cells = (bwd.filter(pl.col("rmse_rad").is_finite())
             .group_by("configuration", "activation", "task", "curriculum", "case")
             .agg((pl.col("rmse_rad").mean() * DEG).alias("deg"))
             .group_by("configuration", "activation", "task")
             .agg(pl.col("deg").mean().alias("mean"), pl.col("deg").max().alias("worst")))
    for conf in sorted(set(cells["configuration"])):
        row = []
        for task in TASKS:
            for act in ("linear", form):
                r = cells.filter((pl.col("configuration") == conf) & (pl.col("task") == task)
                                 & (pl.col("activation") == act))
                row.append(f"{r['mean'][0]:.2f} ({r['worst'][0]:.2f})" if r.height else "n/a")
        out.append(f"| {conf} | " + " | ".join(row) + " |")
    return out


if __name__ == "__main__":
    print("\n".join(table(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "tanh")))
