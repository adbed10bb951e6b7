"""One-way ANOVAs between the two levels of each compared factor: the paper's comparisons
(a)-(d), whose stars its Figure 3 draws, and ours (e); docs/methods.md, section 8.

The comparisons are data (``COMPARISONS``) so that the figures and the summary test and draw
exactly the same groups as the statistics. Every test is per metric, task, curriculum and case.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import polars as pl

from g2p.config import Configuration

#: Columns that identify one configuration (plus its task and curriculum).
CONFIG_COLS: tuple[str, ...] = ("curriculum", "task", "feedback", "tactile", "ann")


#: Label columns a run's rows carry only off the paper's levels, each with the value a row
#: without it has: the map's form and the data policy (``Configuration.as_dict``).
LABEL_DEFAULTS: dict[str, str] = {"activation": "linear", "data": "keep_all"}


def config_cols(df: pl.DataFrame, cols: Sequence[str]) -> list[str]:
    """``cols`` (columns that name a configuration), with ``activation`` and ``data`` after
    ``ann`` when the table has the map's form or the data policy as a column."""
    extras = [c for c in LABEL_DEFAULTS if c in df.columns]
    out = []
    for c in cols:
        out.append(c)
        if c == "ann":
            out += extras
    return out


def with_label_columns(columns: Sequence[str], extras: Sequence[str]) -> list[str]:
    """``columns`` with each of ``extras`` (``LABEL_DEFAULTS``' keys) after ``ann``, in
    ``LABEL_DEFAULTS``' order."""
    extras = [c for c in LABEL_DEFAULTS if c in extras]
    out = []
    for c in columns:
        if c in extras:
            continue
        out.append(c)
        if c == "ann":
            out += extras
    return out


def stack_runs(frames: Sequence[pl.DataFrame]) -> pl.DataFrame:
    """Per-run tables stacked into one; when some runs are of nonlinear maps (or of a data
    policy other than ``keep_all``), the others get ``activation`` = ``linear`` (``data`` =
    ``keep_all``): the map's form (the policy) is then a column of the study."""
    extras = [c for c in LABEL_DEFAULTS if any(c in f.columns for f in frames)]
    if not extras:
        return pl.concat(frames) if frames else pl.DataFrame()
    cols = with_label_columns(frames[0].columns, extras)
    return pl.concat([f.with_columns(**{c: pl.lit(LABEL_DEFAULTS[c], pl.String())
                                        for c in extras if c not in f.columns}).select(cols)
                      for f in frames])


#: Canonical easy-to-hard case order, used wherever no curriculum order applies (backward).
CASE_ORDER: tuple[str, ...] = ("air", "floor", "light", "heavy")

METRICS: tuple[str, ...] = ("backward", "forward_final")

RAD_TO_DEG = 180.0 / math.pi

ANOVA_SCHEMA: dict[str, pl.DataType] = {
    "metric": pl.String(),
    "task": pl.String(),
    "curriculum": pl.String(),
    "case": pl.String(),
    "comparison": pl.String(),
    "level_a": pl.String(),
    "level_b": pl.String(),
    "mean_a": pl.Float64(),
    "mean_b": pl.Float64(),
    "sd_a": pl.Float64(),
    "sd_b": pl.Float64(),
    "n_a": pl.Int64(),
    "n_b": pl.Int64(),
    "F": pl.Float64(),
    "p": pl.Float64(),
    "stars": pl.String(),
}


@dataclass(frozen=True)
class Level:
    """One side of a comparison: a readable label and the column values that select it."""

    label: str
    filters: Mapping[str, object]


@dataclass(frozen=True)
class Comparison:
    """Two levels of one factor, every other factor held fixed by the level filters."""

    name: str
    level_a: Level
    level_b: Level
    description: str = ""


COMPARISONS: tuple[Comparison, ...] = (
    Comparison(
        "feedback",
        Level("feedback on", {"feedback": True, "tactile": False, "ann": "multi"}),
        Level("feedback off", {"feedback": False, "tactile": False, "ann": "multi"}),
        "(a) feedback on vs off; multi ANN, no tactile",
    ),
    # The paper only says "multi vs single"; we hold feedback on and tactile off.
    Comparison(
        "ann",
        Level("multi", {"feedback": True, "tactile": False, "ann": "multi"}),
        Level("single", {"feedback": True, "tactile": False, "ann": "single"}),
        "(b) multi vs single ANN; feedback on, no tactile",
    ),
    Comparison(
        "tactile",
        Level("tactile on", {"feedback": False, "tactile": True, "ann": "multi"}),
        Level("tactile off", {"feedback": False, "tactile": False, "ann": "multi"}),
        "(c) tactile on vs off; no feedback, multi ANN",
    ),
    Comparison(
        "best_vs_worst",
        Level("best", {"feedback": True, "tactile": True, "ann": "multi"}),
        Level("worst", {"feedback": False, "tactile": False, "ann": "single"}),
        "(d) best (feedback, tactile, multi) vs worst (none of them, single ANN)",
    ),
    Comparison(
        "hybrid_vs_multi",
        Level("hybrid", {"feedback": True, "tactile": True, "ann": "hybrid"}),
        Level("multi", {"feedback": True, "tactile": True, "ann": "multi"}),
        "(e) hybrid vs multi ANN; feedback on, tactile on",
    ),
)


def configuration_words(level: Level) -> str:
    """The configuration a level selects, in words ("feedback on, tactile off, multi ANN"):
    what a map-form comparison holds fixed, for its description, title and summary."""
    f = level.filters
    return (f"feedback {'on' if f['feedback'] else 'off'}, tactile "
            f"{'on' if f['tactile'] else 'off'}, {f['ann']} ANN")


def body_comparisons(n_limbs: int, touch: bool) -> tuple[tuple[Comparison, ...], dict[str, str]]:
    """The comparisons a body can have, and why each other one is untested on it.

    A body of one limb has no per-limb nets apart from its single net (``multi`` and ``hybrid``
    are single's twin and are left out of its study): its levels read ``single`` for
    ``multi``, and the comparisons of net structures are untested. A body without touch
    sensors has no tactile input: the comparisons of tactile levels are untested, and
    ``best`` is every factor it has. The quadruped (4 limbs, touch) keeps ``COMPARISONS``.
    """
    if n_limbs > 1 and touch:
        return COMPARISONS, {}
    untested: dict[str, str] = {}
    out = []
    for comp in COMPARISONS:
        why = []
        anns = {comp.level_a.filters.get("ann"), comp.level_b.filters.get("ann")}
        if n_limbs == 1 and comp.name != "best_vs_worst" and (len(anns) > 1 or "hybrid" in anns):
            why.append("the body has one limb, so its only net is the single one")
        tac = {comp.level_a.filters.get("tactile"), comp.level_b.filters.get("tactile")}
        if not touch and comp.name != "best_vs_worst" and True in tac:
            why.append("the body has no touch sensors")
        if why:
            untested[comp.name] = "; ".join(why)
            continue

        def adapt(level: Level) -> Level:
            f = dict(level.filters)
            if n_limbs == 1 and f.get("ann") == "multi":
                f["ann"] = "single"
            if not touch:
                f["tactile"] = False
            return Level(level.label, f)

        a, b = adapt(comp.level_a), adapt(comp.level_b)
        if a.filters == b.filters:
            untested[comp.name] = "its two levels are one configuration on this body"
            continue
        letter = comp.description.split(" ", 1)[0]
        body = [w for w, on in (("one limb", n_limbs == 1), ("no touch sensors", not touch)) if on]
        desc = (f"{letter} {a.label} ({configuration_words(a)}) vs {b.label} "
                f"({configuration_words(b)}), as this body ({', '.join(body)}) has them")
        out.append(Comparison(comp.name, a, b, desc))
    return tuple(out), untested


def form_name(comparison: str, form: str) -> str:
    """A comparison's name within a map form: ``<name>_<form>``; the linear map keeps the name
    (so a study of one form reads as before)."""
    return comparison if form == "linear" else f"{comparison}_{form}"


def form_comparison_name(form: str, configuration: str) -> str:
    """The name of the comparison of a map form against the linear map in one configuration
    (``map_<form>_<configuration>``, e.g. ``map_tanh_fb1-tac1-multi``)."""
    return f"map_{form}_{configuration}"


def is_form_comparison(comp: Comparison) -> bool:
    """Whether a comparison tests the map's form (built by ``map_comparisons``)."""
    return comp.name.startswith("map_")


def map_comparisons(comparisons: tuple[Comparison, ...], forms: Sequence[str]
                    ) -> tuple[Comparison, ...]:
    """The comparisons of a study whose maps come in more than one form (``forms``:
    ``linear`` and nonlinear activations): each comparison within each form (a nonlinear
    form's named ``<name>_<form>``, the linear ones keep their names), then the map's form as
    a factor: each nonlinear form against the linear map in every configuration the
    comparisons draw on (``form_comparison_name``). One form: ``comparisons`` as given.
    """
    forms = list(dict.fromkeys(forms))
    if len(forms) < 2:
        return comparisons
    out: list[Comparison] = []

    def within(level: Level, form: str) -> Level:
        return Level(level.label, {**level.filters, "activation": form})

    for form in forms:
        for comp in comparisons:
            name = form_name(comp.name, form)
            desc = comp.description + ("" if form == "linear" else f"; {form} map")
            out.append(Comparison(name, within(comp.level_a, form), within(comp.level_b, form),
                                  desc))
    confs = list(dict.fromkeys(
        tuple(sorted(level.filters.items())) for comp in comparisons
        for level in (comp.level_a, comp.level_b)))
    for form in (f for f in forms if f != "linear"):
        for conf in confs:
            f = dict(conf)
            label = Configuration(f["feedback"], f["tactile"], f["ann"]).name
            out.append(Comparison(
                form_comparison_name(form, label), Level(f"{form} map", {**f, "activation": form}),
                Level("linear map", {**f, "activation": "linear"}),
                f"(map) {form} vs linear map; {configuration_words(Level('', f))}"))
    return tuple(out)


def policy_comparisons(comparisons: tuple[Comparison, ...], policies: Sequence[str]
                       ) -> tuple[Comparison, ...]:
    """The comparisons of a study whose configurations come with more than one data policy
    (``policies``: ``keep_all`` and others): each comparison within each policy (another
    policy's named ``<name>_<policy>``, ``keep_all``'s keep their names), so no comparison
    pools the policies; then each other policy against ``keep_all`` in every configuration
    the comparisons draw on (``data_<policy>_<configuration>``). One policy: as given."""
    policies = list(dict.fromkeys(policies))
    if len(policies) < 2:
        return comparisons
    out: list[Comparison] = []
    for policy in policies:
        for comp in comparisons:
            name = comp.name if policy == "keep_all" else f"{comp.name}_{policy}"
            desc = comp.description + ("" if policy == "keep_all" else f"; {policy} data")
            out.append(Comparison(
                name, Level(comp.level_a.label, {**comp.level_a.filters, "data": policy}),
                Level(comp.level_b.label, {**comp.level_b.filters, "data": policy}), desc))
    confs = list(dict.fromkeys(
        tuple(sorted(level.filters.items())) for comp in comparisons
        for level in (comp.level_a, comp.level_b)))
    for policy in (p for p in policies if p != "keep_all"):
        for conf in confs:
            f = dict(conf)
            label = Configuration(f["feedback"], f["tactile"], f["ann"],
                                  f.get("activation", "linear")).name
            out.append(Comparison(
                f"data_{policy}_{label}", Level(f"{policy} data", {**f, "data": policy}),
                Level("keep_all data", {**f, "data": "keep_all"}),
                f"(data) {policy} vs keep_all; {configuration_words(Level('', f))}"))
    return tuple(out)


def comparison_by_name(name: str, comparisons: tuple[Comparison, ...] = COMPARISONS
                       ) -> Comparison:
    """Look a comparison up by name so callers can pass either the name or the object."""
    for comp in comparisons:
        if comp.name == name:
            return comp
    raise KeyError(f"unknown comparison {name!r}; known: {[c.name for c in comparisons]}")


def as_comparison(comparison: Comparison | str) -> Comparison:
    """Accept a Comparison or its name."""
    return comparison if isinstance(comparison, Comparison) else comparison_by_name(comparison)


def select_level(df: pl.DataFrame, level: Level) -> pl.DataFrame:
    """Rows of ``df`` matching every column value of the level's filter."""
    expr = pl.lit(True)
    for col, value in level.filters.items():
        expr = expr & (pl.col(col) == value)
    return df.filter(expr)


def level_frames(
    df: pl.DataFrame, comp: Comparison, column: str = "level"
) -> tuple[pl.DataFrame, pl.DataFrame]:
    """The rows of each level, with the level's label in ``column`` (for plots and tables)."""
    a, b = (
        select_level(df, level).with_columns(pl.lit(level.label).alias(column))
        for level in (comp.level_a, comp.level_b)
    )
    return a, b


def case_sort_key(case: str) -> tuple[int, str]:
    """Sort cases in the canonical order, unknown cases last and alphabetically."""
    return (CASE_ORDER.index(case), "") if case in CASE_ORDER else (len(CASE_ORDER), case)


def ordered_cases(cases: Iterable[str]) -> list[str]:
    """Distinct cases in canonical order."""
    return sorted(set(cases), key=case_sort_key)


def curriculum_cases(forward: pl.DataFrame, task: str, curriculum: str) -> list[str]:
    """Cases of one curriculum in the order they were learnt (by ``stage``)."""
    rows = (
        forward.filter((pl.col("task") == task) & (pl.col("curriculum") == curriculum))
        .group_by("case")
        .agg(pl.col("stage").min())
        .sort("stage", "case")
    )
    return rows["case"].to_list()


def final_forward(forward: pl.DataFrame) -> pl.DataFrame:
    """Per configuration, seed and case, the row with that case's highest refinement.

    This is the error at the end of a case's forward learning ('forward_final'). A case a
    curriculum repeats (the injury control's floor) counts at its last stage.
    """
    keys = [*config_cols(forward, CONFIG_COLS), "seed", "case"]
    last = forward.filter(pl.col("stage") == pl.col("stage").max().over(keys))
    return last.filter(pl.col("refinement") == pl.col("refinement").max().over(keys))


def stars(p: float) -> str:
    """Significance stars with inclusive edges: '**' p <= 0.01, '*' p <= 0.05, else ''."""
    if p is None or not math.isfinite(p):
        return ""
    if p <= 0.01:
        return "**"
    if p <= 0.05:
        return "*"
    return ""


def star_label(p: float, not_significant: str = "n.s.") -> str:
    """Figure annotation: stars, ``not_significant`` for a finite p > 0.05, '' when untested."""
    if p is None or not math.isfinite(p):
        return ""
    return stars(p) or not_significant


def star_labels(
    anova: pl.DataFrame,
    comparison: Comparison | str,
    task: str,
    curriculum: str,
    metric: str = "backward",
    not_significant: str = "n.s.",
) -> dict[str, str]:
    """Case -> annotation for one comparison's figure, read from an ``anova_table``."""
    comp = as_comparison(comparison)
    rows = anova.filter(
        (pl.col("metric") == metric)
        & (pl.col("task") == task)
        & (pl.col("curriculum") == curriculum)
        & (pl.col("comparison") == comp.name)
    )
    return {
        row["case"]: star_label(row["p"], not_significant) for row in rows.iter_rows(named=True)
    }


def _finite(values: pl.Series) -> np.ndarray:
    """Finite values only: a null or NaN RMSE carries no error to compare."""
    arr = values.cast(pl.Float64).drop_nulls().to_numpy()
    return arr[np.isfinite(arr)]


def _sd(x: np.ndarray) -> float:
    return float(np.std(x, ddof=1)) if x.size >= 2 else math.nan


def oneway_anova(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """F and p of a classic (equal-variance) one-way ANOVA; NaN for degenerate groups.

    Degenerate: either group has fewer than 2 values, or both have zero variance (F undefined
    or infinite, which would otherwise be reported as a spurious p = 0).
    """
    # statsmodels takes a second to import (scipy.stats with it): imported here, where a test
    # is run, so the figures and the summary, which only read this module's comparisons, skip it
    from statsmodels.stats.oneway import anova_oneway

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return math.nan, math.nan
    res = anova_oneway([a, b], use_var="equal", welch_correction=False)
    return float(res.statistic), float(res.pvalue)


def _metric_frames(forward: pl.DataFrame, backward: pl.DataFrame) -> dict[str, pl.DataFrame]:
    return {"backward": backward, "forward_final": final_forward(forward)}


def _tests_for(metric: str, df: pl.DataFrame, comp: Comparison) -> list[dict[str, object]]:
    """Rows for one metric and comparison; cells where a level has no data are skipped."""
    da = select_level(df, comp.level_a)
    db = select_level(df, comp.level_b)
    if da.is_empty() or db.is_empty():
        return []
    keys = ("task", "curriculum", "case")
    cells_a = {k: g["rmse_rad"] for k, g in da.group_by(keys)}
    cells_b = {k: g["rmse_rad"] for k, g in db.group_by(keys)}
    rows = []
    for key in cells_a.keys() & cells_b.keys():
        a, b = _finite(cells_a[key]), _finite(cells_b[key])
        f_stat, p = oneway_anova(a, b)
        task, curriculum, case = key
        rows.append(
            {
                "metric": metric,
                "task": task,
                "curriculum": curriculum,
                "case": case,
                "comparison": comp.name,
                "level_a": comp.level_a.label,
                "level_b": comp.level_b.label,
                "mean_a": float(a.mean()) if a.size else math.nan,
                "mean_b": float(b.mean()) if b.size else math.nan,
                "sd_a": _sd(a),
                "sd_b": _sd(b),
                "n_a": int(a.size),
                "n_b": int(b.size),
                "F": f_stat,
                "p": p,
                "stars": stars(p),
            }
        )
    return rows


def anova_table(forward: pl.DataFrame, backward: pl.DataFrame,
                comparisons: tuple[Comparison, ...] = COMPARISONS) -> pl.DataFrame:
    """Every comparison's one-way ANOVA per metric, task, curriculum and case (radians);
    ``comparisons``: the body's (``body_comparisons``), the quadruped's by default.

    'backward' tests the frozen final model's RMSE; 'forward_final' the RMSE after each case's
    last refinement. Rows are ordered by metric, task, curriculum, comparison, case.
    """
    rows: list[dict[str, object]] = []
    for metric, df in _metric_frames(forward, backward).items():
        for comp in comparisons:
            rows.extend(_tests_for(metric, df, comp))
    if not rows:
        return pl.DataFrame(schema=ANOVA_SCHEMA)
    comp_rank = {c.name: i for i, c in enumerate(comparisons)}
    rows.sort(
        key=lambda r: (
            METRICS.index(str(r["metric"])),
            r["task"],
            r["curriculum"],
            comp_rank[str(r["comparison"])],
            case_sort_key(str(r["case"])),
        )
    )
    return pl.DataFrame(rows, schema=ANOVA_SCHEMA)
