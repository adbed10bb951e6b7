"""ANOVA table: matches scipy, star edges, forward_final, skipped comparisons."""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest
from scipy.stats import f_oneway

from g2p.analysis.stats import (
    ANOVA_SCHEMA,
    COMPARISONS,
    anova_table,
    comparison_by_name,
    curriculum_cases,
    final_forward,
    oneway_anova,
    star_label,
    star_labels,
    stars,
)

CURRICULA = {"E2H": ("air", "floor", "light", "heavy"), "H2E": ("heavy", "light", "floor", "air")}
CONFIGS = [
    (fb, tac, ann) for fb in (True, False) for tac in (True, False) for ann in ("single", "multi")
] + [(True, True, "hybrid")]


def config_rmse(fb: bool, tac: bool, ann: str) -> float:
    """Mean RMSE (rad) per config: feedback and multi help, tactile helps a little."""
    return 0.10 - 0.03 * fb - 0.02 * (ann != "single") - 0.01 * tac


def make_backward(seeds: int = 5, rng_seed: int = 0, configs=CONFIGS) -> pl.DataFrame:
    rng = np.random.default_rng(rng_seed)
    rows = []
    for curriculum, cases in CURRICULA.items():
        for fb, tac, ann in configs:
            for seed in range(seeds):
                for case in cases:
                    rows.append(
                        dict(
                            curriculum=curriculum,
                            task="cyclical",
                            feedback=fb,
                            tactile=tac,
                            ann=ann,
                            seed=seed,
                            case=case,
                            rmse_rad=config_rmse(fb, tac, ann) + rng.normal(0, 0.004),
                        )
                    )
    return pl.DataFrame(rows, schema_overrides={"seed": pl.Int64})


def make_forward(
    seeds: int = 5, refinements: int = 3, rng_seed: int = 1, configs=CONFIGS
) -> pl.DataFrame:
    rng = np.random.default_rng(rng_seed)
    rows = []
    for curriculum, cases in CURRICULA.items():
        for fb, tac, ann in configs:
            for seed in range(seeds):
                for stage, case in enumerate(cases):
                    for ref in range(0 if stage else 1, refinements + 1):
                        rmse = config_rmse(fb, tac, ann) * (1 + 1.0 / (ref + 1))
                        rows.append(
                            dict(
                                curriculum=curriculum,
                                task="cyclical",
                                feedback=fb,
                                tactile=tac,
                                ann=ann,
                                seed=seed,
                                stage=stage,
                                case=case,
                                refinement=ref,
                                rmse_rad=rmse + rng.normal(0, 0.004),
                            )
                        )
    return pl.DataFrame(rows, schema_overrides={"seed": pl.Int64, "stage": pl.Int64})


@pytest.mark.parametrize(
    ("p", "expected"),
    [
        (0.0, "**"),
        (0.001, "**"),
        (0.01, "**"),
        (0.0100, "**"),
        (0.0101, "*"),
        (0.05, "*"),
        (0.051, ""),
        (0.5, ""),
        (math.nan, ""),
    ],
)
def test_stars_thresholds_inclusive(p: float, expected: str) -> None:
    assert stars(p) == expected


def test_star_label() -> None:
    assert star_label(0.001) == "**"
    assert star_label(0.2) == "n.s."
    assert star_label(math.nan) == ""


def test_oneway_anova_matches_scipy_with_and_without_difference() -> None:
    rng = np.random.default_rng(42)
    a = rng.normal(1.0, 0.1, 12)
    b_diff = rng.normal(1.3, 0.1, 12)
    b_same = rng.normal(1.0, 0.1, 12)
    for b in (b_diff, b_same):
        f_stat, p = oneway_anova(a, b)
        ref = f_oneway(a, b)
        assert f_stat == pytest.approx(ref.statistic, rel=1e-10)
        assert p == pytest.approx(ref.pvalue, rel=1e-8, abs=1e-300)
    assert oneway_anova(a, b_diff)[1] < 0.01
    assert oneway_anova(a, b_same)[1] > 0.05


def test_oneway_anova_degenerate_is_nan() -> None:
    assert all(math.isnan(v) for v in oneway_anova(np.array([1.0]), np.array([1.0, 2.0])))
    assert all(math.isnan(v) for v in oneway_anova(np.ones(4), np.ones(4) * 2))


def test_anova_table_schema_and_values_match_scipy() -> None:
    forward, backward = make_forward(), make_backward()
    table = anova_table(forward, backward)
    assert table.columns == list(ANOVA_SCHEMA)
    assert dict(table.schema) == ANOVA_SCHEMA
    # 2 metrics x 2 curricula x 4 cases x 5 comparisons
    assert table.height == 2 * 2 * 4 * len(COMPARISONS)

    row = table.filter(
        (pl.col("metric") == "backward")
        & (pl.col("curriculum") == "E2H")
        & (pl.col("case") == "heavy")
        & (pl.col("comparison") == "feedback")
    ).row(0, named=True)
    cell = backward.filter((pl.col("curriculum") == "E2H") & (pl.col("case") == "heavy"))
    a = cell.filter(pl.col("feedback") & ~pl.col("tactile") & (pl.col("ann") == "multi"))
    b = cell.filter(~pl.col("feedback") & ~pl.col("tactile") & (pl.col("ann") == "multi"))
    ref = f_oneway(a["rmse_rad"].to_numpy(), b["rmse_rad"].to_numpy())
    assert row["level_a"] == "feedback on" and row["level_b"] == "feedback off"
    assert row["F"] == pytest.approx(ref.statistic, rel=1e-10)
    assert row["p"] == pytest.approx(ref.pvalue, rel=1e-6, abs=1e-300)
    assert row["mean_a"] == pytest.approx(a["rmse_rad"].mean())
    assert row["sd_b"] == pytest.approx(np.std(b["rmse_rad"].to_numpy(), ddof=1))
    assert row["n_a"] == 5 and row["n_b"] == 5
    assert row["stars"] == "**"


def test_anova_table_no_difference_not_significant() -> None:
    rng = np.random.default_rng(3)
    backward = make_backward().with_columns(
        pl.Series("rmse_rad", rng.normal(0.05, 0.01, make_backward().height))
    )
    table = anova_table(make_forward().clear(), backward)
    assert set(table["metric"]) == {"backward"}
    for row in table.iter_rows(named=True):
        ref = f_oneway(*_groups(backward, row))
        assert row["F"] == pytest.approx(ref.statistic, rel=1e-9)
        assert row["p"] == pytest.approx(ref.pvalue, rel=1e-7)
    # Pure noise: most tests are not significant.
    assert (table["p"] > 0.05).mean() > 0.7


def _groups(df: pl.DataFrame, row: dict) -> tuple[np.ndarray, np.ndarray]:
    comp = comparison_by_name(row["comparison"])
    cell = df.filter((pl.col("curriculum") == row["curriculum"]) & (pl.col("case") == row["case"]))
    out = []
    for level in (comp.level_a, comp.level_b):
        sel = cell
        for k, v in level.filters.items():
            sel = sel.filter(pl.col(k) == v)
        out.append(sel["rmse_rad"].to_numpy())
    return out[0], out[1]


def test_forward_final_takes_last_refinement() -> None:
    forward = make_forward(refinements=3)
    # Mark the last refinement with a unique value so we can see it was chosen.
    forward = forward.with_columns(
        pl.when(pl.col("refinement") == 3).then(pl.lit(0.5)).otherwise("rmse_rad").alias("rmse_rad")
    )
    final = final_forward(forward)
    assert set(final["refinement"]) == {3}
    assert (final["rmse_rad"] == 0.5).all()
    n_cells = forward.select("curriculum", "feedback", "tactile", "ann", "seed", "case").unique()
    assert final.height == n_cells.height
    table = anova_table(forward, make_backward().clear())
    assert set(table["metric"]) == {"forward_final"}
    assert table["mean_a"].to_list() == pytest.approx([0.5] * table.height)


def test_forward_final_per_case_highest_refinement_differs() -> None:
    rows = [
        dict(curriculum="E2H", task="t", feedback=True, tactile=False, ann="multi", seed=0,
             stage=0, case="air", refinement=r, rmse_rad=float(r))
        for r in (1, 2, 3)
    ] + [
        dict(curriculum="E2H", task="t", feedback=True, tactile=False, ann="multi", seed=0,
             stage=1, case="floor", refinement=r, rmse_rad=10.0 + r)
        for r in (0, 1)
    ]  # fmt: skip
    final = final_forward(pl.DataFrame(rows)).sort("stage")
    assert final["refinement"].to_list() == [3, 1]
    assert final["rmse_rad"].to_list() == [3.0, 11.0]


def test_missing_level_skips_comparison() -> None:
    no_hybrid = [c for c in CONFIGS if c[2] != "hybrid"]
    no_single = [c for c in CONFIGS if c[2] != "single"]
    table = anova_table(make_forward(configs=no_hybrid), make_backward(configs=no_hybrid))
    assert "hybrid_vs_multi" not in set(table["comparison"])
    assert {"feedback", "ann", "tactile", "best_vs_worst"} <= set(table["comparison"])
    table = anova_table(make_forward(configs=no_single), make_backward(configs=no_single))
    assert set(table["comparison"]) == {"feedback", "tactile", "hybrid_vs_multi"}


def test_empty_inputs_give_empty_table_with_schema() -> None:
    table = anova_table(make_forward().clear(), make_backward().clear())
    assert table.is_empty() and dict(table.schema) == ANOVA_SCHEMA


def test_star_labels_and_curriculum_cases() -> None:
    forward, backward = make_forward(), make_backward()
    table = anova_table(forward, backward)
    labels = star_labels(table, "best_vs_worst", "cyclical", "E2H")
    assert set(labels) == {"air", "floor", "light", "heavy"}
    assert all(v == "**" for v in labels.values())
    assert curriculum_cases(forward, "cyclical", "H2E") == ["heavy", "light", "floor", "air"]


def test_comparisons_are_as_specified() -> None:
    by = {c.name: c for c in COMPARISONS}
    assert list(by) == ["feedback", "ann", "tactile", "best_vs_worst", "hybrid_vs_multi"]
    assert by["ann"].level_a.filters == {"feedback": True, "tactile": False, "ann": "multi"}
    assert by["tactile"].level_b.filters == {"feedback": False, "tactile": False, "ann": "multi"}
    assert (by["best_vs_worst"].level_a.label, by["best_vs_worst"].level_b.label) == (
        "best",
        "worst",
    )
