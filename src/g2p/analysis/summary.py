"""results/summary.md: headline numbers and the paper's claims, all computed from the tables.

Nothing here is typed in: every number and every verdict comes from the forward and backward
tables and the ANOVA table, so a rerun with different data gives a different summary.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import polars as pl

from g2p.analysis.stats import (
    COMPARISONS,
    CONFIG_COLS,
    RAD_TO_DEG,
    Comparison,
    case_sort_key,
    comparison_by_name,
    config_cols,
    configuration_words,
    form_name,
    is_form_comparison,
    level_frames,
    ordered_cases,
)

#: The paper's headline: the best configuration's joint-angle RMSE stays below this (degrees).
HEADLINE_DEG = 4.0

#: Significance level of every claim.
ALPHA = 0.05

META_FIELDS: tuple[tuple[str, str], ...] = (
    ("date", "date"),
    ("command", "command"),
    ("config_hash", "config hash"),
    ("commit", "commit"),
)


@dataclass(frozen=True)
class Claim:
    """A claim of the paper: level_a has the lower error, at p <= ALPHA, in each tested case."""

    number: int
    title: str
    comparison: str
    metrics: tuple[str, ...] = ("backward", "forward_final")
    cases: tuple[str, ...] | None = None  # None: every case


CLAIMS: tuple[Claim, ...] = (
    Claim(1, "feedback lowers the error", "feedback"),
    Claim(2, "multi beats single", "ann"),
    Claim(
        3,
        "tactile helps in the extreme cases (air, heavy), backward",
        "tactile",
        metrics=("backward",),
        cases=("air", "heavy"),
    ),
    Claim(4, "best beats worst in every case, forward and backward", "best_vs_worst"),
    Claim(5, "hybrid beats multi (extra, not in the paper)", "hybrid_vs_multi"),
)


def _finite_rmse() -> pl.Expr:
    return pl.col("rmse_rad").is_not_null() & pl.col("rmse_rad").is_finite()


HEADLINE_COLUMNS: dict[str, pl.DataType] = {
    "task": pl.String(),
    "curriculum": pl.String(),
    "config": pl.String(),
    "case": pl.String(),
    "mean_deg": pl.Float64(),
    "sd_deg": pl.Float64(),
    "median_deg": pl.Float64(),
    "mean_rel": pl.Float64(),
    "sd_rel": pl.Float64(),
    "median_rel": pl.Float64(),
    "lsq_mean_deg": pl.Float64(),
    "lsq_median_deg": pl.Float64(),
    "n": pl.Int64(),
}


def headline_table(backward: pl.DataFrame,
                   comparisons: tuple[Comparison, ...] = COMPARISONS,
                   form: str = "linear") -> pl.DataFrame:
    """Backward error of the best and worst configurations per task, curriculum, case.

    In degrees (``*_deg``: mean, sd with ddof=1, NaN for one seed, median) and relative to the
    desired swing (``*_rel``), beside the least-squares reference map's error (``lsq_*``) on
    the same backward test; ``n`` counts the seeds with a finite G2P error. ``form``: the
    map's form whose best and worst configurations these are (``stats.map_comparisons``).
    """
    comp = comparison_by_name(form_name("best_vs_worst", form), comparisons)
    parts = level_frames(backward, comp, column="config")
    data = pl.concat(parts).filter(_finite_rmse())
    if data.is_empty():
        return pl.DataFrame(schema=HEADLINE_COLUMNS)
    deg = pl.col("rmse_rad") * RAD_TO_DEG
    rel = pl.col("rmse_rel")
    lsq = pl.col("lsq_rmse_rad").filter(pl.col("lsq_rmse_rad").is_finite()) * RAD_TO_DEG
    table = (
        data.group_by("task", "curriculum", "config", "case")
        .agg(
            deg.mean().alias("mean_deg"),
            deg.std(ddof=1).fill_null(math.nan).alias("sd_deg"),
            deg.median().alias("median_deg"),
            rel.mean().alias("mean_rel"),
            rel.std(ddof=1).fill_null(math.nan).alias("sd_rel"),
            rel.median().alias("median_rel"),
            lsq.mean().fill_null(math.nan).alias("lsq_mean_deg"),
            lsq.median().fill_null(math.nan).alias("lsq_median_deg"),
            pl.len().cast(pl.Int64).alias("n"),
        )
        .with_columns(
            pl.col("config").replace_strict({"best": 0, "worst": 1}).alias("_c"),
            pl.col("case")
            .map_elements(lambda c: case_sort_key(c)[0], return_dtype=pl.Int64)
            .alias("_k"),
        )
        .sort("task", "curriculum", "_c", "_k", "case")
        .drop("_c", "_k")
    )
    return table.select(list(HEADLINE_COLUMNS)).cast(HEADLINE_COLUMNS)


def _fmt(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _fmt_p(p: float | None) -> str:
    return "n/a" if p is None or not math.isfinite(p) else f"{p:.3g}"


def verdict(k: int, n: int) -> str:
    """'holds' if all n cases hold, 'does not hold' if none, else 'partly (k of n cases)'."""
    if n == 0:
        return "not tested (no data)"
    if k == n:
        return "holds"
    if k == 0:
        return "does not hold"
    return f"partly ({k} of {n} cases)"


def case_holds(row: Mapping[str, object]) -> bool:
    """Level a has the lower mean error and the ANOVA is significant at ALPHA."""
    p, mean_a, mean_b = row["p"], row["mean_a"], row["mean_b"]
    if p is None or mean_a is None or mean_b is None:
        return False
    return bool(math.isfinite(p) and p <= ALPHA and mean_a < mean_b)


def map_forms(comparisons: tuple[Comparison, ...]) -> list[str]:
    """The map forms the comparisons cover, linear first: ``["linear"]`` for a study of one."""
    forms = [c.level_a.filters.get("activation", "linear") for c in comparisons
             if not is_form_comparison(c)]
    return ["linear", *(f for f in dict.fromkeys(forms) if f != "linear")]


def _meta_lines(meta: Mapping[str, object]) -> list[str]:
    lines = [f"- {label}: `{meta.get(key, 'unknown')}`" for key, label in META_FIELDS]
    known = {key for key, _ in META_FIELDS}
    lines += [f"- {key}: `{value}`" for key, value in meta.items() if key not in known]
    return lines


def _data_line(forward: pl.DataFrame, backward: pl.DataFrame) -> str:
    """What the summary rests on, so a thin run (few seeds, missing configs) shows."""
    both = pl.concat([forward.select("task", "curriculum"), backward.select("task", "curriculum")])
    tasks = ", ".join(sorted(set(both["task"]))) or "none"
    curricula = ", ".join(sorted(set(both["curriculum"]))) or "none"
    keys = config_cols(backward, CONFIG_COLS)
    seeds = backward.group_by(keys).agg(pl.col("seed").n_unique())["seed"]
    if seeds.is_empty():
        seed_txt = "none"
    else:
        seed_txt = (
            str(seeds.min()) if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
        )
    configs = backward.select([k for k in keys if k not in ("curriculum", "task")]).unique().height
    return (
        f"Data: {forward.height} forward rows, {backward.height} backward rows; tasks: {tasks}; "
        f"curricula: {curricula}; {configs} configurations with backward results; seeds per "
        f"configuration: {seed_txt}."
    )


def _headline_section(table: pl.DataFrame,
                      authors: Mapping[str, Mapping[str, float]] | None = None,
                      comparisons: tuple[Comparison, ...] = COMPARISONS,
                      form: str | None = None) -> list[str]:
    """Per task and curriculum: best and worst per case, the headline and authors' checks.

    ``authors``: the authors' own median backward error (degrees) of the best configuration
    per task and case (their E2H runs on the same task box), or None where they reported none.
    ``form``: the map's form, named in the titles when the study has more than one.
    """
    comp = comparison_by_name(form_name("best_vs_worst", form or "linear"), comparisons)
    authors = authors or {}
    of = "" if form is None else f", {form} map"
    lines = [
        f"## Headline{of}: best vs worst configuration (backward generalization)",
        "",
        f"{comp.description}. Backward RMSE of the frozen final model over all joints, in "
        "degrees (mean ± sd, median) and over the RMS swing of the desired angles (rel: mean "
        "± sd, median; 1 means no tracking at all); lsq: the least-squares reference map "
        "(same inputs, legs, data and backward test), mean and median.",
        "",
    ]
    overall: list[tuple[str, str, bool, float, str]] = []
    beat: list[tuple[str, str, int, int]] = []
    for (task, curriculum), group in table.group_by("task", "curriculum", maintain_order=True):
        cells = {(r["config"], r["case"]): r for r in group.iter_rows(named=True)}
        cases = ordered_cases(group["case"])
        ref = authors.get(task) or {}
        lines += [
            f"### {task}, {curriculum}{of}",
            "",
            "| case | config | deg mean ± sd | deg median | rel mean ± sd | rel median "
            "| lsq deg mean / median | n | authors' median (deg) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for case in cases:
            for config in ("best", "worst"):
                r = cells.get((config, case))
                if r is None:
                    lines.append(f"| {case} | {config} | n/a | n/a | n/a | n/a | n/a | 0 | |")
                    continue
                theirs = _fmt(ref.get(case), 1) if config == "best" and case in ref else ""
                lines.append(
                    f"| {case} | {config} | {_fmt(r['mean_deg'])} ± {_fmt(r['sd_deg'])} "
                    f"| {_fmt(r['median_deg'])} | {_fmt(r['mean_rel'], 3)} ± "
                    f"{_fmt(r['sd_rel'], 3)} | {_fmt(r['median_rel'], 3)} "
                    f"| {_fmt(r['lsq_mean_deg'])} / {_fmt(r['lsq_median_deg'])} | {r['n']} "
                    f"| {theirs} |"
                )
        best = group.filter(pl.col("config") == "best")
        lines.append("")
        if best.is_empty():
            lines.append(
                f"Headline check (best below {HEADLINE_DEG:g} deg in every case): "
                "not tested (no best-configuration data)"
            )
        else:
            worst_row = best.sort("mean_deg", descending=True, nulls_last=True).row(0, named=True)
            ok = bool((best["mean_deg"] < HEADLINE_DEG).all()
                      and (best["median_deg"] < HEADLINE_DEG).all())
            overall.append((task, curriculum, ok, worst_row["mean_deg"], worst_row["case"]))
            lines.append(
                f"Headline check (best mean and median below {HEADLINE_DEG:g} deg in every "
                f"case): **{'yes' if ok else 'no'}** (max mean {_fmt(worst_row['mean_deg'])} "
                f"deg, in {worst_row['case']})"
            )
            compared = [r for r in best.iter_rows(named=True) if r["case"] in ref]
            if compared:
                k = sum(r["median_deg"] < ref[r["case"]] for r in compared)
                beat.append((task, curriculum, k, len(compared)))
                lines.append(
                    f"Best median below the authors' median: {k} of {len(compared)} cases"
                )
        lines.append("")
    if overall:
        n_ok = sum(ok for _, _, ok, _, _ in overall)
        top = max(overall, key=lambda o: o[3] if math.isfinite(o[3]) else math.inf)
        lines += [
            f"**Paper's headline{of} (best configuration below {HEADLINE_DEG:g} deg in every "
            "case): "
            f"{'yes' if n_ok == len(overall) else 'no'}** — {n_ok} of {len(overall)} task x "
            f"curriculum pairs; max {_fmt(top[3])} deg ({top[0]}, {top[1]}, {top[4]}).",
            "",
        ]
    else:
        lines += [f"**Paper's headline{of}: not tested (no best-configuration data).**", ""]
    if beat:
        k, n = sum(b[2] for b in beat), sum(b[3] for b in beat)
        lines += [
            f"**Below the authors' median{of} (best configuration, every case): "
            f"{'yes' if k == n else 'no'}** — {k} of {n} cells (task x curriculum x case; "
            "their medians are from E2H runs and are compared with both curricula).",
            "",
        ]
    return lines


def _deg(x: float | None) -> float | None:
    return None if x is None else x * RAD_TO_DEG


def _case_cell(row: Mapping[str, object]) -> str:
    """'air ✓ (3.10 vs 5.20 deg, p=0.0012 **)': the evidence behind one case's verdict."""
    mark = "✓" if case_holds(row) else "✗"
    star = f" {row['stars']}" if row["stars"] else ""
    return (
        f"{row['case']} {mark} ({_fmt(_deg(row['mean_a']))} vs "
        f"{_fmt(_deg(row['mean_b']))} deg, p={_fmt_p(row['p'])}{star})"
    )


def _claim_section(claim: Claim, anova: pl.DataFrame,
                   comparisons: tuple[Comparison, ...] = COMPARISONS,
                   untested: Mapping[str, str] | None = None,
                   form: str | None = None) -> list[str]:
    """One claim's verdict and its evidence per case; ``form``: within that map form only,
    named in the titles (a study of more than one form has a section per form)."""
    number = f"{claim.number}" if form is None else f"{claim.number}, {form} map"
    why = (untested or {}).get(claim.comparison)
    if why is not None:
        return [f"### Claim {number}: {claim.title}", "",
                f"**Claim {number} ({claim.title}): untested on this body ({why})**", ""]
    comp: Comparison = comparison_by_name(form_name(claim.comparison, form or "linear"),
                                          comparisons)
    rows = anova.filter(
        (pl.col("comparison") == comp.name) & pl.col("metric").is_in(list(claim.metrics))
    )
    if claim.cases is not None:
        rows = rows.filter(pl.col("case").is_in(list(claim.cases)))
    records = sorted(
        rows.iter_rows(named=True),
        key=lambda r: (
            claim.metrics.index(r["metric"]),
            r["task"],
            r["curriculum"],
            case_sort_key(r["case"]),
        ),
    )
    held = [r for r in records if case_holds(r)]
    held_cases = ", ".join(f"{r['task']}/{r['curriculum']}/{r['metric']}/{r['case']}" for r in held)
    lines = [
        f"### Claim {number}: {claim.title}",
        "",
        f"{comp.description}; a case holds when {comp.level_a.label} has the lower mean error "
        f"and p <= {ALPHA:g}.",
        "",
        f"**Claim {number} ({claim.title}): {verdict(len(held), len(records))}**"
        + (f" — holds in: {held_cases}" if held else ""),
        "",
    ]
    groups: dict[tuple[str, str, str], list[Mapping[str, object]]] = {}
    for r in records:
        groups.setdefault((r["task"], r["curriculum"], r["metric"]), []).append(r)
    for (task, curriculum, metric), group in groups.items():
        k = sum(case_holds(r) for r in group)
        cells = "; ".join(_case_cell(r) for r in group)
        lines.append(
            f"- {task} / {curriculum} / {metric}: {verdict(k, len(group))} — "
            f"{comp.level_a.label} vs {comp.level_b.label}: {cells}"
        )
    lines.append("")
    return lines


def _map_section(anova: pl.DataFrame, comparisons: tuple[Comparison, ...]) -> list[str]:
    """The map's form as a factor: per configuration, in how many cases the nonlinear map has
    the significantly lower error and in how many the linear one has (backward and final
    forward error), with each case's evidence."""
    comps = [c for c in comparisons if is_form_comparison(c)]
    if not comps:
        return []
    lines = [f"## The map's form (one-way ANOVA per case, p <= {ALPHA:g})", "",
             "Each configuration's nonlinear map against its linear map, on the same seeds "
             "(babbling and targets); backward and final forward error.", ""]
    for comp in comps:
        rows = anova.filter((pl.col("comparison") == comp.name)
                            & pl.col("metric").is_in(["backward", "forward_final"]))
        records = sorted(rows.iter_rows(named=True), key=lambda r: (
            r["metric"], r["task"], r["curriculum"], case_sort_key(r["case"])))
        conf = configuration_words(comp.level_a)
        if not records:
            lines += [f"**{conf}: not tested (no data)**", ""]
            continue
        lower = sum(case_holds(r) for r in records)
        higher = sum(case_holds({**r, "mean_a": r["mean_b"], "mean_b": r["mean_a"]})
                     for r in records)
        lines.append(f"**{conf}: {comp.level_a.label} lower in {lower} of "
                     f"{len(records)} cases, {comp.level_b.label} lower in {higher}**")
        lines.append("")
        groups: dict[tuple[str, str, str], list[Mapping[str, object]]] = {}
        for r in records:
            groups.setdefault((r["task"], r["curriculum"], r["metric"]), []).append(r)
        for (task, curriculum, metric), group in groups.items():
            cells = "; ".join(_case_cell(r) for r in group)
            lines.append(f"- {task} / {curriculum} / {metric}: {cells}")
        lines.append("")
    return lines


def summary_markdown(
    forward: pl.DataFrame,
    backward: pl.DataFrame,
    anova: pl.DataFrame,
    meta: Mapping[str, object],
    authors: Mapping[str, Mapping[str, float]] | None = None,
    comparisons: tuple[Comparison, ...] = COMPARISONS,
    untested: Mapping[str, str] | None = None,
) -> str:
    """Text of results/summary.md: run metadata, headline table and checks, claim verdicts;
    a study of more than one map form has them per form, then the form as a factor.

    ``authors``: the authors' median backward errors to compare with (config ``paper``);
    ``comparisons`` and ``untested``: the body's (``stats.body_comparisons``), the
    quadruped's by default.
    """
    lines = [
        "# G2P lifelong learning: results summary",
        "",
        *_meta_lines(meta),
        "",
        _data_line(forward, backward),
        "",
    ]
    forms = map_forms(comparisons)
    named = len(forms) > 1
    for form in forms:
        lines += _headline_section(headline_table(backward, comparisons, form), authors,
                                   comparisons, form if named else None)
    for form in forms:
        of = f", {form} map" if named else ""
        lines += [
            f"## The paper's claims{of} (one-way ANOVA per case, p <= {ALPHA:g})",
            "",
            "Metrics: backward = frozen final model on every case; forward_final = error after "
            "each case's last refinement. Means in degrees.",
            "",
        ]
        for claim in CLAIMS:
            lines += _claim_section(claim, anova, comparisons, untested, form if named else None)
    lines += _map_section(anova, comparisons)
    return "\n".join(lines).rstrip() + "\n"
