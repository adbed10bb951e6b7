"""Blocks of the studies past the paper: the body audit, other bodies, the replication on the
authors' robot, the injury study and the design passes' JSON lines."""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import polars as pl

from g2p import io
from g2p.config import curriculum_cases
from g2p.tools.docs.paper import named
from g2p.tools.docs.trees import BEST, DEG, TASKS, DocsError, Render, Tree, count_of, fmt, md_table

if TYPE_CHECKING:
    pass


# --- the body audit (g2p.analysis.audit) ---

def audit_table(trees: Sequence[Tree]) -> str:
    """The body audit of the study's cases (``audit/body.parquet``; the injured cases it also
    audits, for their leg's coverage, left out): mass, coverage, free postures, height."""
    from g2p.analysis.stats import case_sort_key

    a = trees[0].read("audit/body.parquet")
    if "injured_leg" in a.columns:
        a = a.filter(pl.col("injured_leg").is_null())
    rows = [[r["case"], fmt(r["total_mass_kg"]), fmt(r["static_coverage"]),
             fmt(r["babble_coverage"]), fmt(r["free_posture_fraction"]), fmt(r["stand_height_m"])]
            for r in sorted(a.iter_rows(named=True), key=lambda r: case_sort_key(r["case"]))]
    head = ["case", "total mass (kg)", "static coverage", "babble coverage", "free postures",
            "standing height (m)"]
    return "\n".join(md_table(head, rows))


# --- other bodies (an MJCF body's study) ---

#: An MJCF body's first case has no load: the quadruped's name for it (air) reads wrong there.
BODY_CASE_WORDS = {"air": "no load"}


def _body_cells(tree: Tree) -> pl.DataFrame:
    return (named(tree.read("tables/backward.parquet"))
            .group_by("task", "curriculum", "configuration", "feedback", "case")
            .agg((pl.col("rmse_rad").mean() * DEG).alias("g2p"),
                 (pl.col("lsq_rmse_rad").mean() * DEG).alias("lsq"),
                 pl.col("rmse_rel").mean().alias("rel")))


def body_table(trees: Sequence[Tree]) -> str:
    """An MJCF body's backward test per task, curriculum and configuration (feedback first):
    G2P / least-squares reference (deg, mean over seeds) and G2P's ``rmse_rel``."""
    from g2p.analysis.stats import ordered_cases

    g = _body_cells(trees[0])
    cases = ordered_cases(g["case"])
    rows = []
    for (task, cur, conf), grp in sorted(g.group_by("task", "curriculum", "configuration"),
                                         key=lambda x: (x[0][0], x[0][1], not x[1]["feedback"][0],
                                                        x[0][2])):
        c = {r["case"]: r for r in grp.iter_rows(named=True)}
        rows.append([f"{task}, {cur}, {conf}", *(
            f"{fmt(c[k]['g2p'], 1)} / {fmt(c[k]['lsq'], 1)} ({fmt(c[k]['rel'])})" if k in c
            else "n/a" for k in cases)])
    head = ["task, curriculum, configuration", *(BODY_CASE_WORDS.get(k, k) for k in cases)]
    return "\n".join(md_table(head, rows))


def lsq_within(trees: Sequence[Tree], margin: float = 0.10) -> str:
    """An inline value: the cells of every tree given where G2P's mean backward error is
    within ``margin`` of its least-squares reference's."""
    k = n = 0
    for tree in trees:
        cells = _body_cells(tree)
        ratio = (cells["g2p"] / cells["lsq"]).to_list()
        k += sum(abs(r - 1) <= margin for r in ratio)
        n += len(ratio)
    return count_of(k, n)


# --- the replication on the authors' robot (g2p.analysis.replication) ---

#: The authors' two configurations as the paper describes them.
AUTHORS_WORDS = {"fb1-tac1-multi": "best (fb, tactile, multi)",
                 "fb0-tac0-single": "worst (no fb, no tactile, single)"}


def _interval(r: Mapping) -> str:
    div = f", {r['n_diverged']} diverged" if r["n_diverged"] else ""
    return f"{fmt(r['median_deg'])} [{fmt(r['ci_low_deg'])}, {fmt(r['ci_high_deg'])}]{div}"


def replication_authors(trees: Sequence[Tree]) -> str:
    """The cells the authors report (E2H, best and worst): our median [95 % bootstrap
    interval] / theirs, and ours over theirs in percent (``tables/replication.parquet``)."""
    t = trees[0].read("tables/replication.parquet")
    named = t.filter(pl.col("authors_deg").is_not_null())
    if named.is_empty():
        return "_No cell of this tree has an authors' median._"
    cases = list(dict.fromkeys(t["case"].to_list()))
    rows = []
    groups = sorted(named.group_by("task", "configuration", maintain_order=True),
                    key=lambda x: (TASKS.index(x[0][0]) if x[0][0] in TASKS else len(TASKS),
                                   x[0][1] != BEST))
    for (task, conf), g in groups:
        c = {r["case"]: r for r in g.iter_rows(named=True)}
        rows.append([f"{task}, {AUTHORS_WORDS.get(conf, conf)}", *(
            f"{_interval(c[k])} / {fmt(c[k]['authors_deg'])}, {(c[k]['ratio'] - 1) * 100:+.0f}%"
            if k in c else "" for k in cases)])
    curricula = ", ".join(dict.fromkeys(named["curriculum"].to_list()))
    head = [f"{curricula}, median deg: ours [95 % CI] / theirs, verdict", *cases]
    return "\n".join(md_table(head, rows))


def replication_cells(trees: Sequence[Tree]) -> str:
    """Every cell of the tree: our median [95 % bootstrap interval], degrees."""
    t = trees[0].read("tables/replication.parquet")
    cases = list(dict.fromkeys(t["case"].to_list()))
    rows = []
    for (cur, task, conf), g in t.group_by("curriculum", "task", "configuration",
                                           maintain_order=True):
        c = {r["case"]: r for r in g.iter_rows(named=True)}
        rows.append([f"{cur}, {task}, {conf}", *(_interval(c[k]) if k in c else ""
                                                 for k in cases)])
    return "\n".join(md_table(["curriculum, task, configuration", *cases], rows))


def replication_within(trees: Sequence[Tree]) -> str:
    """An inline value: the authors' cells where our median is within the tolerance."""
    named = trees[0].read("tables/replication.parquet").filter(
        pl.col("authors_deg").is_not_null())
    return count_of(int((named["verdict"] == "within").sum()), named.height)


def replication_range(task: str, configuration: str = BEST) -> Render:
    """An inline value: the range of our medians over the authors' cells of one task and
    configuration (``3.00-4.04``)."""
    def render(trees: Sequence[Tree]) -> str:
        t = trees[0].read("tables/replication.parquet").filter(
            pl.col("authors_deg").is_not_null() & (pl.col("task") == task)
            & (pl.col("configuration") == configuration))
        return f"{fmt(t['median_deg'].min())}-{fmt(t['median_deg'].max())}"
    return render


def bridge_table(trees: Sequence[Tree]) -> str:
    """The bridge from the authors' robot to ours (``g2p bridge table``), its rows from the
    two configs as they are now."""
    from g2p.tools import bridge

    tree = trees[0]
    base, preset = tree.cfg(bridge.BASE), tree.cfg(bridge.PRESET)
    curriculum = io.read_meta(tree.path / "bridge.parquet").get("curriculum")
    return bridge.table(tree.read("bridge.parquet"), base, preset,
                        curriculum_cases(preset["curricula"].get(curriculum, ()))).rstrip("\n")


# --- the injury study (g2p.analysis.injury) ---

def injury_table(configuration: str) -> Render:
    """One configuration's attempts after the onset and the control's on the same stages:
    seeds recovered, the median refinement of recovery [interval], the seed's reference (its
    last floor attempt) and the stage's last attempt (deg), their paired ratio [90 % CI] and
    the TOST verdict (``injury/*.parquet``, the words of ``injury/summary.md``)."""
    def render(trees: Sequence[Tree]) -> str:
        from g2p.analysis import injury

        tree = trees[0]
        d = _plan(tree)

        def own(df: pl.DataFrame) -> pl.DataFrame:
            return named(df).filter(pl.col("configuration") == configuration)

        keys = ["curriculum", "task", "stage", "case"]
        med = {tuple(r[k] for k in keys): r for r in
               own(_survival_medians(tree)).iter_rows(named=True)}
        eq = own(tree.read("injury/equivalence.parquet"))
        rows = []
        for cur in (d.curriculum, d.control):
            for r in eq.filter(pl.col("curriculum") == cur).sort("task", "stage").iter_rows(
                    named=True):
                m = med.get(tuple(r[k] for k in keys))
                control = cur == d.control
                rows.append([
                    f"{r['task']}, control" if control else r["task"],
                    f"{r['case']} (stage {r['stage']})" if control else r["case"],
                    "n/a" if m is None else f"{m['n_recovered']}/{m['n']}",
                    "n/a" if m is None else injury.median_text(m),
                    fmt(r["baseline_mean_deg"]), fmt(r["mean_deg"]),
                    f"{fmt(r['ratio'])} [{fmt(r['ci_low'])}, {fmt(r['ci_high'])}]",
                    injury._equivalence_words(r, d.margin)])
        head = ["task", "case", "recovered",
                f"median refinement [{(1 - d.alpha) * 100:g} % CI]", "reference (deg)",
                "last (deg)", "ratio [90 % CI]", f"TOST ({d.margin * 100:g} %)"]
        return "\n".join(md_table(head, rows))
    return render


def _plan(tree: Tree):  # -> g2p.settings.InjuryPlan
    """The injury plan of the tree's config (once per tree)."""
    from g2p import settings

    def make():
        s = settings.from_config(tree.cfg())
        return settings.injury_plan(s.injury, s.curricula, s.cases)

    return tree.memo(("injury_plan",), make)


def _survival_medians(tree: Tree) -> pl.DataFrame:
    """``injury/survival.parquet``'s medians (once per tree: every injury block reads them)."""
    from g2p.analysis import injury

    return tree.memo(("survival_medians",), lambda: injury.survival_medians(
        tree.read("injury/survival.parquet")))


def _injured(tree: Tree, configurations: Sequence[str]) -> tuple[pl.DataFrame, pl.DataFrame]:
    """The injured stages' survival medians and equivalence rows of ``configurations``."""
    d = _plan(tree)

    def own(df: pl.DataFrame) -> pl.DataFrame:
        return named(df).filter(pl.col("configuration").is_in(list(configurations))
                                & (pl.col("curriculum") == d.curriculum))

    return own(_survival_medians(tree)), own(tree.read("injury/equivalence.parquet"))


def injury_recovered(configurations: Sequence[str]) -> Render:
    """Seed-stages back within the tolerance of the healthy reference, of all injured stages
    of ``configurations`` (both tasks, every injured case): ``k of n``."""
    def render(trees: Sequence[Tree]) -> str:
        med, _ = _injured(trees[0], configurations)
        return count_of(int(med["n_recovered"].sum()), int(med["n"].sum()))
    return render


def injury_ratio_range(configurations: Sequence[str]) -> Render:
    """The range of the injured stages' last attempt over the healthy reference (paired
    ratio of means), one decimal: ``lo-hi``."""
    def render(trees: Sequence[Tree]) -> str:
        _, eq = _injured(trees[0], configurations)
        return f"{eq['ratio'].min():.1f}-{eq['ratio'].max():.1f}"
    return render


# --- the design passes' JSON lines (g2p design maps) ---

#: Pass 4's eligibility (docs/design.md): a design run's mean training time, seconds.
MAX_TRAIN_S = 45.0


def maps_table(max_train_s: float | None = None) -> Render:
    """Pass 4's table: per map candidate, the worst and mean cell of the best configuration's
    mean backward error over the design seeds, its least-squares reference's mean, and the
    mean time a design run spent training (``not eligible`` past ``max_train_s``)."""
    def render(trees: Sequence[Tree]) -> str:
        path = trees[0].path
        try:
            runs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        except json.JSONDecodeError as e:
            raise DocsError(f"{path} is not JSON lines: {e}") from e
        by: dict[str, list[dict]] = defaultdict(list)
        for r in runs:
            by[r["candidate"]].append(r)
        rows = []
        for name, rs in sorted(by.items()):
            cells: dict[tuple, list[float]] = defaultdict(list)
            lsq: dict[tuple, list[float]] = defaultdict(list)
            for r in rs:
                for case, v in r["g2p_deg"].items():
                    cells[(r["task"], case)].append(v)
                for case, v in r["lsq_deg"].items():
                    lsq[(r["task"], case)].append(v)
            means = [statistics.mean(v) for v in cells.values()]
            train = statistics.mean(r["train_s"] for r in rs)
            note = (" (not eligible)" if max_train_s is not None and train > max_train_s
                    else "")
            rows.append([name, f"{max(means):.2f}", f"{statistics.mean(means):.2f}",
                         f"{statistics.mean(statistics.mean(v) for v in lsq.values()):.2f}",
                         f"{train:.1f}{note}"])
        head = ["candidate", "worst cell (deg)", "mean cell", "lsq mean", "training per run (s)"]
        return "\n".join(md_table(head, rows))
    return render
