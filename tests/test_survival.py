"""Attempts to recover from injury: the refinement budget of the injured stages, and the
recovery times as survival curves (Kaplan-Meier, Brookmeyer-Crowley interval of the median)."""

from __future__ import annotations

import copy

import numpy as np
import polars as pl
import pytest

from g2p import settings as settings_mod
from g2p.analysis import injury
from g2p.config import ConfigError, Configuration, load
from g2p.learning import curriculum as learn
from g2p.settings import validate

INJURY_FILES = ("config/config.yaml", "config/injury.yaml")


@pytest.fixture(scope="module")
def inj_cfg(config_path) -> dict:
    root = config_path.parents[1]
    return load(*(root / f for f in INJURY_FILES))


# --- the budget of the injured stages ------------------------------------------------------------

def test_preset_budget_is_the_injured_stages_and_the_controls_same_stages(inj_cfg, settings):
    s = settings_mod.from_config(inj_cfg)
    assert s.injury.refinements == 30 and s.learn.refinements == 6
    assert settings_mod.stage_refinements(s, "injury") == (6, 6, 30, 30)
    assert settings_mod.stage_refinements(s, "injury_control") == (6, 6, 30, 30)
    assert settings_mod.stage_refinements(s, "E2H") == (6, 6, 6, 6)  # another curriculum
    # the default study has no injury section: learn.refinements everywhere
    assert settings_mod.stage_refinements(settings, "E2H") == (6, 6, 6, 6)
    for absent in ({}, {"refinements": None}):
        c = copy.deepcopy(inj_cfg)
        c["injury"].pop("refinements")
        c["injury"].update(absent)
        s = settings_mod.from_config(validate(c))
        assert s.injury.refinements is None
        assert settings_mod.stage_refinements(s, "injury") == (6, 6, 6, 6)


@pytest.mark.parametrize("value", [-1, 2.5, "30", True, [30]])
def test_bad_budget_is_a_config_error_naming_its_key(inj_cfg, value):
    c = copy.deepcopy(inj_cfg)
    c["injury"]["refinements"] = value
    with pytest.raises(ConfigError, match=r"injury\.refinements"):
        validate(c)


def _tiny(inj_cfg: dict, budget: int | None) -> settings_mod.Settings:
    c = copy.deepcopy(inj_cfg)
    c["babble"]["duration_s"] = 2.0
    c["task"]["cyclical"]["duration_s"] = 1.0
    c["learn"]["refinements"] = 1
    c["ann"]["epochs_babble"] = 3
    c["ann"]["epochs_refine"] = 2
    c["injury"]["refinements"] = budget
    return settings_mod.from_config(validate(c))


@pytest.mark.parametrize("curriculum", ["injury", "injury_control"])
def test_a_longer_budget_only_appends_attempts(inj_cfg, curriculum):
    """Each training draws its stream by (seed, 'train', case, refinement): the onset stage of
    a budget of 3 begins with the attempts of a budget of 1, bit for bit (every record), and
    the stages before it are the same. The stage after it starts from a map refined 3 times,
    not once, so it is another stage: the prefix property holds for the onset stage only."""
    short, long = _tiny(inj_cfg, None), _tiny(inj_cfg, 3)
    assert settings_mod.stage_refinements(long, curriculum) == (1, 1, 3, 3)
    conf = Configuration(feedback=True, tactile=True, ann="multi")
    runs = [learn.run_curriculum(s, curriculum, "cyclical", conf, seed=2, backward_test=False)
            for s in (short, long)]
    by = [{k: [a for a in r.forward if a.stage == k] for k in range(4)} for r in runs]
    onset = 2
    for k in range(4):
        first = 0 if k else 1
        n_short, n_long = (1, 3) if k >= onset else (1, 1)
        assert [a.refinement for a in by[0][k]] == list(range(first, n_short + 2))
        assert [a.refinement for a in by[1][k]] == list(range(first, n_long + 2))
    for k in range(onset + 1):
        for a, b in zip(by[0][k], by[1][k], strict=False):
            assert (a.refinement, a.rmse_rad, a.rmse_rel) == (b.refinement, b.rmse_rad,
                                                              b.rmse_rel)
            for field in ("q", "act", "touch"):
                np.testing.assert_array_equal(getattr(a.trial, field), getattr(b.trial, field))
    # the longer onset stage did go on (new attempts), and the next stage starts elsewhere
    assert len(by[1][onset]) == len(by[0][onset]) + 2
    assert by[0][onset + 1][0].rmse_rad != by[1][onset + 1][0].rmse_rad


# --- survival: Kaplan-Meier, Brookmeyer-Crowley -------------------------------------------------

def test_median_and_interval_by_hand():
    """Nine seeds, follow-up to refinement 5: recovered at 1, 1, 2, 2, 3, 4, 4; censored at 3
    (a seed that left early) and at 5. z = 1.959964 (95 %).

    t   n at risk  d   S(t)                 Greenwood sum d/(n(n-d))      se = S sqrt(sum)
    1   9          2   7/9       = 0.7778   2/(9*7)  = 0.031746          0.13858
    2   7          2   5/9       = 0.5556   + 2/(7*5) = 0.088889         0.16563
    3   5          1   4/9       = 0.4444   + 1/(5*4) = 0.138889         0.16563
    4   3          2   4/27      = 0.1481   + 2/(3*1) = 0.805556         0.13297

    (the seed censored at 3 is at risk at 3, gone at 4.) Test of S(t) = 1/2, not rejected
    when |S - 1/2| <= z se:
    t = 1: 0.2778 > 0.2716 rejected; t = 2: 0.0556 <= 0.3246 and t = 3: 0.0556 <= 0.3246 in;
    t = 4: 0.3519 > 0.2606 rejected. The set is [2, 4): interval [2, 4]. Median: the first
    time with S <= 1/2, 3.
    """
    t = np.array([1, 1, 2, 2, 3, 3, 4, 4, 5])
    ok = np.array([1, 1, 1, 1, 1, 0, 1, 1, 0], bool)
    km = injury.kaplan_meier(t, ok)
    assert km.times.tolist() == [1, 2, 3, 4] and km.at_risk.tolist() == [9, 7, 5, 3]
    assert km.events.tolist() == [2, 2, 1, 2]
    assert km.survival == pytest.approx([7 / 9, 5 / 9, 4 / 9, 4 / 27])
    assert km.se == pytest.approx([0.13858, 0.16563, 0.16563, 0.13297], abs=5e-6)
    assert injury.median_interval(t, ok) == (3.0, 2.0, 4.0)
    # without the late recoveries the last step in the set lasts to the end of follow-up:
    # the upper bound is past it
    t2 = np.array([1, 1, 2, 2, 3, 4, 5, 5, 5])
    ok2 = np.array([1, 1, 1, 1, 1, 1, 0, 0, 0], bool)
    assert injury.median_interval(t2, ok2) == (3.0, 2.0, None)


def test_all_censored_is_past_the_budget():
    t, ok = np.full(6, 31), np.zeros(6, bool)
    assert injury.median_interval(t, ok) == (None, None, None)
    row = {"median": None, "ci_low": None, "ci_high": None, "followup": 31}
    assert injury.median_text(row) == "> 31 [> 31, > 31]"
    # two of six recovered: the median is past the budget, the interval starts inside it
    assert injury.median_interval(np.array([3, 5, 31, 31, 31, 31]),
                                  np.array([1, 1, 0, 0, 0, 0], bool))[0] is None


def test_exactly_half_recovered_is_the_median_whatever_the_rounding():
    # 14 seeds: the product of the factors comes to 0.5000000000000001 at refinement 6
    t = np.array([0, 7, 4, 6, 9, 1, 1, 5, 11, 11, 9, 0, 11, 11])
    ok = np.ones(14, bool)
    km = injury.kaplan_meier(t, ok)
    assert 0.5 < km.survival[km.times == 6][0] < 0.5 + 1e-15
    assert injury.km_median(t, ok) == 6.0 == injury.median_interval(t, ok)[0]


def test_a_tied_jump_across_one_half_is_a_point():
    """Most seeds recover at the same refinement: S steps from 1 to 1/7 at 2, the test
    rejects on both sides (se 0 at S = 1), so the set is empty and the interval is 2."""
    t = np.array([2, 2, 2, 2, 2, 2, 7])
    ok = np.array([1, 1, 1, 1, 1, 1, 0], bool)
    assert injury.median_interval(t, ok) == (2.0, 2.0, 2.0)


def test_interval_matches_statsmodels_on_random_censored_samples():
    """statsmodels' ``quantile_ci`` (linear transform: the plain test with Greenwood's se)
    inverts the same tests; it gives NaN where the set is empty (a point here)."""
    from statsmodels.duration.survfunc import SurvfuncRight

    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(400):
        n = int(rng.integers(2, 16))
        stop = int(rng.integers(3, 13))  # the follow-up: the stage's last refinement
        t = np.minimum(rng.integers(0, 12, n), stop).astype(float)
        ok = rng.integers(0, 12, n) < stop
        t[~ok] = stop
        if not ok.any():
            continue
        low, high = SurvfuncRight(t, ok.astype(int)).quantile_ci(0.5, method="linear")
        if np.isnan(low):
            continue
        median, got_low, got_high = injury.median_interval(t, ok)
        assert (got_low, got_high) == (low, None if np.isinf(high) else high)
        km = SurvfuncRight(t, ok.astype(int))
        below = np.flatnonzero(km.surv_prob <= 0.5 + 1e-9)  # exactly 1/2 reached, rounded
        assert median == (km.surv_times[below[0]] if below.size else None)
        compared += 1
    assert compared > 100


def _recovery(groups: dict[str, list[tuple[int | None, int]]]) -> pl.DataFrame:
    """Recovery rows (``injury.RECOVERY_SCHEMA``): per configuration, (refinements, censored_at)
    of each seed."""
    rows = []
    for ann, seeds in groups.items():
        for seed, (ref, last) in enumerate(seeds):
            rows.append({"curriculum": "injury", "task": "cyclical", "feedback": True,
                         "tactile": False, "ann": ann, "seed": seed, "stage": 2, "case": "weak",
                         "baseline_rmse_rad": 0.1, "threshold_rad": 0.11,
                         "recovered": ref is not None, "refinements": ref, "censored_at": last})
    return pl.DataFrame(rows, schema=injury.RECOVERY_SCHEMA)


def test_survival_table_is_the_life_table_of_each_group():
    rec = _recovery({"multi": [(0, 4), (2, 4), (2, 4), (None, 4)],
                     "single": [(None, 4)] * 3})
    surv = injury.survival(rec)
    assert surv.columns == list(injury.SURVIVAL_SCHEMA)
    multi = surv.filter(pl.col("ann") == "multi").sort("refinement")
    assert multi["refinement"].to_list() == [0, 1, 2, 3, 4]
    assert multi["at_risk"].to_list() == [4, 3, 3, 1, 1]
    assert multi["recovered"].to_list() == [1, 0, 2, 0, 0]
    assert multi["censored"].to_list() == [0, 0, 0, 0, 1]
    assert multi["survival"].to_list() == pytest.approx([0.75, 0.75, 0.25, 0.25, 0.25])
    med = injury.survival_medians(surv).sort("ann").rows(named=True)
    assert (med[0]["n"], med[0]["n_recovered"], med[0]["followup"], med[0]["median"]) == (
        4, 3, 4, 2.0)
    assert injury.median_text(med[0]).startswith("2 [")
    assert injury.median_text(med[1]) == "> 4 [> 4, > 4]"
    # the median agrees with recovery_summary's
    summ = injury.recovery_summary(rec).sort("ann")
    assert summ["median_refinements"].to_list() == [2.0, None]


def test_survival_figure_draws_each_curriculum_and_stage(tmp_path):
    from g2p.analysis.figures import injury_survival_figure

    rec = _recovery({"multi": [(0, 4), (2, 4), (None, 4)], "single": [(None, 4)] * 3})
    control = rec.with_columns(curriculum=pl.lit("injury_control"), case=pl.lit("floor"))
    surv = injury.survival(pl.concat([rec, control]))
    fig = injury_survival_figure(surv, "cyclical", tmp_path / "survival_cyclical")
    assert [ax.get_title() for ax in fig.axes if ax.get_visible()] == [
        "injury, stage 2 (weak)", "injury_control, stage 2 (floor)"]
    assert (tmp_path / "survival_cyclical.png").stat().st_size > 0
    assert (tmp_path / "survival_cyclical.svg").stat().st_size > 0
    with pytest.raises(ValueError, match="p2p"):
        injury_survival_figure(surv, "p2p", tmp_path / "none")


def test_survival_figure_labels_a_nonlinear_map_by_its_full_name(tmp_path):
    """The tanh twin of a configuration is its own curve, named in full, dashed in the colour
    of the linear map's."""
    from g2p.analysis.figures import injury_survival_figure
    from g2p.analysis.stats import stack_runs

    lin = _recovery({"multi": [(0, 4), (2, 4), (None, 4)], "single": [(None, 4)] * 3})
    tanh = _recovery({"multi": [(1, 4), (1, 4), (1, 4)]}).with_columns(
        activation=pl.lit("tanh"))
    surv = injury.survival(stack_runs([lin, tanh.select(*lin.columns[:5], "activation",
                                                   *lin.columns[5:])]))
    assert surv.columns.index("activation") == surv.columns.index("ann") + 1
    med = {(r["ann"], r["activation"]): r["median"]
           for r in injury.survival_medians(surv).iter_rows(named=True)}
    assert med == {("multi", "linear"): 2.0, ("single", "linear"): None, ("multi", "tanh"): 1.0}
    fig = injury_survival_figure(surv, "cyclical", tmp_path / "survival_cyclical")
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()
             if not ln.get_label().startswith("_")}
    assert sorted(lines) == ["fb1-tac0-multi", "fb1-tac0-multi-tanh", "fb1-tac0-single"]
    assert lines["fb1-tac0-multi-tanh"].get_linestyle() == "--"
    assert lines["fb1-tac0-multi"].get_linestyle() == "-"
    assert lines["fb1-tac0-multi-tanh"].get_color() == lines["fb1-tac0-multi"].get_color()
    assert lines["fb1-tac0-single"].get_color() != lines["fb1-tac0-multi"].get_color()
