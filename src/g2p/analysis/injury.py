"""Lifelong learning through injury: recovery, equivalence, the healthy body.

The injury curriculum (air -> floor -> weak -> cut) changes the body itself; its control
(air -> floor -> floor -> floor) has the same stages and no injury. Everything here is computed
from the result tables (forward errors, backward tests of the final map and of the last healthy
stage's checkpoint), as plain functions over polars frames:

- recovery: per run and post-onset stage, the refinement at which the error is back within
  ``tolerance`` of that run's last attempt in the last healthy stage (censored when never),
  and the median over seeds (Kaplan-Meier: the first refinement by which half have recovered);
- survival: the same recovery times as a survival curve per configuration and post-onset
  stage (Kaplan-Meier, Greenwood's variance), its median and the median's Brookmeyer-Crowley
  95 % interval; a seed that never recovers within the stage's budget is censored at its
  last refinement, and a median or bound past it is reported as past the follow-up;
- equivalence: the last attempt of each post-onset stage against the last healthy attempt,
  paired by seed, two one-sided t tests on the log ratio with bounds +-log(1 + margin): G2P
  "recovers" when the injured body's final error is shown to be within 10 % of the healthy one,
  not when a difference merely fails to be significant;
- the healthy body: the backward test of the last healthy stage's checkpoint against the final
  map's, on the same targets and the healthy cases, paired by seed; non-inferiority (one-sided,
  bound log(1 + margin)): "relearning does not harm the healthy body" holds where the final
  map is shown to be at most 10 % worse. The control curriculum gets the same tests, so a
  verdict can be told apart from what further stages on a healthy body do anyway.

Runs are grouped by configuration, and by the map's form too when the tables have it (an
``activation`` column: a study with nonlinear maps, ``g2p.analysis.stats.stack_runs``): every
output then
carries ``activation`` after ``ann``; a study of linear maps only keeps the columns it had.

No simulator, no torch: the job starts fast.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import polars as pl
from scipy import stats as sps

from g2p.analysis.stats import LABEL_DEFAULTS, config_cols
from g2p.analysis.survival import kaplan_meier, km_median, median_interval
from g2p.analysis.tables import labelled
from g2p.config import Configuration
from g2p.settings import InjuryPlan

#: Columns naming one configuration within a task and curriculum (with ``activation`` after
#: ``ann`` where a table has the map's form: ``run_keys``).
RUN_KEYS: tuple[str, ...] = ("curriculum", "task", "feedback", "tactile", "ann")
RAD_TO_DEG = 180.0 / math.pi


def run_keys(df: pl.DataFrame) -> list[str]:
    """The columns naming one configuration of ``df``'s rows: ``RUN_KEYS``, and the map's form
    (``activation``, after ``ann``) when ``df`` has it."""
    return config_cols(df, RUN_KEYS)


def _schema(schema: dict[str, pl.DataType], df: pl.DataFrame) -> dict[str, pl.DataType]:
    """An output ``schema`` for input ``df``: with ``activation`` after ``ann`` when ``df`` has
    it (``tables.labelled``), unchanged otherwise."""
    return labelled(schema, dict.fromkeys(df.columns))


# --- recovery -------------------------------------------------------------------------------------

def _run_cols(df: pl.DataFrame) -> list[str]:
    return [*run_keys(df), "seed"]


def last_attempts(forward: pl.DataFrame) -> pl.DataFrame:
    """Per run and stage: the case and the error of the stage's last attempt."""
    return (forward.sort("refinement")
            .group_by([*_run_cols(forward), "stage"], maintain_order=True)
            .agg(pl.col("case").last(), pl.col("rmse_rad").last(),
                 pl.col("refinement").max().alias("last_refinement")))


def _baseline(forward: pl.DataFrame, d: InjuryPlan) -> pl.DataFrame:
    """Per run: the error of the last attempt in the baseline (last healthy) stage."""
    return (last_attempts(forward).filter(pl.col("stage") == d.baseline_stage)
            .select(*_run_cols(forward), pl.col("rmse_rad").alias("baseline_rmse_rad")))


def _studied(forward: pl.DataFrame, d: InjuryPlan) -> pl.DataFrame:
    return forward.filter(pl.col("curriculum").is_in([d.curriculum, d.control]))


RECOVERY_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "seed": pl.Int64(), "stage": pl.Int64(),
    "case": pl.String(), "baseline_rmse_rad": pl.Float64(), "threshold_rad": pl.Float64(),
    "recovered": pl.Boolean(), "refinements": pl.Int64(), "censored_at": pl.Int64(),
}


def recovery(forward: pl.DataFrame, d: InjuryPlan) -> pl.DataFrame:
    """Per run and post-onset stage (both curricula): the first refinement whose error is at
    most ``(1 + tolerance)`` times the run's baseline error.

    Refinement 0 is the map before the stage's babbling (the body has just changed), 1 right
    after it. ``refinements`` is null and ``recovered`` false where no attempt of the stage
    got there (censored at the stage's last refinement, ``censored_at``).
    """
    runs = _run_cols(forward)
    fwd = _studied(forward, d).join(_baseline(forward, d), on=runs, how="inner")
    fwd = fwd.filter(pl.col("stage") >= d.onset).with_columns(
        threshold_rad=pl.col("baseline_rmse_rad") * (1.0 + d.tolerance))
    out = (fwd.sort("refinement").group_by([*runs, "stage"], maintain_order=True)
           .agg(pl.col("case").first(), pl.col("baseline_rmse_rad").first(),
                pl.col("threshold_rad").first(),
                pl.col("refinement").filter(pl.col("rmse_rad") <= pl.col("threshold_rad"))
                .min().alias("refinements"),
                pl.col("refinement").max().alias("censored_at"))
           .with_columns(recovered=pl.col("refinements").is_not_null()))
    schema = _schema(RECOVERY_SCHEMA, forward)
    return out.select(list(schema)).cast(schema).sort([*runs, "stage"])



RECOVERY_SUMMARY_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "stage": pl.Int64(), "case": pl.String(),
    "n": pl.Int64(), "n_recovered": pl.Int64(), "median_refinements": pl.Float64(),
    "max_refinement": pl.Int64(),
}


def recovery_summary(rec: pl.DataFrame) -> pl.DataFrame:
    """Per configuration and post-onset stage: seeds, seeds recovered, median refinements
    (Kaplan-Meier over seeds; null: fewer than half recovered within the stage)."""
    keys = [*run_keys(rec), "stage", "case"]
    rows = []
    for key, g in rec.group_by(keys, maintain_order=True):
        times = np.where(g["recovered"].to_numpy(), g["refinements"].fill_null(0).to_numpy(),
                         g["censored_at"].to_numpy())
        rows.append({**dict(zip(keys, key, strict=True)),
                     "n": g.height, "n_recovered": int(g["recovered"].sum()),
                     "median_refinements": km_median(times, g["recovered"].to_numpy()),
                     "max_refinement": int(g["censored_at"].max())})
    return pl.DataFrame(rows, schema=_schema(RECOVERY_SUMMARY_SCHEMA, rec)).sort(
        [*run_keys(rec), "stage"])


# --- survival: attempts to recover ---------------------------------------------------------------

SURVIVAL_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "stage": pl.Int64(), "case": pl.String(),
    "refinement": pl.Int64(), "at_risk": pl.Int64(), "recovered": pl.Int64(),
    "censored": pl.Int64(), "survival": pl.Float64(), "se": pl.Float64(), "n": pl.Int64(),
    "n_recovered": pl.Int64(), "followup": pl.Int64(), "median": pl.Float64(),
    "ci_low": pl.Float64(), "ci_high": pl.Float64(),
}


def survival(rec: pl.DataFrame, alpha: float = 0.05) -> pl.DataFrame:
    """Per configuration and post-onset stage (the groups of ``recovery_summary``): the
    Kaplan-Meier curve of the refinement at which each seed recovered (``recovery``),
    a seed that never did censored at the stage's last refinement.

    One row per group and refinement, 0 to ``followup`` (the group's last refinement): the
    seeds still at risk, those recovered and censored at it, the fraction not yet recovered
    after it (``survival``) and Greenwood's standard error. ``median``, ``ci_low`` and
    ``ci_high`` (``median_interval``, the median's 1 - alpha Brookmeyer-Crowley interval)
    repeat on every row of a group; null: past the follow-up.
    """
    keys = [*run_keys(rec), "stage", "case"]
    rows = []
    for key, g in rec.group_by(keys, maintain_order=True):
        ok = g["recovered"].to_numpy()
        times = np.where(ok, g["refinements"].fill_null(0).to_numpy(),
                         g["censored_at"].to_numpy())
        followup = int(g["censored_at"].max())
        median, low, high = median_interval(times, ok, alpha)
        km = kaplan_meier(times, ok)
        group = {**dict(zip(keys, key, strict=True)), "n": g.height,
                 "n_recovered": int(ok.sum()), "followup": followup, "median": median,
                 "ci_low": low, "ci_high": high}
        surv, se = 1.0, 0.0
        for t in range(followup + 1):
            hit = np.flatnonzero(km.times == t)
            if hit.size:
                surv, se = float(km.survival[hit[0]]), float(km.se[hit[0]])
            rows.append({**group, "refinement": t, "at_risk": int(np.sum(times >= t)),
                         "recovered": int(np.sum((times == t) & ok)),
                         "censored": int(np.sum((times == t) & ~ok)), "survival": surv,
                         "se": se})
    return (pl.DataFrame(rows, schema=_schema(SURVIVAL_SCHEMA, rec))
            .sort([*run_keys(rec), "stage", "refinement"]))


def survival_medians(surv: pl.DataFrame) -> pl.DataFrame:
    """One row per group of ``survival``: its seeds, recoveries, follow-up, median and
    interval."""
    keys = [*run_keys(surv), "stage", "case"]
    return surv.group_by(keys, maintain_order=True).agg(
        pl.col("n", "n_recovered", "followup", "median", "ci_low", "ci_high").first())


def _time(t: object, followup: object) -> str:
    return f"> {followup}" if t is None else f"{t:.0f}"


def median_text(row: Mapping[str, object]) -> str:
    """A group's median and interval as the summary writes them: ``3 [2, 4]``, a value past
    the follow-up as ``> 31``.

    The values are refinement indices, as the tables and curves count (0: the map before the
    stage's babbling, k: after k - 1 refinements), so the follow-up of a budget of 30
    refinements is refinement 31, an attempt within the budget: ``> 30`` would be true of a
    seed that recovered at it. The summary says the budget beside the bound (``_bound_note``).
    """
    f = row["followup"]
    return f"{_time(row['median'], f)} [{_time(row['ci_low'], f)}, {_time(row['ci_high'], f)}]"


# --- paired tests on log ratios ----------------------------------------------------------------

@dataclass(frozen=True)
class PairedRatio:
    """A paired comparison of errors ``x`` against references ``y`` on the log scale.

    ``ratio`` is the geometric mean of x / y with its 90 % confidence interval (the interval
    a 5 % TOST uses); ``p_lower`` / ``p_upper`` test ratio <= 1 / (1 + margin) and
    ratio >= 1 + margin; ``p_tost`` is the larger (equivalence); ``p_diff`` the two-sided
    paired t test of no difference.
    """

    n: int
    ratio: float
    ci_low: float
    ci_high: float
    p_lower: float
    p_upper: float
    p_diff: float

    @property
    def p_tost(self) -> float:
        return max(self.p_lower, self.p_upper)


def paired_ratio(x: np.ndarray, y: np.ndarray, margin: float) -> PairedRatio:
    """Paired t tests on log(x / y) with bounds +-log(1 + margin) (NaN pairs dropped).

    With fewer than two pairs, or no spread, the p-values are NaN: nothing can be shown.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    dlog = np.log(x[ok]) - np.log(y[ok])
    n = int(dlog.size)
    nan = float("nan")
    if n == 0:
        return PairedRatio(0, nan, nan, nan, nan, nan, nan)
    mean = float(dlog.mean())
    sd = float(dlog.std(ddof=1)) if n > 1 else nan
    if not (n > 1 and sd > 0):
        return PairedRatio(n, math.exp(mean), nan, nan, nan, nan, nan)
    se, df, bound = sd / math.sqrt(n), n - 1, math.log1p(margin)
    half = float(sps.t.ppf(0.95, df)) * se
    return PairedRatio(
        n=n, ratio=math.exp(mean), ci_low=math.exp(mean - half), ci_high=math.exp(mean + half),
        p_lower=float(sps.t.sf((mean + bound) / se, df)),
        p_upper=float(sps.t.cdf((mean - bound) / se, df)),
        p_diff=float(2 * sps.t.sf(abs(mean) / se, df)))


EQUIVALENCE_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "stage": pl.Int64(), "case": pl.String(),
    "n": pl.Int64(), "baseline_mean_deg": pl.Float64(), "mean_deg": pl.Float64(),
    "ratio": pl.Float64(), "ci_low": pl.Float64(), "ci_high": pl.Float64(),
    "p_lower": pl.Float64(), "p_upper": pl.Float64(), "p_tost": pl.Float64(),
    "p_diff": pl.Float64(), "equivalent": pl.Boolean(),
}


def equivalence(forward: pl.DataFrame, d: InjuryPlan) -> pl.DataFrame:
    """Per configuration and post-onset stage (both curricula): the last attempt against the
    run's last baseline attempt, paired by seed; ``equivalent`` where p_tost <= alpha."""
    last = last_attempts(_studied(forward, d)).join(_baseline(forward, d),
                                                    on=_run_cols(forward))
    keys = [*run_keys(forward), "stage", "case"]
    rows = []
    for key, g in last.filter(pl.col("stage") >= d.onset).group_by(keys, maintain_order=True):
        r = paired_ratio(g["rmse_rad"].to_numpy(), g["baseline_rmse_rad"].to_numpy(), d.margin)
        rows.append({**dict(zip(keys, key, strict=True)), "n": r.n,
                     "baseline_mean_deg": float(g["baseline_rmse_rad"].mean()) * RAD_TO_DEG,
                     "mean_deg": float(g["rmse_rad"].mean()) * RAD_TO_DEG, "ratio": r.ratio,
                     "ci_low": r.ci_low, "ci_high": r.ci_high, "p_lower": r.p_lower,
                     "p_upper": r.p_upper, "p_tost": r.p_tost, "p_diff": r.p_diff,
                     "equivalent": bool(r.p_tost <= d.alpha)})
    return pl.DataFrame(rows, schema=_schema(EQUIVALENCE_SCHEMA, forward)).sort(
        [*run_keys(forward), "stage"])


HEALTHY_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "case": pl.String(), "n": pl.Int64(),
    "stage_mean_deg": pl.Float64(), "final_mean_deg": pl.Float64(), "ratio": pl.Float64(),
    "ci_low": pl.Float64(), "ci_high": pl.Float64(), "p_noninferior": pl.Float64(),
    "p_diff": pl.Float64(), "not_harmed": pl.Boolean(),
}


def healthy_body(stage_backward: pl.DataFrame, backward: pl.DataFrame,
                 d: InjuryPlan) -> pl.DataFrame:
    """The final map's backward error on each healthy case against that of the baseline
    stage's checkpoint (same targets), paired by seed, in both curricula.

    ``ratio`` is final / stage (geometric mean); ``not_harmed`` where the one-sided test of
    ratio >= 1 + margin rejects at alpha (non-inferiority; ``p_noninferior``).
    """
    stage_backward, backward = _same_form(stage_backward, backward)
    cols = [*_run_cols(backward), "case"]
    stage = (stage_backward.filter(pl.col("stage") == d.baseline_stage)
             .select(*cols, pl.col("rmse_rad").alias("stage_rmse_rad")))
    both = (backward.filter(pl.col("curriculum").is_in([d.curriculum, d.control])
                            & pl.col("case").is_in(list(d.healthy_cases)))
            .select(*cols, "rmse_rad").join(stage, on=cols))
    keys = [*run_keys(backward), "case"]
    rows = []
    for key, g in both.group_by(keys, maintain_order=True):
        r = paired_ratio(g["rmse_rad"].to_numpy(), g["stage_rmse_rad"].to_numpy(), d.margin)
        rows.append({**dict(zip(keys, key, strict=True)), "n": r.n,
                     "stage_mean_deg": float(g["stage_rmse_rad"].mean()) * RAD_TO_DEG,
                     "final_mean_deg": float(g["rmse_rad"].mean()) * RAD_TO_DEG,
                     "ratio": r.ratio, "ci_low": r.ci_low, "ci_high": r.ci_high,
                     "p_noninferior": r.p_upper, "p_diff": r.p_diff,
                     "not_harmed": bool(r.p_upper <= d.alpha)})
    return pl.DataFrame(rows, schema=_schema(HEALTHY_SCHEMA, backward)).sort(
        [*run_keys(backward), "case"])


def _same_form(a: pl.DataFrame, b: pl.DataFrame) -> tuple[pl.DataFrame, pl.DataFrame]:
    """Two tables to be joined on their runs, both with ``activation`` (``data``) when one
    has it (the other's rows are then linear maps' (``keep_all``'s), as
    ``stats.stack_runs`` fills them)."""
    for col, default in LABEL_DEFAULTS.items():
        if (col in a.columns) != (col in b.columns):
            fill = {col: pl.lit(default, pl.String())}
            a = a if col in a.columns else a.with_columns(**fill)
            b = b if col in b.columns else b.with_columns(**fill)
    return a, b


# --- the written verdicts -------------------------------------------------------------------------

def _config_name(row: Mapping[str, object]) -> str:
    """A row's configuration name (``Configuration.name``): a nonlinear map's ends in its
    activation (``fb1-tac1-multi-tanh``), a linear one's is the paper's."""
    return Configuration(feedback=bool(row["feedback"]), tactile=bool(row["tactile"]),
                         ann=str(row["ann"]),
                         activation=str(row.get("activation") or "linear"),
                         data=str(row.get("data") or "keep_all")).name


def _f(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _p(x: float | None) -> str:
    return "n/a" if x is None or math.isnan(x) else (f"{x:.2g}" if x >= 1e-4 else f"{x:.1e}")


def _bound_note(surv: pl.DataFrame) -> str:
    """What ``> k`` means on the summary's page, with the stage's last refinement and its
    budget in numbers where every group has the same follow-up."""
    last = sorted({int(f) for f in surv["followup"]}) if surv.height else []
    if len(last) == 1:
        k = last[0]
        return (f"`> {k}`: not by refinement {k}, the stage's last (the attempt after all of "
                f"its {k - 1} refinements)")
    return ("`> k`: not by the stage's last refinement k (the attempt after all of its k - 1 "
            "refinements)")


def _recovery_verdict(surv: pl.DataFrame, d: InjuryPlan) -> list[str]:
    """Per curriculum: in how many cells half of the seeds recovered within the budget."""
    m = survival_medians(surv)
    out = []
    for cur in (d.curriculum, d.control):
        g = m.filter(pl.col("curriculum") == cur)
        if g.is_empty():
            continue
        last = sorted({int(f) for f in g["followup"]})
        out.append(f"\n**Recovery ({cur})**: half of the seeds back within {d.tolerance:.0%} "
                   f"(a median) by the stage's last refinement "
                   f"({', '.join(map(str, last))}) in {g['median'].is_not_null().sum()} of "
                   f"{g.height} cells.")
    return out


def _equivalence_words(row: Mapping, margin: float) -> str:
    """The TOST verdict in words; where equivalence is not shown, whether the ratio's 90 %
    interval lies wholly outside the band: below it the attempts are better than the
    reference by more than the margin, above it worse (each a one-sided test at 5 %)."""
    if row["equivalent"]:
        return "equivalent"
    if row["ci_high"] < 1 / (1 + margin):
        return "not shown: better (below the band)"
    if row["ci_low"] > 1 + margin:
        return "not shown: worse (above the band)"
    return "not shown"


def summary_markdown(rec_summary: pl.DataFrame, equiv: pl.DataFrame, healthy: pl.DataFrame,
                     surv: pl.DataFrame, d: InjuryPlan, meta: Mapping[str, object]) -> str:
    """The injury study's tables and its two verdicts, as Markdown, from the tables
    (``surv``: ``survival``'s, for the median's interval beside each verdict)."""
    pct = f"{d.margin:.0%}"
    level = f"{(1 - d.alpha) * 100:g} %"

    def cell(r: Mapping[str, object]) -> tuple:  # a group, whatever the table's columns
        return r["curriculum"], r["task"], _config_name(r), r["stage"], r["case"]

    medians = {cell(r): median_text(r) for r in survival_medians(surv).iter_rows(named=True)}

    def med(r: Mapping[str, object]) -> str:
        return medians.get(cell(r), "n/a")

    lines = ["# Lifelong learning through injury", "",
             *(f"- {k}: {v}" for k, v in meta.items()), "",
             f"Curriculum `{d.curriculum}`: {' -> '.join(d.stages)}; control `{d.control}`: "
             f"{' -> '.join(d.control_stages)}. Injury onset at stage {d.onset}; the reference "
             f"is each seed's last attempt in stage {d.baseline_stage} ({d.baseline_case}).", "",
             "## Recovery", "",
             f"The refinement at which the error is back within {d.tolerance:.0%} of the "
             f"seed's last {d.baseline_case} attempt (0: before the stage's babbling, 1: right "
             "after it, k: after k - 1 refinements), as a survival curve over seeds: a seed "
             "that never recovers is censored at the stage's last refinement k. Median "
             f"(Kaplan-Meier) [{level} Brookmeyer-Crowley interval]; {_bound_note(surv)}: "
             "fewer than half recovered, or a bound the budget cannot reach. Curves: "
             "`survival.parquet`, `survival_{task}.png`.", "",
             f"| curriculum | task | configuration | stage | case | recovered | "
             f"median refinement [{level} CI] |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rec_summary.iter_rows(named=True):
        lines.append(f"| {r['curriculum']} | {r['task']} | {_config_name(r)} | {r['stage']} | "
                     f"{r['case']} | {r['n_recovered']}/{r['n']} | {med(r)} |")
    lines += ["", f"## G2P recovers from injury (TOST, margin {pct}, alpha {d.alpha})", "",
              f"Last attempt of each stage from the onset on against the seed's last "
              f"{d.baseline_case} attempt, paired by seed: ratio = geometric mean of the "
              "errors' ratio, with its 90 % interval; equivalent where both one-sided tests "
              f"reject a ratio outside [1/{1 + d.margin:g}, {1 + d.margin:g}]; beside it the "
              f"refinement of recovery (median [{level} CI], above).", "",
              "| curriculum | task | configuration | stage | case | n | reference (deg) | "
              f"last (deg) | ratio [90 % CI] | p TOST | verdict | recovery [{level} CI] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in equiv.iter_rows(named=True):
        lines.append(
            f"| {r['curriculum']} | {r['task']} | {_config_name(r)} | {r['stage']} | "
            f"{r['case']} | {r['n']} | {_f(r['baseline_mean_deg'])} | {_f(r['mean_deg'])} | "
            f"{_f(r['ratio'], 3)} [{_f(r['ci_low'], 3)}, {_f(r['ci_high'], 3)}] | "
            f"{_p(r['p_tost'])} | {_equivalence_words(r, d.margin)} | {med(r)} |")
    inj = equiv.filter(pl.col("curriculum") == d.curriculum)
    lines += ["", f"**Verdict**: equivalence within {pct} shown in {int(inj['equivalent'].sum())}"
              f" of {inj.height} injured cells (configuration x task x injured stage) of "
              f"`{d.curriculum}`.", *_recovery_verdict(surv, d), "",
              f"## Relearning does not harm the healthy body (non-inferiority, margin {pct})", "",
              f"Backward test of the final map against the stage-{d.baseline_stage} checkpoint "
              f"({d.baseline_case}), same targets, on the healthy cases "
              f"{', '.join(d.healthy_cases)}, paired by seed: ratio = final / checkpoint.", "",
              "| curriculum | task | configuration | case | n | checkpoint (deg) | final (deg) | "
              "ratio [90 % CI] | p non-inferior | verdict |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in healthy.iter_rows(named=True):
        lines.append(
            f"| {r['curriculum']} | {r['task']} | {_config_name(r)} | {r['case']} | {r['n']} | "
            f"{_f(r['stage_mean_deg'])} | {_f(r['final_mean_deg'])} | {_f(r['ratio'], 3)} "
            f"[{_f(r['ci_low'], 3)}, {_f(r['ci_high'], 3)}] | {_p(r['p_noninferior'])} | "
            f"{'not harmed' if r['not_harmed'] else 'not shown'} |")
    for cur in (d.curriculum, d.control):
        h = healthy.filter(pl.col("curriculum") == cur)
        lines.append(f"\n**Verdict ({cur})**: not harmed (final at most {pct} worse) shown in "
                     f"{int(h['not_harmed'].sum())} of {h.height} cells.")
    return "\n".join(lines) + "\n"
