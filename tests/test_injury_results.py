"""The injury study's results from the tables: recovery, TOST, the healthy body."""

from __future__ import annotations

import copy
import math

import numpy as np
import polars as pl
import pytest
from statsmodels.stats.weightstats import ttost_paired

from g2p import settings as settings_mod
from g2p.analysis import injury
from g2p.analysis.stats import stack_runs as stack
from g2p.analysis.tables import (
    BACKWARD_SCHEMA,
    FORWARD_SCHEMA,
    STAGE_BACKWARD_SCHEMA,
    labelled,
)
from g2p.config import ConfigError, configurations, load
from g2p.settings import validate

INJURY_FILES = ("config/config.yaml", "config/injury.yaml")


@pytest.fixture(scope="module")
def inj_cfg(config_path) -> dict:
    root = config_path.parents[1]
    return load(*(root / f for f in INJURY_FILES))


@pytest.fixture(scope="module")
def d(inj_cfg) -> settings_mod.InjuryPlan:
    s = settings_mod.from_config(inj_cfg)
    return settings_mod.injury_plan(s.injury, s.curricula, s.cases)


def test_preset_design(d, inj_cfg, config_path):
    assert (d.curriculum, d.control) == ("injury", "injury_control")
    assert d.stages == ("air", "floor", "weak", "cut")
    assert d.control_stages == ("air", "floor", "floor", "floor")
    assert (d.onset, d.baseline_stage, d.baseline_case) == (2, 1, "floor")
    assert d.healthy_cases == ("air", "floor") and d.post_onset == (2, 3)
    assert inj_cfg["results_root"] == "results/injury" and len(inj_cfg["seeds"]) == 14
    assert inj_cfg["study"]["tasks"] == ["cyclical", "p2p"]
    # the default study's ten configurations, and the best one with the nonlinear map
    default = load(config_path.parents[1] / "config" / "config.yaml")
    confs = [c.name for c in configurations(inj_cfg)]
    assert confs == [c.name for c in configurations(default)] + ["fb1-tac1-multi-tanh"]


def test_backward_covers_the_curriculums_cases_once(inj_cfg, settings):
    s = settings_mod.from_config(inj_cfg)
    assert [c.name for c in s.backward_cases("injury")] == ["air", "floor", "weak", "cut"]
    assert [c.name for c in s.backward_cases("injury_control")] == ["air", "floor"]
    # the default study: exactly the paper's four cases, though the config defines six
    assert {"weak", "cut"} <= set(settings.cases)
    for cur in settings.study.curricula:
        assert sorted(c.name for c in settings.backward_cases(cur)) == sorted(
            ["air", "floor", "light", "heavy"])


def test_repeats_and_stage_keys():
    assert settings_mod.repeats(["air", "floor", "floor", "floor"]) == (0, 0, 1, 2)
    assert settings_mod.repeats(["air", "floor", "weak", "cut"]) == (0, 0, 0, 0)
    assert settings_mod.stage_key("floor", 0) == "floor"
    assert settings_mod.stage_key("floor", 2) == "floor/repeat2"
    assert settings_mod.repeat_stream(0) == () and settings_mod.repeat_stream(1) == ("repeat", 1)


@pytest.mark.parametrize("edit, key", [
    (lambda c: c["injury"].update(curriculum="E2H"), "injury.curriculum"),  # not in the study
    (lambda c: c["injury"].update(control="nope"), "injury.control"),
    (lambda c: c["curricula"].update(injury=["weak", "floor"]), "injury.curriculum"),  # onset 0
    (lambda c: c["curricula"].update(injury=["air", "floor", "light"]), "injury.curriculum"),
    (lambda c: c["curricula"].update(injury_control=["air", "floor"]), "injury.control"),
    (lambda c: c["curricula"].update(injury_control=["air", "floor", "weak", "floor"]),
     "injury.control"),
    (lambda c: c["injury"].update(margin=0), "injury.margin"),
    (lambda c: c["injury"].update(alpha=1.0), "injury.alpha"),
])
def test_bad_injury_study_is_a_config_error(inj_cfg, edit, key):
    c = copy.deepcopy(inj_cfg)
    edit(c)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        validate(c)


# --- synthetic tables -------------------------------------------------------------------------

def _forward(errors: dict[tuple[str, int], list[list[float]]]) -> pl.DataFrame:
    """Forward rows: errors[(curriculum, seed)] = per stage, the errors of refinements."""
    cases = {"injury": ["air", "floor", "weak", "cut"],
             "injury_control": ["air", "floor", "floor", "floor"]}
    rows = []
    for (cur, seed), stages in errors.items():
        for stage, errs in enumerate(stages):
            first = 0 if stage > 0 else 1
            for i, e in enumerate(errs):
                rows.append({"curriculum": cur, "task": "cyclical", "feedback": True,
                             "tactile": False, "ann": "multi", "seed": seed, "stage": stage,
                             "case": cases[cur][stage], "refinement": first + i, "rmse_rad": e,
                             "rmse_rel": e})
    return pl.DataFrame(rows, schema=FORWARD_SCHEMA)


def test_recovery_counts_refinements_and_censors(d):
    # baseline (floor, last attempt) 0.10: threshold 0.11
    fwd = _forward({
        ("injury", 0): [[0.2, 0.15], [0.3, 0.12, 0.10], [0.5, 0.2, 0.105], [0.6, 0.3, 0.2]],
        ("injury", 1): [[0.2, 0.15], [0.3, 0.12, 0.10], [0.109, 0.2, 0.3], [0.6, 0.11, 0.2]],
        ("injury", 2): [[0.2, 0.15], [0.3, 0.12, 0.10], [0.5, 0.4, 0.12], [0.6, 0.3, 0.2]],
    })
    rec = injury.recovery(fwd, d)
    assert rec.columns == list(injury.RECOVERY_SCHEMA)
    weak = rec.filter(pl.col("stage") == 2).sort("seed")
    assert weak["refinements"].to_list() == [2, 0, None]
    assert weak["recovered"].to_list() == [True, True, False]
    assert weak["censored_at"].to_list() == [2, 2, 2]
    assert weak["threshold_rad"].to_list() == pytest.approx([0.11] * 3)
    cut = rec.filter(pl.col("stage") == 3).sort("seed")
    assert cut["refinements"].to_list() == [None, 1, None]  # 0.11 <= 0.11: within
    summ = injury.recovery_summary(rec)
    w = summ.filter(pl.col("stage") == 2).row(0, named=True)
    assert (w["n"], w["n_recovered"], w["median_refinements"]) == (3, 2, 2.0)
    c = summ.filter(pl.col("stage") == 3).row(0, named=True)
    assert (c["n_recovered"], c["median_refinements"], c["max_refinement"]) == (1, None, 2)


def test_km_median():
    assert injury.km_median(np.array([1, 2, 3, 4]), np.array([True] * 4)) == 2.0
    assert injury.km_median(np.array([0, 5, 5, 5]), np.array([True, False, False, False])) is None
    # censored after the event times: the estimate only counts those still at risk
    assert injury.km_median(np.array([1, 3, 3]), np.array([True, True, False])) == 3.0


def test_paired_ratio_matches_statsmodels_tost():
    rng = np.random.default_rng(0)
    y = rng.uniform(0.05, 0.1, 12)
    x = y * np.exp(rng.normal(0.02, 0.03, 12))
    r = injury.paired_ratio(x, y, 0.1)
    p, lower, upper = ttost_paired(np.log(x), np.log(y), -math.log(1.1), math.log(1.1))
    assert r.p_tost == pytest.approx(p, rel=1e-10)
    assert (r.p_lower, r.p_upper) == pytest.approx((lower[1], upper[1]), rel=1e-10)
    assert r.ratio == pytest.approx(math.exp(np.mean(np.log(x / y))))
    assert r.ci_low < r.ratio < r.ci_high
    # a clear 30 % worsening: not equivalent, and different
    far = injury.paired_ratio(y * 1.3 * np.exp(rng.normal(0, 0.01, 12)), y, 0.1)
    assert far.p_tost > 0.5 and far.p_diff < 1e-6
    nothing = injury.paired_ratio(x[:1], y[:1], 0.1)
    assert nothing.n == 1 and math.isnan(nothing.p_tost)


def test_equivalence_pairs_by_seed(d):
    rng = np.random.default_rng(1)
    errors = {}
    for seed in range(8):
        base = 0.05 + 0.05 * rng.random()  # seeds differ a lot; pairing removes it
        errors[("injury", seed)] = [[0.2, 0.1], [0.2, base], [0.3, base * 1.01],
                                    [0.3, base * 1.5]]
        errors[("injury_control", seed)] = [[0.2, 0.1], [0.2, base], [0.2, base], [0.2, base]]
    # tiny noise so the paired differences have a spread
    fwd = _forward(errors).with_columns(pl.col("rmse_rad") * (1 + 1e-3 * pl.col("seed") % 3))
    eq = injury.equivalence(fwd, d)
    assert eq.columns == list(injury.EQUIVALENCE_SCHEMA)
    got = {(r["curriculum"], r["case"], r["stage"]): r for r in eq.iter_rows(named=True)}
    assert got[("injury", "weak", 2)]["equivalent"]
    assert not got[("injury", "cut", 3)]["equivalent"]
    assert got[("injury", "cut", 3)]["ratio"] == pytest.approx(1.5, rel=0.01)
    assert got[("injury_control", "floor", 3)]["n"] == 8


def test_healthy_body_compares_checkpoint_and_final(d):
    rows, stage_rows = [], []
    rng = np.random.default_rng(2)
    for cur, harm in (("injury", 1.4), ("injury_control", 1.0)):
        for seed in range(6):
            for case in ("air", "floor", "weak", "cut")[: 4 if cur == "injury" else 2]:
                e = 0.05 + 0.02 * rng.random()
                lab = {"curriculum": cur, "task": "p2p", "feedback": False, "tactile": True,
                       "ann": "single", "seed": seed, "case": case, "lsq_rmse_rad": e,
                       "lsq_rmse_rel": e}
                noise = 1 + 0.005 * rng.standard_normal()
                rows.append({**lab, "rmse_rad": e * harm * noise, "rmse_rel": 0.0})
                for stage in (1, 2):  # another stage's rows must be ignored
                    stage_rows.append({**lab, "rmse_rad": e * (1 if stage == 1 else 9),
                                       "rmse_rel": 0.0, "stage": stage,
                                       "stage_case": "floor"})
    h = injury.healthy_body(pl.DataFrame(stage_rows, schema=STAGE_BACKWARD_SCHEMA),
                            pl.DataFrame(rows, schema=BACKWARD_SCHEMA), d)
    assert h.columns == list(injury.HEALTHY_SCHEMA)
    assert sorted(set(h["case"])) == ["air", "floor"]  # the healthy cases only
    by = {(r["curriculum"], r["case"]): r for r in h.iter_rows(named=True)}
    assert by[("injury", "air")]["ratio"] == pytest.approx(1.4, rel=0.01)
    assert not by[("injury", "air")]["not_harmed"]
    assert by[("injury_control", "floor")]["not_harmed"]
    assert by[("injury_control", "floor")]["n"] == 6


def test_summary_states_both_verdicts(d):
    fwd = _forward({("injury", s): [[0.2, 0.1], [0.2, 0.1 + s * 1e-3], [0.3, 0.1 + s * 2e-3],
                                    [0.3, 0.2]] for s in range(4)})
    recovery = injury.recovery(fwd, d)
    rec = injury.recovery_summary(recovery)
    eq = injury.equivalence(fwd, d)
    h = pl.DataFrame(schema=injury.HEALTHY_SCHEMA)
    text = injury.summary_markdown(rec, eq, h, injury.survival(recovery), d,
                                   {"command": "snakemake"})
    assert "## G2P recovers from injury" in text and "**Verdict**" in text
    assert "Relearning does not harm the healthy body" in text
    assert "**Verdict (injury_control)**" in text
    # no seed recovers from the cut within its one refinement: median and bounds past it
    assert "| injury | cyclical | fb1-tac0-multi | 3 | cut | 0/4 | > 1 [> 1, > 1] |" in text
    # beside the TOST verdict: the cut doubles the error in every seed, wholly above the band
    assert "| not shown: worse (above the band) | > 1 [> 1, > 1] |" in text


def test_equivalence_words_say_which_side_of_the_band():
    words = injury._equivalence_words
    assert words({"equivalent": True, "ci_low": 0.95, "ci_high": 1.05}, 0.1) == "equivalent"
    assert words({"equivalent": False, "ci_low": 0.83, "ci_high": 0.89}, 0.1) == (
        "not shown: better (below the band)")
    assert words({"equivalent": False, "ci_low": 1.11, "ci_high": 1.3}, 0.1) == (
        "not shown: worse (above the band)")
    # an interval reaching into the band (1 / 1.1 = 0.909) or over both ends shows nothing
    assert words({"equivalent": False, "ci_low": 0.85, "ci_high": 0.92}, 0.1) == "not shown"
    assert words({"equivalent": False, "ci_low": 0.8, "ci_high": 1.3}, 0.1) == "not shown"


# --- both map forms -----------------------------------------------------------------------------

def _tanh(df: pl.DataFrame) -> pl.DataFrame:
    """The same rows as a nonlinear map's run (``activation`` after ``ann``)."""
    return df.with_columns(activation=pl.lit("tanh")).select(
        *df.columns[: df.columns.index("ann") + 1], "activation",
        *df.columns[df.columns.index("ann") + 1:])


def test_both_map_forms_are_their_own_configurations(d):
    """Runs of a nonlinear map are not pooled with the linear ones: every table has a group
    per form, with ``activation`` after ``ann``; the summary names the tanh configuration."""
    lin = _forward({("injury", s): [[0.2, 0.1], [0.2, 0.1 + s * 1e-3], [0.3, 0.1 + s * 2e-3],
                                    [0.3, 0.2]] for s in range(4)})
    # the tanh map recovers from the cut, the linear one does not
    tanh = _tanh(lin.with_columns(
        rmse_rad=pl.when((pl.col("stage") == 3) & (pl.col("refinement") > 0))
        .then(0.1).otherwise(pl.col("rmse_rad"))))
    fwd = stack([lin, tanh])
    assert fwd.columns.index("activation") == fwd.columns.index("ann") + 1
    rec = injury.recovery(fwd, d)
    expect = list(injury._schema(injury.RECOVERY_SCHEMA, fwd))
    assert rec.columns == expect and expect.index("activation") == expect.index("ann") + 1
    assert rec.height == 2 * injury.recovery(lin, d).height
    cut = rec.filter(pl.col("stage") == 3)
    assert cut.group_by("activation").agg(pl.col("recovered").sum()).sort(
        "activation").rows() == [("linear", 0), ("tanh", 4)]
    summ = injury.recovery_summary(rec)
    eq = injury.equivalence(fwd, d)
    surv = injury.survival(rec)
    for table, schema in ((summ, injury.RECOVERY_SUMMARY_SCHEMA),
                          (eq, injury.EQUIVALENCE_SCHEMA), (surv, injury.SURVIVAL_SCHEMA)):
        assert table.columns == list(injury._schema(schema, fwd))
        assert sorted(set(table["activation"])) == ["linear", "tanh"]
    assert summ.height == eq.height == 2 * 2  # forms x post-onset stages
    # the linear rows are those of the linear runs alone
    assert summ.filter(pl.col("activation") == "linear").drop("activation").equals(
        injury.recovery_summary(injury.recovery(lin, d)))
    h = pl.DataFrame(schema=injury._schema(injury.HEALTHY_SCHEMA, fwd))
    text = injury.summary_markdown(summ, eq, h, surv, d, {"command": "snakemake"})
    assert "| injury | cyclical | fb1-tac0-multi | 3 | cut | 0/4 | > 1 [> 1, > 1] |" in text
    assert "| injury | cyclical | fb1-tac0-multi-tanh | 3 | cut | 4/4 | 1 [1, 1] |" in text


def test_healthy_body_of_both_forms(d):
    rows, stage_rows = [], []
    for act, harm in (("linear", 1.4), ("tanh", 1.0)):
        for seed in range(5):
            for case in ("air", "floor"):
                e = 0.05 + 0.01 * seed
                lab = {"curriculum": "injury", "task": "p2p", "feedback": True, "tactile": False,
                       "ann": "multi", "activation": act, "seed": seed, "case": case,
                       "lsq_rmse_rad": e, "lsq_rmse_rel": e}
                rows.append({**lab, "rmse_rad": e * harm * (1 + 1e-3 * seed), "rmse_rel": 0.0})
                stage_rows.append({**lab, "rmse_rad": e, "rmse_rel": 0.0, "stage": 1,
                                   "stage_case": "floor"})
    form = {"activation": "tanh"}
    h = injury.healthy_body(
        pl.DataFrame(stage_rows, schema=labelled(STAGE_BACKWARD_SCHEMA, form)),
        pl.DataFrame(rows, schema=labelled(BACKWARD_SCHEMA, form)), d)
    assert h.columns == list(labelled(injury.HEALTHY_SCHEMA, form))
    by = {(r["activation"], r["case"]): r for r in h.iter_rows(named=True)}
    assert len(by) == 4 and {r["n"] for r in by.values()} == {5}
    assert by[("linear", "air")]["ratio"] == pytest.approx(1.4, rel=0.01)
    assert by[("tanh", "air")]["not_harmed"] and not by[("linear", "air")]["not_harmed"]


def test_summary_says_the_budget_beside_the_bound(d):
    """The times are refinement indices: a budget of 30 refinements ends at refinement 31 (the
    attempt after the 30th), so a seed that never recovers is past 31, and the page says so.
    A seed back at that last attempt recovered within the budget: the interval's lower bound
    is 31, which a bound written ``> 30`` would not tell from never."""
    rows = [{"curriculum": "injury", "task": "cyclical", "feedback": True, "tactile": False,
             "ann": "multi", "seed": seed, "stage": 2, "case": "weak", "baseline_rmse_rad": 0.1,
             "threshold_rad": 0.11, "recovered": seed == 0, "refinements": 31 if seed == 0
             else None, "censored_at": 31} for seed in range(4)]
    rec = pl.DataFrame(rows, schema=injury.RECOVERY_SCHEMA)
    surv = injury.survival(rec)
    assert set(surv["followup"]) == {31}
    text = injury.summary_markdown(injury.recovery_summary(rec),
                                   pl.DataFrame(schema=injury.EQUIVALENCE_SCHEMA),
                                   pl.DataFrame(schema=injury.HEALTHY_SCHEMA), surv, d, {})
    assert ("`> 31`: not by refinement 31, the stage's last (the attempt after all of its 30 "
            "refinements)") in text
    assert "| injury | cyclical | fb1-tac0-multi | 2 | weak | 1/4 | > 31 [31, > 31] |" in text


def test_forward_figure_has_a_panel_per_map_form(d, tmp_path):
    from g2p.analysis.figures import injury_forward_figure

    lin = _forward({(cur, s): [[0.2, 0.1], [0.2, 0.1], [0.3, 0.1], [0.3, 0.2]]
                    for cur in ("injury", "injury_control") for s in range(2)})
    fig = injury_forward_figure(stack([lin, _tanh(lin)]), "cyclical",
                                (d.curriculum, d.control), d.onset, tmp_path / "forward")
    assert [ax.get_title() for ax in fig.axes if ax.get_visible()] == [
        "fb1-tac0-multi", "fb1-tac0-multi-tanh"]
    assert (tmp_path / "forward.png").stat().st_size > 0
