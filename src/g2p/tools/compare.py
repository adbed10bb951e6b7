"""Compare two results roots by their data, not their metadata (provenance, commit, encoding).

``g2p compare REF NEW`` checks that a change to the code left a preset's results
bitwise the same: every Parquet file of REF is in NEW with the same values in each column both
have (floats compared by their bits, so NaN equals NaN and -0.0 differs from 0.0), and every
``.npz`` array (the exported maps) is equal byte for byte. Per-step attempt records are
compared on the attempts NEW kept (``learn.keep_every_attempt`` keeps fewer than before):
rows are matched by ``stage, case, refinement``. Columns only one side has (NEW's ``qpos_*``,
REF's ``dq_*`` and ``ddq_*`` in attempt records) are listed, not compared. Exits 1 on any
difference.

``g2p compare REF NEW --spread`` is for a change that moves the numbers on purpose
(an arithmetic change): it weighs how far each group's mean over seeds moved in the forward
and backward tables against the spread over seeds, and lists the ANOVA rows whose
significance changed. It reports; it does not judge (exit 0). A root (or, with
``--spread``, a table) that is not there is one line naming it (exit 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io

#: Columns that identify one attempt inside a per-step record.
ATTEMPT_KEYS = ("stage", "case", "refinement")


def _as_bits(s: pl.Series) -> np.ndarray | list:
    """A column as comparable values: float bit patterns, nulls kept as None."""
    if s.dtype in (pl.Float32, pl.Float64):
        arr = s.to_numpy(allow_copy=True)
        if s.null_count():
            mask = s.is_null().to_numpy()
            arr = np.where(mask, 0, arr).astype(arr.dtype)
            view = arr.view(np.uint32 if s.dtype == pl.Float32 else np.uint64).astype(object)
            view[mask] = None
            return list(view)
        return arr.view(np.uint32 if s.dtype == pl.Float32 else np.uint64)
    return s.to_list()


def compare_frames(ref: pl.DataFrame, new: pl.DataFrame) -> list[str]:
    """Differences between two tables' data on their shared columns (empty: equal).

    A per-step attempt record with fewer rows in NEW is compared on the attempts NEW kept.
    """
    keys = list(ATTEMPT_KEYS)
    if len(ref) != len(new) and all(k in ref.columns and k in new.columns for k in keys):
        kept = new.select(keys).unique(maintain_order=True)
        ref = ref.join(kept, on=keys, how="semi", maintain_order="left")
    if len(ref) != len(new):
        return [f"rows: {len(ref)} vs {len(new)}"]
    out = []
    for c in (c for c in ref.columns if c in new.columns):
        if ref[c].dtype != new[c].dtype:
            out.append(f"column {c}: dtype {ref[c].dtype} vs {new[c].dtype}")
            continue
        a, b = _as_bits(ref[c]), _as_bits(new[c])
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
            equal = np.array_equal(a, b)
        else:
            equal = list(a) == list(b)
        if not equal:
            out.append(f"column {c}: values differ")
    return out


def compare_roots(ref: Path, new: Path) -> tuple[list[str], list[str]]:
    """(differences, notes) over every ``.parquet`` and ``.npz`` file of ``ref``."""
    diffs, notes = [], []
    files = sorted(p for p in ref.rglob("*") if p.suffix in (".parquet", ".npz"))
    for p in files:
        rel = p.relative_to(ref)
        q = new / rel
        if not q.is_file():
            diffs.append(f"{rel}: missing in NEW")
            continue
        if p.suffix == ".npz":
            a, b = io.load_npz(p), io.load_npz(q)
            for k in sorted(set(a) | set(b)):
                if k == "meta":
                    continue
                if k not in a or k not in b or a[k].tobytes() != b[k].tobytes() or (
                        a[k].dtype != b[k].dtype or a[k].shape != b[k].shape):
                    diffs.append(f"{rel}: array {k} differs")
            continue
        r, n = io.read_parquet(p), io.read_parquet(q)
        diffs += [f"{rel}: {d}" for d in compare_frames(r, n)]
        only_ref = [c for c in r.columns if c not in n.columns]
        only_new = [c for c in n.columns if c not in r.columns]
        if only_ref or only_new or len(r) != len(n):
            notes.append(f"{rel}: rows {len(r)} -> {len(n)}; only REF {_short(only_ref)}; "
                         f"only NEW {_short(only_new)}")
    extra = sorted(str(p.relative_to(new)) for p in new.rglob("*")
                   if p.suffix in (".parquet", ".npz") and not (ref / p.relative_to(new)).exists())
    notes += [f"{e}: only in NEW" for e in extra]
    return diffs, notes


#: The error columns of the forward and backward tables; every other column but ``seed``
#: names the group (configuration, case, stage, refinement) a mean over seeds is taken in.
METRICS = ("rmse_rad", "rmse_rel", "lsq_rmse_rad", "lsq_rmse_rel")
ANOVA_KEYS = ("metric", "task", "curriculum", "case", "comparison", "level_a", "level_b")


def _metrics_and_groups(ref: pl.DataFrame, new: pl.DataFrame) -> tuple[list[str], list[str]]:
    """The error columns both tables have, and the columns that name a group (all but the
    errors and the seed)."""
    return ([m for m in METRICS if m in ref.columns and m in new.columns],
            [c for c in ref.columns if c not in (*METRICS, "seed")])


def spread_shifts(ref: pl.DataFrame, new: pl.DataFrame) -> pl.DataFrame:
    """Per group and error column: the means over seeds before and after, the spread over
    seeds (pooled sd), the shift in units of that spread (``d``) and of its standard error
    (``z``: about N(0, 1) if the change only redraws each seed's rounding noise)."""
    metrics, keys = _metrics_and_groups(ref, new)
    agg = [e for m in metrics for e in (
        pl.col(m).filter(pl.col(m).is_finite()).mean().alias(f"{m}:mean"),
        pl.col(m).filter(pl.col(m).is_finite()).std().alias(f"{m}:sd"),
        pl.col(m).is_finite().sum().alias(f"{m}:n"))]
    a = ref.group_by(keys).agg(agg)
    b = new.group_by(keys).agg(agg)
    both = a.join(b, on=keys, suffix=":new")
    rows = []
    for m in metrics:
        ma, mb = pl.col(f"{m}:mean"), pl.col(f"{m}:mean:new")
        sa, sb = pl.col(f"{m}:sd"), pl.col(f"{m}:sd:new")
        na, nb = pl.col(f"{m}:n"), pl.col(f"{m}:n:new")
        sd = ((sa**2 + sb**2) / 2).sqrt()
        rows.append(both.select(
            *keys, pl.lit(m).alias("metric"), ma.alias("mean_ref"), mb.alias("mean_new"),
            sd.alias("sd"), ((mb - ma) / sd).alias("d"),
            ((mb - ma) / (sa**2 / na + sb**2 / nb).sqrt()).alias("z")))
    return pl.concat(rows)


def paired_shifts(ref: pl.DataFrame, new: pl.DataFrame) -> pl.DataFrame:
    """Per group and error column, the runs matched by seed: the mean and sd of the per-seed
    differences (new - ref), the paired t statistic and its two-sided p (Student's t, n - 1
    degrees of freedom). Seeds share their babbling and targets before and after a change, so
    the paired test sees a shift the seeds' own spread would hide; if a change only redraws
    each run's noise, about 5 % of groups have p < 0.05."""
    from scipy import stats  # statsmodels' dependency; only this report needs it

    metrics, keys = _metrics_and_groups(ref, new)
    both = ref.join(new, on=[*keys, "seed"], suffix=":new")
    rows = []
    for m in metrics:
        diff = (pl.col(f"{m}:new") - pl.col(m))
        ok = pl.col(m).is_finite() & pl.col(f"{m}:new").is_finite()
        g = both.filter(ok).group_by(keys).agg(
            diff.mean().alias("mean_diff"), diff.std().alias("sd_diff"), pl.len().alias("n"))
        t = (g["mean_diff"] / (g["sd_diff"] / g["n"].cast(pl.Float64).sqrt())).to_numpy()
        with np.errstate(invalid="ignore"):
            p = 2 * stats.t.sf(np.abs(t), (g["n"] - 1).to_numpy())
        rows.append(g.with_columns(pl.lit(m).alias("metric"), pl.Series("t", t),
                                   pl.Series("p", p)))
    return pl.concat(rows)


def spread_report(ref: Path, new: Path) -> list[str]:
    """Lines: per table and error column, how the groups' means moved against the seeds'
    spread; then the ANOVA rows whose stars changed."""
    out = []
    for table in ("forward", "backward"):
        if not (ref / "tables" / f"{table}.parquet").is_file():  # a preset without it
            out.append(f"{table}: no table in either root")
            continue
        r = io.read_parquet(ref / "tables" / f"{table}.parquet")
        n = io.read_parquet(new / "tables" / f"{table}.parquet")
        shifts = spread_shifts(r, n).filter(pl.col("d").is_finite())
        paired = paired_shifts(r, n)
        _, keys = _metrics_and_groups(r, n)
        for (m,), g in shifts.group_by(["metric"], maintain_order=True):
            ad, az = g["d"].abs(), g["z"].abs()
            top = g.sort(pl.col("d").abs(), descending=True).row(0, named=True)
            pm = paired.filter(pl.col("metric") == m)
            pg = pm.filter(pl.col("p").is_not_nan())  # a group that did not move has no p
            out.append(
                f"{table} {m}: {len(g)} groups; |mean shift| / sd over seeds: median "
                f"{ad.median():.2f}, max {ad.max():.2f}; |z| > 2 in {(az > 2).sum()} "
                f"({(az > 2).mean():.1%}; about 4.6 % if only noise), |z| > 3 in "
                f"{(az > 3).sum()}; mean of all groups' means {g['mean_ref'].mean():.5g} -> "
                f"{g['mean_new'].mean():.5g}; unchanged groups "
                f"{(g['mean_ref'] == g['mean_new']).sum()}")
            out.append(_paired_line(pm, pg))
            if top["d"] == 0:  # identical trees (or this metric untouched): nothing moved
                out.append("  largest shift: none, every group's mean is unchanged")
                continue
            out.append("  largest shift: " + " ".join(f"{k}={top[k]}" for k in keys)
                       + f": {top['mean_ref']:.5g} -> {top['mean_new']:.5g} (d {top['d']:.2f},"
                         f" z {top['z']:.2f})")
    if not (ref / "tables" / "anova.parquet").is_file():
        out.append("anova: no table in either root")
        return out
    a = io.read_parquet(ref / "tables" / "anova.parquet")
    b = io.read_parquet(new / "tables" / "anova.parquet")
    j = a.join(b, on=list(ANOVA_KEYS), suffix="_new")
    moved = j.filter(pl.col("stars") != pl.col("stars_new"))
    out.append(f"anova: {len(j)} rows matched, stars changed in {len(moved)}")
    for row in moved.iter_rows(named=True):
        out.append("  " + " ".join(str(row[k]) for k in ANOVA_KEYS)
                   + f": p {row['p']:.3g} {row['stars']!r} -> {row['p_new']:.3g} "
                     f"{row['stars_new']!r}")
    return out


def _paired_line(pm: pl.DataFrame, pg: pl.DataFrame) -> str:
    """The paired-by-seed line of one metric; groups whose seeds all moved by the same amount
    (e.g. not at all: identical trees) have no p and are counted apart, not formatted as None."""
    if pg.is_empty():
        return (f"  paired by seed: no group has a p (every seed of all {len(pm)} groups moved "
                f"by the same amount); mean per-seed difference {_num(pm['mean_diff'].mean())}")
    return (f"  paired by seed: p < 0.05 in {(pg['p'] < 0.05).sum()} of {len(pg)} groups "
            f"({(pg['p'] < 0.05).mean():.1%}; about 5 % if only noise), p < 0.001 in "
            f"{(pg['p'] < 0.001).sum()}; mean per-seed difference "
            f"{_num(pm['mean_diff'].mean())}")


def _num(x: float | None) -> str:
    """A statistic that may be missing (no rows), for a report line."""
    return "n/a" if x is None else f"{x:.3g}"


def _missing_inputs(ref: Path, new: Path, spread: bool) -> str | None:
    """The one line naming a root (or, for ``--spread``, a table) that is not there, else None:
    said before any file is read, rather than a traceback or an "equal" over nothing."""
    for label, root in (("REF", ref), ("NEW", new)):
        if not root.is_dir():
            return f"g2p compare: {label} results root {root} does not exist"
    if spread:
        tables = [f"tables/{t}.parquet" for t in ("forward", "backward", "anova")]
        for rel in tables:  # a table one side has and the other lacks cannot be weighed
            have = [(root / rel).is_file() for root in (ref, new)]
            if have[0] != have[1]:
                return f"g2p compare: {(new if have[0] else ref) / rel} does not exist"
        if not (ref / tables[0]).is_file():
            return (f"g2p compare: {ref / tables[0]} does not exist (--spread compares a "
                    "preset's tables)")
    return None


def _short(cols: list[str]) -> str:
    return "[]" if not cols else f"[{cols[0]} .. {cols[-1]}] ({len(cols)})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="g2p compare", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ref", type=Path, help="results root before the change")
    ap.add_argument("new", type=Path, help="results root after the change")
    ap.add_argument("-v", "--verbose", action="store_true", help="list column/row notes")
    ap.add_argument("--spread", action="store_true",
                    help="weigh the tables' shifts against the spread over seeds (exit 0)")
    args = ap.parse_args(argv)
    missing = _missing_inputs(args.ref, args.new, args.spread)
    if missing:
        print(missing, file=sys.stderr)
        return 2
    if args.spread:
        print("\n".join(spread_report(args.ref, args.new)))
        return 0
    diffs, notes = compare_roots(args.ref, args.new)
    n = sum(1 for p in args.ref.rglob("*") if p.suffix in (".parquet", ".npz"))
    if args.verbose:
        print("\n".join(notes))
    print("\n".join(diffs) if diffs else f"equal data: {n} files of {args.ref} in {args.new}")
    return 1 if diffs else 0


if __name__ == "__main__":  # through the command line's edge: a bad config is one line
    from g2p.cli import main as g2p_main

    sys.exit(g2p_main(["compare", *sys.argv[1:]]))
