"""Forward-learning curves (paper Fig. 2) and backward-generalization box plots (Fig. 3).

Figures are built on ``matplotlib.figure.Figure`` with an Agg canvas, never through pyplot, so
no figure is registered globally: making dozens leaks nothing and needs no screen. Files are
written to a temporary name beside the target and then renamed, so a reader never sees a
half-written figure.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import matplotlib as mpl
import polars as pl
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from g2p.analysis.stats import (
    COMPARISONS,
    RAD_TO_DEG,
    Comparison,
    as_comparison,
    configuration_words,
    is_form_comparison,
    level_frames,
    ordered_cases,
    star_labels,
)
from g2p.analysis.tables import configuration_name
from g2p.config import Configuration
from g2p.io import atomic_write
from g2p.settings import Cyclical

Y_LABEL = "joint-angle RMSE (deg)"
FORMATS: tuple[str, ...] = ("png", "svg")


def _seaborn():
    """seaborn, for the figures drawn with it: it takes 1.6 s to import (scipy.stats and
    pandas with it), which the audit's figure, plain matplotlib, does not pay."""
    import seaborn

    return seaborn


def _palette(comp: Comparison) -> dict[str, tuple[float, float, float]]:
    """Fixed colours per level so every figure of a comparison reads the same way."""
    colours = _seaborn().color_palette("colorblind", 2)
    return {comp.level_a.label: colours[0], comp.level_b.label: colours[1]}


def _levels_frame(df: pl.DataFrame, comp: Comparison, task: str, curriculum: str) -> pl.DataFrame:
    """The comparison's two levels for one task and curriculum, labelled, in degrees."""
    df = df.filter((pl.col("task") == task) & (pl.col("curriculum") == curriculum))
    parts = level_frames(df, comp)
    if any(p.is_empty() for p in parts):
        return df.clear().with_columns(pl.lit("").alias("level"))
    return pl.concat(parts).with_columns((pl.col("rmse_rad") * RAD_TO_DEG).alias("rmse_deg"))


def has_levels(df: pl.DataFrame, comparison: Comparison | str, task: str, curriculum: str) -> bool:
    """Whether both levels of the comparison have rows for this task and curriculum."""
    return not _levels_frame(df, as_comparison(comparison), task, curriculum).is_empty()


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path_stem: str | Path) -> list[Path]:
    """Write ``path_stem``.png and .svg atomically (``io.atomic_write``).

    The layout is computed once, for the first format, and kept for the others: each
    ``savefig`` with a layout engine would draw the figure an extra time to lay it out.
    """
    stem = Path(path_stem)
    written = []
    engine = fig.get_layout_engine()
    try:
        for i, fmt in enumerate(FORMATS):
            target = stem.with_name(f"{stem.name}.{fmt}")

            def write(tmp: str, fmt: str = fmt) -> None:
                # Fixed SVG ids and no dates keep reruns byte-identical.
                with mpl.rc_context({"svg.hashsalt": "g2p"}):
                    metadata = {"Date": None} if fmt == "svg" else None
                    fig.savefig(tmp, format=fmt, dpi=150, metadata=metadata)

            atomic_write(target, write)
            written.append(target)
            if i == 0:
                fig.set_layout_engine("none")
    finally:
        fig.set_layout_engine(engine)
    return written


def _versus(comp: Comparison) -> str:
    """'a vs b' for a figure's title, with what the comparison holds fixed where the levels do
    not say it: the configuration of a map-form comparison, the form of a nonlinear one's."""
    pair = f"{comp.level_a.label} vs {comp.level_b.label}"
    if is_form_comparison(comp):
        return f"{pair} ({configuration_words(comp.level_a)})"
    form = comp.level_a.filters.get("activation", "linear")
    return pair if form == "linear" else f"{pair} ({form} map)"


def forward_figure(
    forward: pl.DataFrame,
    comparison: Comparison | str,
    task: str,
    curriculum: str,
    path_stem: str | Path,
) -> Figure:
    """Fig. 2: error vs refinement, one column per case in curriculum order, mean +- sd.

    Returns the (already saved, pyplot-free) Figure so callers and tests can inspect it.
    """
    comp = as_comparison(comparison)
    data = _levels_frame(forward, comp, task, curriculum)
    if data.is_empty():
        raise ValueError(f"{comp.name}: a level has no forward data for {task}/{curriculum}")
    # one panel per stage (a case a curriculum repeats gets a panel each time)
    stages = data.select("stage", "case").unique().sort("stage").rows()
    hue_order = [comp.level_a.label, comp.level_b.label]
    fig = _new_figure(3.0 * len(stages) + 1.0, 3.4)
    axes = fig.subplots(1, len(stages), sharey=True, squeeze=False)[0]
    for i, (ax, (stage, case)) in enumerate(zip(axes, stages, strict=True)):
        _seaborn().lineplot(
            data=data.filter(pl.col("stage") == stage).to_pandas(),
            x="refinement",
            y="rmse_deg",
            hue="level",
            hue_order=hue_order,
            palette=_palette(comp),
            estimator="mean",
            errorbar="sd",
            marker="o",
            ax=ax,
            legend=i == 0,
        )
        ax.set_title(case)
        ax.set_xlabel("refinement")
        ax.set_ylabel(Y_LABEL if i == 0 else "")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if axes[0].get_legend() is not None:
        axes[0].get_legend().set_title("")
    fig.suptitle(
        f"{task} {curriculum}: forward learning, {_versus(comp)}"
    )
    save_figure(fig, path_stem)
    return fig


def backward_figure(
    backward: pl.DataFrame,
    anova: pl.DataFrame,
    comparison: Comparison | str,
    task: str,
    curriculum: str,
    path_stem: str | Path,
) -> Figure:
    """Fig. 3: box plots of the frozen final model's error per case, ANOVA stars above.

    Cases are in canonical order (air, floor, light, heavy) so both curricula read alike.
    A finite p above 0.05 is marked 'n.s.'; a case without a test is left unmarked.
    """
    comp = as_comparison(comparison)
    data = _levels_frame(backward, comp, task, curriculum)
    if data.is_empty():
        raise ValueError(f"{comp.name}: a level has no backward data for {task}/{curriculum}")
    cases = ordered_cases(data["case"])
    labels = star_labels(anova, comp, task, curriculum, metric="backward")
    fig = _new_figure(1.6 * len(cases) + 2.5, 3.8)
    ax = fig.subplots()
    with warnings.catch_warnings():
        # seaborn 0.13 passes matplotlib 3.11's deprecated ``vert``; nothing for us to fix.
        warnings.filterwarnings("ignore", message=".*vert.*", category=DeprecationWarning)
        _seaborn().boxplot(
            data=data.to_pandas(),
            x="case",
            y="rmse_deg",
            hue="level",
            order=cases,
            hue_order=[comp.level_a.label, comp.level_b.label],
            palette=_palette(comp),
            ax=ax,
        )
    finite = data.filter(pl.col("rmse_deg").is_finite())
    tops = dict(finite.group_by("case").agg(pl.col("rmse_deg").max()).iter_rows())
    if tops:
        low, high = float(finite["rmse_deg"].min()), max(tops.values())
        pad = 0.04 * ((high - low) or abs(high) or 1.0)
        for x, case in enumerate(cases):
            if labels.get(case) and case in tops:
                ax.text(x, tops[case] + pad, labels[case], ha="center", va="bottom", fontsize=12)
        ax.set_ylim(top=high + 4 * pad)
    ax.set_xlabel("case")
    ax.set_ylabel(Y_LABEL)
    if ax.get_legend() is not None:
        ax.get_legend().set_title("")
    ax.set_title(f"{task} {curriculum}: backward generalization, {_versus(comp)}")
    save_figure(fig, path_stem)
    return fig


def _pairs(df: pl.DataFrame) -> list[tuple[str, str]]:
    return sorted(df.select("task", "curriculum").unique().iter_rows())


def _each_comparison(df: pl.DataFrame, kind: str, out_dir: str | Path,
                     draw: Callable[[Comparison, str, str, Path], object],
                     comparisons: tuple[Comparison, ...] = COMPARISONS) -> list[Path]:
    """``draw(comparison, task, curriculum, stem)`` for each task x curriculum x comparison
    whose two levels have rows in ``df``, stem ``{out_dir}/{task}_{curriculum}_{kind}_{name}``;
    returns every written file (PNG and SVG)."""
    written: list[Path] = []
    for task, curriculum in _pairs(df):
        for comp in comparisons:
            if has_levels(df, comp, task, curriculum):
                stem = Path(out_dir) / f"{task}_{curriculum}_{kind}_{comp.name}"
                draw(comp, task, curriculum, stem)
                written.extend(stem.with_name(f"{stem.name}.{f}") for f in FORMATS)
    return written


def forward_figures(forward: pl.DataFrame, out_dir: str | Path,
                    comparisons: tuple[Comparison, ...] = COMPARISONS) -> list[Path]:
    """Fig. 2 for each task x curriculum x comparison with data, from the forward table alone
    (so they are drawn while the backward tests still run): named
    ``{out_dir}/{task}_{curriculum}_forward_{comparison}``; returns every written file.
    ``comparisons``: the body's (``stats.body_comparisons``), the quadruped's by default."""
    return _each_comparison(forward, "forward", out_dir,
                            lambda comp, task, cur, stem: forward_figure(forward, comp, task,
                                                                         cur, stem),
                            comparisons)


def backward_figures(backward: pl.DataFrame, anova: pl.DataFrame, out_dir: str | Path,
                     comparisons: tuple[Comparison, ...] = COMPARISONS) -> list[Path]:
    """Fig. 3 for each task x curriculum x comparison with data, the ANOVA's stars above:
    named ``{out_dir}/{task}_{curriculum}_backward_{comparison}``; returns every written file."""
    return _each_comparison(backward, "backward", out_dir,
                            lambda comp, task, cur, stem: backward_figure(backward, anova, comp,
                                                                          task, cur, stem),
                            comparisons)


def all_figures(
    forward: pl.DataFrame,
    backward: pl.DataFrame,
    anova: pl.DataFrame,
    out_dir: str | Path,
) -> list[Path]:
    """Every forward and backward figure into one folder (the pipeline draws the two kinds in
    two jobs, into ``figures/forward`` and ``figures/backward``)."""
    return forward_figures(forward, out_dir) + backward_figures(backward, anova, out_dir)


def audit_figure(postures: pl.DataFrame, task_box: Cyclical, path: Path) -> Figure:
    """Settled postures (held activations) and babbling postures per case, over the task box.

    One column per case, one (thigh, shin) scatter with all four legs pooled, the cyclical task's
    joint box drawn: what the design pass had to make reachable. A body from an MJCF file
    (``task_box.joints``) shows its first two joints.
    """
    cases = list(dict.fromkeys(postures["case"].to_list()))
    fig = _new_figure(3.2 * len(cases), 3.4)
    axes = fig.subplots(1, len(cases), sharex=True, sharey=True, squeeze=False)[0]
    if task_box.joints is None:
        pattern_x, pattern_y, labels = "^q_.*_thigh$", "^q_.*_shin$", ("thigh", "shin")
        (t0, t1), (s0, s1) = task_box.thigh_range, task_box.shin_range
    else:
        names = list(task_box.joints)
        x, y = names[0], names[1] if len(names) > 1 else names[0]
        pattern_x, pattern_y, labels = f"q_{x}", f"q_{y}", (x, y)
        (t0, t1), (s0, s1) = task_box.joints[x].range, task_box.joints[y].range
    for ax, case in zip(axes, cases, strict=True):
        sub = postures.filter(pl.col("case") == case)
        for source, colour, size in (("babble", "0.7", 2), ("hold", "C3", 6)):
            part = sub.filter(pl.col("source") == source)
            th = part.select(pl.col(pattern_x)).to_numpy().ravel()
            sh = part.select(pl.col(pattern_y)).to_numpy().ravel()
            ax.scatter(th, sh, s=size, c=colour, label=source, linewidths=0)
        ax.add_patch(mpl.patches.Rectangle((t0, s0), t1 - t0, s1 - s0, fill=False, ec="k"))
        ax.set_title(case)
        ax.set_xlabel(f"{labels[0]} angle (rad)")
    axes[0].set_ylabel(f"{labels[1]} angle (rad)")
    axes[0].legend(loc="lower left", fontsize=7, markerscale=2)
    path = Path(path)
    save_figure(fig, path.with_suffix(""))
    return fig


def injury_forward_figure(forward: pl.DataFrame, task: str, curricula: tuple[str, str],
                          onset: int, path_stem: str | Path) -> Figure:
    """Forward curves of the injury curriculum and its control, one panel per configuration:
    every attempt in curriculum order (median over seeds, interquartile band), stage borders,
    and the injury's onset marked.
    """
    df = forward.filter((pl.col("task") == task) & pl.col("curriculum").is_in(list(curricula)))
    if df.is_empty():
        raise ValueError(f"no forward rows of {list(curricula)} for task {task!r}")
    df = df.with_columns(
        configuration=configuration_name(df), rmse_deg=pl.col("rmse_rad") * RAD_TO_DEG)
    # attempt index along the curriculum: stages in order, refinements within a stage
    steps = df.select("stage", "refinement").unique().sort("stage", "refinement").with_row_index(
        "attempt")
    df = df.join(steps, on=["stage", "refinement"])
    stats = (df.group_by("curriculum", "configuration", "attempt", "stage")
             .agg(pl.col("rmse_deg").median().alias("median"),
                  pl.col("rmse_deg").quantile(0.25).alias("q1"),
                  pl.col("rmse_deg").quantile(0.75).alias("q3"))
             .sort("curriculum", "configuration", "attempt"))
    confs = sorted(stats["configuration"].unique())
    ncol = min(len(confs), 5)
    nrow = -(-len(confs) // ncol)
    fig = _new_figure(3.2 * ncol + 0.5, 2.8 * nrow + 0.6)
    axes = fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False).ravel()
    colours = dict(zip(curricula, _seaborn().color_palette("colorblind", 2), strict=True))
    first = steps.group_by("stage").agg(pl.col("attempt").min()).sort("stage")
    starts = dict(first.iter_rows())
    labels = {s: c for s, c in df.filter(pl.col("curriculum") == curricula[0])
              .select("stage", "case").unique().iter_rows()}
    for ax, conf in zip(axes, confs, strict=False):
        for cur in curricula:
            g = stats.filter((pl.col("curriculum") == cur) & (pl.col("configuration") == conf))
            for _, part in g.group_by("stage", maintain_order=True):  # no line across stages
                ax.plot(part["attempt"], part["median"], marker=".", color=colours[cur],
                        label=cur if part["stage"][0] == 0 else None)
                ax.fill_between(part["attempt"], part["q1"], part["q3"], color=colours[cur],
                                alpha=0.2, linewidth=0)
        for stage, x in starts.items():
            if stage == onset:
                ax.axvline(x - 0.5, color="crimson", linestyle="--", linewidth=1.2)
            elif stage > 0:
                ax.axvline(x - 0.5, color="0.6", linewidth=0.6)
            ax.text(x, 1.0, labels.get(stage, ""), transform=ax.get_xaxis_transform(),
                    fontsize=7, va="bottom")
        ax.set_title(conf, fontsize=9, pad=12)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in axes[len(confs):]:
        ax.set_visible(False)
    for ax in axes[::ncol]:
        ax.set_ylabel(Y_LABEL)
    for ax in axes[-ncol:]:
        ax.set_xlabel("attempt (stage by stage)")
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{task}: forward learning through injury (dashed: onset, stage {onset}); "
                 "median over seeds, interquartile band")
    save_figure(fig, path_stem)
    return fig


#: The line style of a data policy other than ``keep_all`` in the survival figure.
POLICY_STYLES: dict[str, str] = {"window": "-.", "decay": ":"}


def injury_survival_figure(survival: pl.DataFrame, task: str, path_stem: str | Path) -> Figure:
    """Attempts to recover from injury (``g2p.analysis.injury.survival``): per curriculum (rows) and
    post-onset stage (columns), the Kaplan-Meier fraction of seeds not yet back within the
    tolerance against the refinement, one step curve per configuration, censored seeds as
    ticks, the half marked. A nonlinear map's configuration (``fb1-tac1-multi-tanh``) is
    dashed, in the colour of the same configuration with the linear map; a data policy's
    (``fb1-tac1-multi-window``) in its own line style (``POLICY_STYLES``), that colour too.
    """
    df = survival.filter(pl.col("task") == task)
    if df.is_empty():
        raise ValueError(f"no survival rows for task {task!r}")
    df = df.with_columns(
        configuration=configuration_name(df))
    curricula = list(dict.fromkeys(df.sort("curriculum")["curriculum"]))
    panels = sorted(df["stage"].unique())
    confs = sorted(df["configuration"].unique())
    forms = {c: Configuration.parse(c) for c in confs}
    bases = sorted({Configuration(f.feedback, f.tactile, f.ann).name for f in forms.values()})
    palette = dict(zip(bases, _seaborn().color_palette(
        "tab10" if len(bases) <= 10 else "husl", len(bases)), strict=True))
    colours = {c: palette[Configuration(f.feedback, f.tactile, f.ann).name]
               for c, f in forms.items()}
    styles = {c: POLICY_STYLES.get(f.data, "-" if f.linear else "--") for c, f in forms.items()}
    fig = _new_figure(3.6 * len(panels) + 1.8, 2.8 * len(curricula) + 0.6)
    axes = fig.subplots(len(curricula), len(panels), sharex=True, sharey=True, squeeze=False)
    for i, cur in enumerate(curricula):
        for j, stage in enumerate(panels):
            ax = axes[i][j]
            sub = df.filter((pl.col("curriculum") == cur) & (pl.col("stage") == stage))
            for conf in confs:
                g = sub.filter(pl.col("configuration") == conf).sort("refinement")
                if g.is_empty():
                    continue
                t, s = g["refinement"].to_numpy(), g["survival"].to_numpy()
                # S is 1 before the first refinement; each step holds until the next one
                ax.step([t[0] - 0.5, *t, t[-1] + 0.5], [1.0, *s, s[-1]], where="post",
                        color=colours[conf], linestyle=styles[conf], linewidth=1.2,
                        label=conf if (i, j) == (0, 0) else None)
                cens = g.filter(pl.col("censored") > 0)
                ax.plot(cens["refinement"].to_numpy(), cens["survival"].to_numpy(), "|",
                        color=colours[conf], markersize=8)
            ax.axhline(0.5, color="0.6", linewidth=0.6, linestyle=":")
            case = sub["case"][0] if sub.height else ""
            ax.set_title(f"{cur}, stage {stage} ({case})", fontsize=9)
            ax.set_ylim(-0.03, 1.05)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in axes[:, 0]:
        ax.set_ylabel("fraction of seeds not recovered")
    for ax in axes[-1, :]:
        ax.set_xlabel("refinement")
    fig.legend(*axes[0][0].get_legend_handles_labels(), fontsize=7, loc="outside right center")
    fig.suptitle(f"{task}: attempts to recover (Kaplan-Meier over seeds; ticks: censored at "
                 "the stage's last refinement)")
    save_figure(fig, path_stem)
    return fig
