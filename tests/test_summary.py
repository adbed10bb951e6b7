"""Summary: every number and verdict follows the input tables."""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest

from g2p.analysis.stats import anova_table
from g2p.analysis.summary import CLAIMS, headline_table, summary_markdown, verdict

DEG = math.pi / 180
CASES = ("air", "floor", "light", "heavy")
CONFIGS = [
    (fb, tac, ann) for fb in (True, False) for tac in (True, False) for ann in ("single", "multi")
]
SWING = 0.2  # rad: the synthetic task's RMS swing (rmse_rel = rmse_rad / SWING)
LSQ_FACTOR = 0.8  # the synthetic least-squares reference's error, relative to G2P's
META = {"date": "2030-01-02", "command": "snakemake all", "config_hash": "abc123", "commit": "f00d"}


def make_tables(
    best_deg: float = 3.0, worst_deg: float = 10.0, other_deg: float = 6.0, seeds: int = 6
) -> tuple[pl.DataFrame, pl.DataFrame]:
    """Best/worst/other configurations at fixed degree levels, tiny noise."""
    rng = np.random.default_rng(0)
    fwd, bwd = [], []
    for fb, tac, ann in CONFIGS:
        if (fb, tac, ann) == (True, True, "multi"):
            level = best_deg
        elif (fb, tac, ann) == (False, False, "single"):
            level = worst_deg
        else:
            level = other_deg - 1.0 * fb - 0.5 * (ann == "multi")
        cfg = dict(curriculum="E2H", task="cyclical", feedback=fb, tactile=tac, ann=ann)
        for seed in range(seeds):
            for stage, case in enumerate(CASES):
                noise = rng.normal(0, 0.02, 3)
                err = (level + noise[0]) * DEG
                bwd.append(dict(cfg, seed=seed, case=case, rmse_rad=err, rmse_rel=err / SWING,
                                lsq_rmse_rad=err * LSQ_FACTOR, lsq_rmse_rel=err * LSQ_FACTOR
                                / SWING))
                for ref in range(0 if stage else 1, 3):
                    err = (level * (1 + 0.5 / (ref + 1)) + noise[1 + ref % 2]) * DEG
                    fwd.append(
                        dict(cfg, seed=seed, stage=stage, case=case, refinement=ref, rmse_rad=err)
                    )
    return pl.DataFrame(fwd), pl.DataFrame(bwd)


def _summary(forward: pl.DataFrame, backward: pl.DataFrame) -> str:
    return summary_markdown(forward, backward, anova_table(forward, backward), META)


def _claim_line(text: str, number: int) -> str:
    (line,) = [ln for ln in text.splitlines() if ln.startswith(f"**Claim {number} ")]
    return line


def test_headline_table_values() -> None:
    _, backward = make_tables(best_deg=3.0, worst_deg=10.0)
    table = headline_table(backward)
    assert table.columns == ["task", "curriculum", "config", "case", "mean_deg", "sd_deg",
                             "median_deg", "mean_rel", "sd_rel", "median_rel", "lsq_mean_deg",
                             "lsq_median_deg", "n"]
    assert table.height == 2 * len(CASES)
    assert table["config"].to_list() == ["best"] * 4 + ["worst"] * 4
    assert table["case"].to_list()[:4] == list(CASES)
    best = table.filter(pl.col("config") == "best")
    assert best["mean_deg"].to_list() == pytest.approx([3.0] * 4, abs=0.05)
    assert best["median_deg"].to_list() == pytest.approx([3.0] * 4, abs=0.05)
    assert best["mean_rel"].to_list() == pytest.approx([3.0 * DEG / SWING] * 4, rel=0.02)
    assert best["lsq_mean_deg"].to_list() == pytest.approx([3.0 * LSQ_FACTOR] * 4, abs=0.05)
    assert (table["n"] == 6).all()
    assert (table["sd_deg"] > 0).all() and (table["sd_rel"] > 0).all()
    # the median is the median, not the mean: one far-off seed moves only the mean
    outlier = backward.with_columns(
        pl.when((pl.col("seed") == 0) & pl.col("feedback") & pl.col("tactile")
                & (pl.col("ann") == "multi"))
        .then(pl.col("rmse_rad") + 30 * DEG).otherwise("rmse_rad").alias("rmse_rad"))
    moved = headline_table(outlier).filter(pl.col("config") == "best")
    assert moved["mean_deg"].to_list() == pytest.approx([8.0] * 4, abs=0.05)
    assert moved["median_deg"].to_list() == pytest.approx([3.0] * 4, abs=0.05)


def test_summary_compares_with_authors_median() -> None:
    forward, backward = make_tables(best_deg=3.0)
    authors = {"cyclical": {"air": 3.5, "floor": 3.5, "light": 2.5, "heavy": 3.5}}
    text = summary_markdown(forward, backward, anova_table(forward, backward), META, authors)
    assert "Best median below the authors' median: 3 of 4 cases" in text
    assert "**Below the authors' median (best configuration, every case): no** — 3 of 4" in text
    authors["cyclical"]["light"] = 3.2
    text = summary_markdown(forward, backward, anova_table(forward, backward), META, authors)
    assert "every case): yes** — 4 of 4" in text
    assert "Below the authors' median" not in _summary(forward, backward)


def test_summary_headline_yes_with_best_3_deg() -> None:
    text = _summary(*make_tables(best_deg=3.0))
    for value in META.values():
        assert value in text
    assert "3.0" in text
    assert "10.0" in text  # worst
    assert "Paper's headline (best configuration below 4 deg in every case): yes**" in text
    assert "**yes** (max mean 3.0" in text


def test_summary_headline_no_when_best_shifted_to_6_deg() -> None:
    text = _summary(*make_tables(best_deg=6.0))
    assert "Paper's headline (best configuration below 4 deg in every case): no**" in text
    assert "**no** (max mean 6.0" in text
    assert "| air | best | 3.0" not in text


def test_claims_hold_when_data_says_so() -> None:
    text = _summary(*make_tables())
    # feedback on 5.0/4.5 vs off 6.0/5.5 deg, every case: holds (2 metrics x 4 cases).
    assert _claim_line(text, 1).split(" — ")[0].endswith(": holds**")
    assert _claim_line(text, 2).split(" — ")[0].endswith(": holds**")
    # tactile does nothing in the synthetic "other" configs: does not hold.
    assert _claim_line(text, 3).endswith(": does not hold**")
    assert _claim_line(text, 4).split(" — ")[0].endswith(": holds**")
    # No hybrid data: reported as not tested.
    assert "not tested (no data)" in _claim_line(text, 5)


def test_claims_follow_data_partly() -> None:
    forward, backward = make_tables()
    # Feedback no longer helps in the backward heavy case: claim 1 holds in 7 of 8 tests.
    fb_off_multi = ~pl.col("feedback") & ~pl.col("tactile") & (pl.col("ann") == "multi")
    fb_on_multi = pl.col("feedback") & ~pl.col("tactile") & (pl.col("ann") == "multi")
    heavy = pl.col("case") == "heavy"
    backward = backward.with_columns(
        pl.when(heavy & fb_on_multi)
        .then(pl.col("rmse_rad") + 2 * DEG)
        .otherwise("rmse_rad")
        .alias("rmse_rad")
    )
    assert not backward.filter(heavy & fb_off_multi).is_empty()
    text = _summary(forward, backward)
    line = _claim_line(text, 1)
    assert "partly (7 of 8 cases)" in line
    assert "cyclical/E2H/backward/air" in line and "cyclical/E2H/backward/heavy" not in line
    (detail,) = [ln for ln in text.splitlines() if ln.startswith("- cyclical / E2H / backward")
                 and "feedback on vs feedback off" in ln]  # fmt: skip
    assert "partly (3 of 4 cases)" in detail
    assert "heavy ✗" in detail and "air ✓" in detail


def test_tactile_claim_uses_only_air_and_heavy() -> None:
    forward, backward = make_tables()
    tactile_on = pl.col("tactile") & ~pl.col("feedback") & (pl.col("ann") == "multi")
    backward = backward.with_columns(
        pl.when(tactile_on).then(pl.col("rmse_rad") - 1 * DEG).otherwise("rmse_rad")
    )
    line = _claim_line(_summary(forward, backward), 3)
    assert line.split(" — ")[0].endswith(": holds**")
    text = _summary(forward, backward)
    detail = [ln for ln in text.splitlines() if ln.startswith("- ") and "tactile on vs" in ln]
    assert len(detail) == 1 and "floor" not in detail[0] and "light" not in detail[0]


def test_verdict_words() -> None:
    assert verdict(4, 4) == "holds"
    assert verdict(0, 4) == "does not hold"
    assert verdict(2, 4) == "partly (2 of 4 cases)"
    assert verdict(0, 0) == "not tested (no data)"
    assert [c.number for c in CLAIMS] == [1, 2, 3, 4, 5]


def test_summary_missing_meta_and_empty_tables() -> None:
    forward, backward = make_tables()
    text = summary_markdown(
        forward.clear(), backward.clear(), anova_table(forward.clear(), backward.clear()), {}
    )
    assert "unknown" in text
    assert "not tested" in text


def _two_forms(tanh_best_deg: float) -> tuple[pl.DataFrame, pl.DataFrame]:
    """The synthetic study in both map forms: the tanh map's best configuration at
    ``tanh_best_deg``, every other tanh configuration as its linear twin."""
    forward, backward = make_tables(best_deg=3.0)
    best = pl.col("feedback") & pl.col("tactile") & (pl.col("ann") == "multi")

    def tanh(df: pl.DataFrame) -> pl.DataFrame:
        shift = pl.when(best).then(pl.lit(tanh_best_deg / 3.0)).otherwise(pl.lit(1.0))
        return df.with_columns(pl.col("rmse_rad") * shift, activation=pl.lit("tanh"))

    def both(df: pl.DataFrame) -> pl.DataFrame:
        return pl.concat([df.with_columns(activation=pl.lit("linear")), tanh(df)],
                         how="diagonal_relaxed")

    return both(forward), both(backward)


def test_summary_of_two_map_forms_has_each_forms_claims_and_the_forms_factor() -> None:
    from g2p.analysis.stats import COMPARISONS, map_comparisons

    forward, backward = _two_forms(tanh_best_deg=2.0)
    comps = map_comparisons(COMPARISONS, ["linear", "tanh"])
    text = summary_markdown(forward, backward, anova_table(forward, backward, comps), META,
                            None, comps)
    assert "4 configurations" not in text and "16 configurations with backward" in text
    # each form's headline: the tanh map's best is at 2 deg, the linear's at 3
    assert "## Headline, linear map:" in text and "## Headline, tanh map:" in text
    tanh_part = text.split("## Headline, tanh map:")[1].split("## The paper's claims")[0]
    assert "| air | best | 2.0" in tanh_part and "| air | best | 3.0" not in tanh_part
    # each claim once per form
    for number in (1, 4):
        assert sum(ln.startswith(f"**Claim {number}, linear map ")
                   for ln in text.splitlines()) == 1
        assert sum(ln.startswith(f"**Claim {number}, tanh map ") for ln in text.splitlines()) == 1
    # the form as a factor: lower for tanh in every case of the best configuration, nowhere
    # else (the other configurations' tanh rows equal their linear ones)
    section = text.split("## The map's form")[1]
    (best,) = [ln for ln in section.splitlines() if "feedback on, tactile on, multi" in ln
               and ln.startswith("**")]
    assert "tanh map lower in 8 of 8 cases, linear map lower in 0**" in best
    (worst,) = [ln for ln in section.splitlines()
                if ln.startswith("**feedback off, tactile off, single ANN")]
    assert "lower in 0 of 8 cases, linear map lower in 0**" in worst
    # hybrid vs multi draws on a configuration the data lack
    assert "**feedback on, tactile on, hybrid ANN: not tested (no data)**" in section
    # a tanh map worse than the linear one is counted as such
    forward, backward = _two_forms(tanh_best_deg=4.0)
    text = summary_markdown(forward, backward, anova_table(forward, backward, comps), META,
                            None, comps)
    section = text.split("## The map's form")[1]
    (best,) = [ln for ln in section.splitlines() if "feedback on, tactile on, multi" in ln
               and ln.startswith("**")]
    assert "tanh map lower in 0 of 8 cases, linear map lower in 8**" in best


def test_summary_of_one_form_names_no_form() -> None:
    text = _summary(*make_tables())
    assert "## Headline: best vs worst" in text and "map" not in text.split("##")[2][:40]
    assert "## The map's form" not in text and "tanh" not in text
