"""Blocks of the paper's study: the headline table, the claims, and a study in two map forms."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import polars as pl

from g2p.tools.docs.trees import (
    BEST,
    DEG,
    DocsError,
    Render,
    Tree,
    count_of,
    fmt,
    md_table,
    task_names,
)

if TYPE_CHECKING:
    from g2p.analysis.summary import Claim


# --- the quadruped study: headline and claims (g2p.analysis.summary) ---

def _headline(tree: Tree) -> pl.DataFrame:
    from g2p.analysis.summary import headline_table

    return tree.memo(("headline",), lambda: headline_table(tree.read("tables/backward.parquet")))


def _authors(tree: Tree) -> Mapping[str, Mapping[str, float]]:
    return (tree.cfg().get("paper") or {}).get("authors_median_deg") or {}


def headline(trees: Sequence[Tree], full: bool = True) -> str:
    """The best and worst configurations' backward error per task, curriculum and case
    (``summary.headline_table``), then the authors' medians of the config: with ``full``
    mean ± sd (median) beside the least-squares reference's mean and ``rmse_rel``, else means."""
    from g2p.analysis.stats import ordered_cases

    tree = trees[0]
    table = _headline(tree)
    if table.is_empty():
        return "_No best or worst configuration in this tree._"
    cases = ordered_cases(table["case"])
    rows = []
    for (task, cur), g in table.group_by("task", "curriculum", maintain_order=True):
        cell = {(r["config"], r["case"]): r for r in g.iter_rows(named=True)}

        def add(label: str, config: str, text: Callable[[dict], str],
                task: str = task, cur: str = cur, cell: dict = cell) -> None:
            rows.append([f"{task}, {cur}", label,
                         *(text(cell[(config, c)]) if (config, c) in cell else "n/a"
                           for c in cases)])

        for config in ("best", "worst"):
            add(config, config, (lambda r: f"{fmt(r['mean_deg'])} ± {fmt(r['sd_deg'])} "
                                           f"({fmt(r['median_deg'])})") if full
                else (lambda r: fmt(r["mean_deg"])))
        if full:
            add("least-squares reference, mean", "best", lambda r: fmt(r["lsq_mean_deg"]))
            add("best, `rmse_rel` mean", "best", lambda r: fmt(r["mean_rel"], 3))
    authors = _authors(tree)
    for task in task_names(table):
        if task in authors:
            rows.append([task, "the authors' median (best, E2H)",
                         *(fmt(authors[task].get(c), 1) if c in authors[task] else ""
                           for c in cases)])
    return "\n".join(md_table(["task, curriculum", "config", *cases], rows))


def _best(tree: Tree) -> pl.DataFrame:
    return _headline(tree).filter(pl.col("config") == "best")


def best_max(trees: Sequence[Tree], column: str = "mean_deg") -> str:
    """The best configuration's largest cell (mean, or median with ``median_deg``)."""
    return fmt(_best(trees[0])[column].max())


def best_max_where(trees: Sequence[Tree]) -> str:
    """Where the best configuration's largest cell mean is (``cyclical H2E heavy``)."""
    b = _best(trees[0]).sort("mean_deg", descending=True, nulls_last=True)
    return "n/a" if b.is_empty() else " ".join(b.select("task", "curriculum", "case").row(0))


def headline_holds(trees: Sequence[Tree]) -> str:
    """The paper's headline in a word: ``holds`` when the best configuration's mean and
    median are below ``summary.HEADLINE_DEG`` in every cell, else ``does not hold``."""
    from g2p.analysis.summary import HEADLINE_DEG

    b = _best(trees[0])
    ok = b.height and bool(((b["mean_deg"] < HEADLINE_DEG)
                            & (b["median_deg"] < HEADLINE_DEG)).all())
    return "holds" if ok else "does not hold"


def best_below_worst(trees: Sequence[Tree]) -> str:
    """Cells (task, curriculum, case) where the best configuration's mean is below the
    worst's."""
    t = _headline(trees[0])
    keys = ["task", "curriculum", "case"]
    both = t.filter(pl.col("config") == "best").join(
        t.filter(pl.col("config") == "worst"), on=keys, suffix="_w")
    return count_of(int((both["mean_deg"] < both["mean_deg_w"]).sum()), both.height)


def below_authors(trees: Sequence[Tree]) -> str:
    """Cells where the best configuration's mean and median are below the authors' median."""
    authors = _authors(trees[0])
    rows = [r for r in _best(trees[0]).iter_rows(named=True)
            if r["case"] in (authors.get(r["task"]) or {})]
    k = sum(max(r["mean_deg"], r["median_deg"]) < authors[r["task"]][r["case"]] for r in rows)
    return count_of(k, len(rows))


def lsq_gap(trees: Sequence[Tree]) -> str:
    """The largest distance of the best configuration's mean from its least-squares
    reference's, over its cells (degrees)."""
    b = _best(trees[0])
    return fmt((b["mean_deg"] - b["lsq_mean_deg"]).abs().max())


def _claim_count(anova: pl.DataFrame, claim: Claim, task: str, form: str = "linear",
                 flip: bool = False) -> tuple[int, int]:
    """(cells that hold, cells tested) of one claim on one task, by ``summary.case_holds``."""
    from g2p.analysis.stats import form_name
    from g2p.analysis.summary import case_holds

    rows = anova.filter((pl.col("comparison") == form_name(claim.comparison, form))
                        & pl.col("metric").is_in(list(claim.metrics))
                        & (pl.col("task") == task))
    if claim.cases is not None:
        rows = rows.filter(pl.col("case").is_in(list(claim.cases)))
    records = list(rows.iter_rows(named=True))
    if flip:
        records = [{**r, "mean_a": r["mean_b"], "mean_b": r["mean_a"]} for r in records]
    return sum(case_holds(r) for r in records), len(records)


def _claim_label(claim: Claim) -> str:
    return f"({'abcdefgh'[claim.number - 1]}) {claim.title}"


def claims(trees: Sequence[Tree]) -> str:
    """Per claim of the paper (``summary.CLAIMS``) and task: in how many cells it holds (the
    claimed level has the lower mean and p <= 0.05; backward and final forward error); a
    second tree, when given, in a last column ("on our body")."""
    from g2p.analysis.summary import CLAIMS

    anovas = [t.read("tables/anova.parquet") for t in trees]
    tasks = task_names(anovas[0])
    head = ["claim", *tasks]
    if len(trees) > 1:
        head.append(f"on our body ({trees[1].spec.root}: {' and '.join(task_names(anovas[1]))})")
    rows = []
    for claim in CLAIMS:
        row = [_claim_label(claim), *(count_of(*_claim_count(anovas[0], claim, t)) for t in tasks)]
        if len(trees) > 1:
            row.append(" and ".join(count_of(*_claim_count(anovas[1], claim, t))
                                    for t in task_names(anovas[1])))
        rows.append(row)
    return "\n".join(md_table(head, rows))


def claim_value(number: int, task: str) -> Render:
    """An inline value: in how many cells claim ``number`` holds on ``task``."""
    def render(trees: Sequence[Tree]) -> str:
        from g2p.analysis.summary import CLAIMS

        claim = next(c for c in CLAIMS if c.number == number)
        return count_of(*_claim_count(trees[0].read("tables/anova.parquet"), claim, task))
    return render


# --- a study of two map forms (the nonlinear presets) ---

def _form(backward: pl.DataFrame) -> str:
    forms = sorted(set(backward["activation"].to_list()) - {"linear"}) \
        if "activation" in backward.columns else []
    if not forms:
        raise DocsError("its backward table has no nonlinear map (no `activation` other than "
                        "linear)")
    return forms[0]


def named(df: pl.DataFrame) -> pl.DataFrame:
    from g2p.analysis.tables import configuration_name

    return df.with_columns(configuration=configuration_name(df))


def claims_by_form(trees: Sequence[Tree]) -> str:
    """Per claim and task, the cells that hold with the linear map and with the nonlinear one
    (the comparisons within each form, ``stats.map_comparisons``)."""
    from g2p.analysis.summary import CLAIMS

    tree = trees[0]
    form, anova = _form(tree.read("tables/backward.parquet")), tree.read("tables/anova.parquet")
    tasks = task_names(anova)
    head = ["claim", *(f"{t}, {f}" for t in tasks for f in ("linear", form))]
    rows = [[_claim_label(c), *(count_of(*_claim_count(anova, c, t, f))
                                for t in tasks for f in ("linear", form))] for c in CLAIMS]
    return "\n".join(md_table(head, rows))


def form_by_configuration(trees: Sequence[Tree]) -> str:
    """Per configuration and task: the cells where the nonlinear map's error is significantly
    lower, and those where the linear map's is (backward and final forward)."""
    from g2p.analysis.stats import form_comparison_name
    from g2p.analysis.summary import Claim

    tree = trees[0]
    form, anova = _form(tree.read("tables/backward.parquet")), tree.read("tables/anova.parquet")
    tasks = task_names(anova)
    prefix = form_comparison_name(form, "")
    rows = []
    for name in sorted(n for n in set(anova["comparison"]) if n.startswith(prefix)):
        claim = Claim(0, "", name)
        cells = []
        for t in tasks:
            (k, n), (m, _) = (_claim_count(anova, claim, t, flip=flip) for flip in (False, True))
            cells.append(f"{k} / {m} of {n}")
        rows.append([name.removeprefix(prefix), *cells])
    head = ["configuration", *(f"{t}: {form} lower / linear lower" for t in tasks)]
    return "\n".join(md_table(head, rows))


def errors_by_form(trees: Sequence[Tree]) -> str:
    """Per configuration, task and map form, the backward error (deg): the mean over the
    curricula and cases of the per-cell means over seeds, and the worst cell."""
    tree = trees[0]
    bwd = tree.read("tables/backward.parquet")
    form = _form(bwd)
    conf = pl.format("fb{}-tac{}-{}", pl.col("feedback").cast(pl.Int8),
                     pl.col("tactile").cast(pl.Int8), pl.col("ann"))
    cells = (bwd.filter(pl.col("rmse_rad").is_finite()).with_columns(configuration=conf)
             .group_by("configuration", "activation", "task", "curriculum", "case")
             .agg((pl.col("rmse_rad").mean() * DEG).alias("deg"))
             .group_by("configuration", "activation", "task")
             .agg(pl.col("deg").mean().alias("mean"), pl.col("deg").max().alias("worst")))
    got = {(r["configuration"], r["activation"], r["task"]): r for r in cells.iter_rows(named=True)}
    tasks = task_names(bwd)
    rows = []
    for c in sorted(set(cells["configuration"])):
        rows.append([c, *(f"{fmt(got[k]['mean'])} ({fmt(got[k]['worst'])})" if k in got else "n/a"
                          for t in tasks for f in ("linear", form) for k in [(c, f, t)])])
    head = ["configuration", *(f"{t}: {f} mean (worst)" for t in tasks for f in ("linear", form))]
    return "\n".join(md_table(head, rows))


def best_by_form(trees: Sequence[Tree], configuration: str = BEST) -> str:
    """One configuration in both forms per task, curriculum and case: the mean backward error
    (deg) of each form beside its least-squares reference, the seeds, the one-way ANOVA's p of
    the form, and the learnable ceiling of each form's rows on the ceiling's seeds."""
    from g2p.analysis.stats import case_sort_key, form_comparison_name

    tree = trees[0]
    bwd = named(tree.read("tables/backward.parquet"))
    form = _form(bwd)
    ceil = named(tree.read("tables/ceiling.parquet"))
    anova = tree.read("tables/anova.parquet").filter(
        (pl.col("metric") == "backward")
        & (pl.col("comparison") == form_comparison_name(form, configuration)))
    keys = ["task", "curriculum", "case"]

    def means(df: pl.DataFrame, name: str, cols: Sequence[str]) -> dict[tuple, dict]:
        g = df.filter(pl.col("configuration") == name).group_by(keys).agg(
            pl.len().alias("n"), *((pl.col(c).filter(pl.col(c).is_finite()).mean() * DEG)
                                   .alias(c) for c in cols))
        return {tuple(r[k] for k in keys): r for r in g.iter_rows(named=True)}

    names = {"linear": configuration, form: f"{configuration}-{form}"}
    g2p = {f: means(bwd, n, ("rmse_rad", "lsq_rmse_rad")) for f, n in names.items()}
    top = {f: means(ceil, n, ("rmse_rad",)) for f, n in names.items()}
    p = {tuple(r[k] for k in keys): r["p"] for r in anova.iter_rows(named=True)}
    cells = sorted(set(g2p["linear"]) | set(g2p[form]),
                   key=lambda k: (k[0], k[1], case_sort_key(k[2])))

    def get(d: dict, k: tuple, col: str) -> float | None:
        return d[k][col] if k in d else None

    def n(d: dict, k: tuple) -> str:
        return str(d[k]["n"]) if k in d else "0"

    rows = []
    for k in cells:
        pk = p.get(k)
        rows.append([f"{k[0]}, {k[1]}", k[2], *(
            f"{fmt(get(g2p[f], k, 'rmse_rad'))} ({fmt(get(g2p[f], k, 'lsq_rmse_rad'))})"
            for f in names), "/".join(n(g2p[f], k) for f in names),
            "n/a" if pk is None or not math.isfinite(pk) else f"{pk:.2g}",
            " / ".join(fmt(get(top[f], k, "rmse_rad")) for f in names),
            "/".join(n(top[f], k) for f in names)])
    head = ["task, curriculum", "case", "linear (lsq)", f"{form} (lsq)", "seeds", "p (form)",
            f"ceiling of the linear / {form} rows", "ceiling seeds"]
    return "\n".join(md_table(head, rows))


def form_bound(task: str, form: str) -> Render:
    """An inline value: the cells of ``task`` and map ``form`` that the map's form binds
    (``tables/limits.parquet``, ``g2p.analysis.limits``), of all its cells."""
    def render(trees: Sequence[Tree]) -> str:
        lim = trees[0].read("tables/limits.parquet")
        of = pl.col("configuration").str.extract(r"-(tanh|logistic)$").fill_null("linear")
        cells = lim.filter((pl.col("task") == task) & (of == form))
        return count_of(int((cells["binds"] == "form").sum()), cells.height)
    return render
