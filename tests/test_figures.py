"""Figures: files written atomically, labels, case titles in curriculum order, stars."""

from __future__ import annotations

import gc
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import polars as pl
import pytest

from g2p.analysis.figures import Y_LABEL, all_figures, backward_figure, forward_figure
from g2p.analysis.stats import anova_table

CURRICULA = {"E2H": ("air", "floor", "light", "heavy"), "H2E": ("heavy", "light", "floor", "air")}
CONFIGS = [
    (fb, tac, ann) for fb in (True, False) for tac in (True, False) for ann in ("single", "multi")
]


def _rmse(fb: bool, tac: bool, ann: str) -> float:
    return 0.10 - 0.04 * fb - 0.02 * (ann == "multi") - 0.01 * tac


def make_tables(seeds: int = 4, refinements: int = 2) -> tuple[pl.DataFrame, pl.DataFrame]:
    rng = np.random.default_rng(0)
    fwd, bwd = [], []
    for curriculum, cases in CURRICULA.items():
        for fb, tac, ann in CONFIGS:
            cfg = dict(curriculum=curriculum, task="p2p", feedback=fb, tactile=tac, ann=ann)
            for seed in range(seeds):
                for stage, case in enumerate(cases):
                    base = _rmse(fb, tac, ann)
                    bwd.append(dict(cfg, seed=seed, case=case, rmse_rad=base + rng.normal(0, 3e-3)))
                    for ref in range(0 if stage else 1, refinements + 1):
                        err = base * (1 + 1 / (ref + 1)) + rng.normal(0, 3e-3)
                        fwd.append(
                            dict(
                                cfg, seed=seed, stage=stage, case=case, refinement=ref, rmse_rad=err
                            )
                        )
    return pl.DataFrame(fwd), pl.DataFrame(bwd)


@pytest.fixture(scope="module")
def tables() -> tuple[pl.DataFrame, pl.DataFrame, pl.DataFrame]:
    forward, backward = make_tables()
    return forward, backward, anova_table(forward, backward)


def test_forward_figure_files_labels_and_case_order(tables, tmp_path: Path) -> None:
    forward, _, _ = tables
    stem = tmp_path / "sub" / "p2p_H2E_forward_feedback"
    fig = forward_figure(forward, "feedback", "p2p", "H2E", stem)
    png, svg = stem.with_name(stem.name + ".png"), stem.with_name(stem.name + ".svg")
    assert png.stat().st_size > 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert svg.stat().st_size > 0 and b"<svg" in svg.read_bytes()
    assert sorted(p.name for p in png.parent.iterdir()) == [png.name, svg.name]  # no temp left
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == ["heavy", "light", "floor", "air"]
    assert axes[0].get_ylabel() == Y_LABEL
    assert all(ax.get_xlabel() == "refinement" for ax in axes)
    legend = axes[0].get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["feedback on", "feedback off"]
    # Mean lines are drawn in degrees: feedback off's mean at refinement 2 is about 5.7 deg.
    ys = np.concatenate([line.get_ydata() for line in axes[0].get_lines()])
    assert ys.max() > 3.0


def test_forward_figure_e2h_order(tables, tmp_path: Path) -> None:
    forward, _, _ = tables
    fig = forward_figure(forward, "ann", "p2p", "E2H", tmp_path / "f")
    assert [ax.get_title() for ax in fig.axes] == ["air", "floor", "light", "heavy"]


def test_backward_figure_labels_and_stars(tables, tmp_path: Path) -> None:
    _, backward, anova = tables
    stem = tmp_path / "p2p_E2H_backward_best_vs_worst"
    fig = backward_figure(backward, anova, "best_vs_worst", "p2p", "E2H", stem)
    assert stem.with_name(stem.name + ".png").stat().st_size > 0
    assert stem.with_name(stem.name + ".svg").stat().st_size > 0
    (ax,) = fig.axes
    assert ax.get_xlabel() == "case"
    assert ax.get_ylabel() == Y_LABEL
    assert [t.get_text() for t in ax.get_xticklabels()] == ["air", "floor", "light", "heavy"]
    assert [t.get_text() for t in ax.texts] == ["**"] * 4
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["best", "worst"]


def test_backward_figure_not_significant_label(tmp_path: Path) -> None:
    forward, backward = make_tables()
    rng = np.random.default_rng(5)
    backward = backward.with_columns(pl.Series("rmse_rad", rng.normal(0.05, 0.01, backward.height)))
    anova = anova_table(forward, backward)
    fig = backward_figure(backward, anova, "tactile", "p2p", "E2H", tmp_path / "b")
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert len(labels) == 4 and set(labels) <= {"n.s.", "*", "**"}
    assert "n.s." in labels


def test_missing_level_raises(tables, tmp_path: Path) -> None:
    forward, _, _ = tables
    with pytest.raises(ValueError):
        forward_figure(forward, "hybrid_vs_multi", "p2p", "E2H", tmp_path / "x")


def test_all_figures_names_and_no_pyplot_figures(tables, tmp_path: Path) -> None:
    forward, backward, anova = tables
    before = plt.get_fignums()
    paths = all_figures(forward, backward, anova, tmp_path)
    assert plt.get_fignums() == before  # nothing left open in pyplot
    gc.collect()
    # 2 curricula x 4 comparisons (no hybrid data) x forward/backward x png/svg
    assert len(paths) == 2 * 4 * 2 * 2
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
    names = {p.name for p in paths}
    assert "p2p_E2H_forward_feedback.png" in names
    assert "p2p_H2E_backward_best_vs_worst.svg" in names
    assert not any("hybrid" in n for n in names)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


def test_save_figure_lays_out_once_for_both_formats(monkeypatch, tmp_path: Path) -> None:
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    from g2p.analysis.figures import FORMATS, _new_figure, save_figure

    calls = []
    execute = ConstrainedLayoutEngine.execute
    monkeypatch.setattr(ConstrainedLayoutEngine, "execute",
                        lambda self, fig: calls.append(fig) or execute(self, fig))
    fig = _new_figure(3, 2)
    fig.subplots().set_title("a title the layout makes room for")
    written = save_figure(fig, tmp_path / "one")
    assert [p.suffix for p in written] == [f".{f}" for f in FORMATS]
    assert all(p.stat().st_size > 0 for p in written)
    assert len(calls) == 1, f"laid out {len(calls)} times for {len(FORMATS)} formats"
    assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)  # left as it was


def test_titles_name_the_form_and_a_map_comparisons_configuration(tables, tmp_path: Path) -> None:
    from g2p.analysis.stats import COMPARISONS, map_comparisons

    forward, backward, _ = tables
    both = [pl.concat([t.with_columns(activation=pl.lit("linear")),
                       t.with_columns(activation=pl.lit("tanh"),
                                      rmse_rad=pl.col("rmse_rad") * 0.9)])
            for t in (forward, backward)]
    comps = {c.name: c for c in map_comparisons(COMPARISONS, ["linear", "tanh"])}
    anova = anova_table(*both, tuple(comps.values()))
    fig = backward_figure(both[1], anova, comps["map_tanh_fb1-tac0-single"], "p2p", "E2H",
                          tmp_path / "m")
    assert fig.axes[0].get_title() == ("p2p E2H: backward generalization, tanh map vs linear map "
                                       "(feedback on, tactile off, single ANN)")
    fig = forward_figure(both[0], comps["feedback_tanh"], "p2p", "E2H", tmp_path / "f")
    assert fig._suptitle.get_text() == ("p2p E2H: forward learning, feedback on vs feedback off "
                                        "(tanh map)")
    fig = backward_figure(both[1], anova, comps["feedback"], "p2p", "E2H", tmp_path / "b")
    assert fig.axes[0].get_title().endswith("feedback on vs feedback off")
