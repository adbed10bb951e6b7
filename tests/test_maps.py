"""The map's form as a study factor (a configuration's ``activation``, ``ann.nonlinear``,
mixed tables, the form's comparisons) and the learnable-ceiling reference
(``g2p.learning.ceiling``)."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import polars as pl
import pytest

from g2p import settings as settings_mod
from g2p.analysis.limits import binds, limits_table
from g2p.analysis.stats import (
    COMPARISONS,
    anova_table,
    body_comparisons,
    configuration_words,
    final_forward,
    form_comparison_name,
    form_name,
    is_form_comparison,
    map_comparisons,
    stack_runs,
)
from g2p.analysis.tables import BACKWARD_SCHEMA, backward_frame, configuration_name, labelled
from g2p.config import ConfigError, Configuration, configurations, validate
from g2p.learning.ceiling import ceiling_spec, learnable_ceiling
from g2p.learning.curriculum import net_spec, train_params
from g2p.learning.net import NetSpec, input_scale
from g2p.learning.reference import least_squares_affine
from g2p.learning.training import sample_rows
from g2p.names import QUADRUPED

pytestmark = pytest.mark.usefixtures("one_torch_thread")

N_IN, N_MUSCLES = QUADRUPED.n_inputs, QUADRUPED.n_muscles


# --- the configuration's map form ----------------------------------------------------------------

@pytest.mark.parametrize("conf", [Configuration(True, True, "multi"),
                                  Configuration(False, False, "single", "tanh"),
                                  Configuration(False, True, "hybrid", "logistic")])
def test_configuration_names_round_trip_and_a_linear_one_keeps_the_papers(conf):
    assert Configuration.parse(conf.name) == conf
    assert conf.name.endswith(conf.activation) != conf.linear
    assert ("activation" in conf.as_dict()) != conf.linear


@pytest.mark.parametrize("name", ["fb1-tac1-multi-relu", "fb1-tac1-multi-linear",
                                  "fb1-tac1-multi-", "fb1-tac1-multi-tanh-x"])
def test_bad_configuration_names_are_errors(name):
    with pytest.raises(ConfigError):
        Configuration.parse(name)


def test_configuration_activation_defaults_to_ann_activation(cfg):
    c = copy.deepcopy(cfg)
    c["study"]["configurations"] = [{"feedback": True, "tactile": True, "ann": "multi"},
                                    {"feedback": True, "tactile": True, "ann": "multi",
                                     "activation": "linear"}]
    c["ann"]["activation"] = "tanh"
    assert [x.name for x in configurations(c)] == ["fb1-tac1-multi-tanh", "fb1-tac1-multi"]
    assert [x.activation for x in settings_mod.from_config(c).study.configurations] == [
        "tanh", "linear"]


def test_unknown_or_repeated_configuration_map_is_a_config_error_naming_the_key(cfg):
    bad = copy.deepcopy(cfg)
    bad["study"]["configurations"].append({"feedback": True, "tactile": True, "ann": "multi",
                                           "activation": "relu"})
    with pytest.raises(ConfigError, match=r"study\.configurations\.10\.activation.*relu"):
        validate(bad)
    twice = copy.deepcopy(cfg)
    twice["study"]["configurations"].append({"feedback": True, "tactile": True, "ann": "multi",
                                             "activation": "linear"})
    with pytest.raises(ConfigError, match=r"study\.configurations.*fb1-tac1-multi.*twice"):
        validate(twice)


def test_a_nonlinear_net_trains_with_ann_nonlinear_and_a_linear_one_never_does(cfg):
    c = copy.deepcopy(cfg)
    c["ann"]["nonlinear"] = {"hidden_single": 40, "hidden_multi": 10, "batch_size": 1000,
                             "epochs_babble": 7, "epochs_refine": 3}
    ann = settings_mod.from_config(c).ann
    lin, tanh = Configuration(True, True, "multi"), Configuration(True, True, "multi", "tanh")
    assert ann.of("linear") == replace(settings_mod.from_config(cfg).ann, nonlinear=ann.nonlinear)
    assert (net_spec(ann, lin, QUADRUPED).hidden_multi, net_spec(ann, tanh, QUADRUPED)
            .hidden_multi) == (cfg["ann"]["hidden_multi"], 10)
    assert net_spec(ann, tanh, QUADRUPED).activation == "tanh"
    assert (ann.of("tanh").epochs_babble, ann.of("tanh").epochs_refine) == (7, 3)
    # a nonlinear net reshuffles rows: its minibatch need not be a multiple of batch_block
    assert (train_params(ann, tanh).batch_size, train_params(ann, tanh).batch_block) == (1000, 1)
    assert train_params(ann, lin).batch_block == cfg["ann"]["batch_block"]
    bad = copy.deepcopy(c)
    bad["ann"]["nonlinear"]["hidden_multi"] = 0
    with pytest.raises(ConfigError, match=r"ann\.nonlinear\.hidden_multi"):
        validate(bad)


# --- mixed tables and the form's comparisons -------------------------------------------------

class _A:  # an Attempt's fields the table reads
    def __init__(self, case: str, rmse: float) -> None:
        self.case, self.rmse_rad, self.rmse_rel = case, rmse, rmse / 2


def _run(conf: Configuration, seed: int, errs: dict[str, float]) -> pl.DataFrame:
    labels = {"curriculum": "E2H", "task": "cyclical", **conf.as_dict(), "seed": seed}
    att = [_A(c, e) for c, e in errs.items()]
    return backward_frame(att, [_A(c, 2 * e) for c, e in errs.items()], labels)


def test_a_linear_study_keeps_the_papers_columns_and_a_mixed_one_gets_the_form():
    lin, tanh = Configuration(True, True, "multi"), Configuration(True, True, "multi", "tanh")
    only_linear = stack_runs([_run(lin, 0, {"air": 0.1}), _run(lin, 1, {"air": 0.2})])
    assert only_linear.columns == list(BACKWARD_SCHEMA)
    mixed = stack_runs([_run(lin, 0, {"air": 0.1}), _run(tanh, 0, {"air": 0.05})])
    assert mixed.columns == list(labelled(BACKWARD_SCHEMA, {"activation": None}))
    assert mixed["activation"].to_list() == ["linear", "tanh"]
    assert mixed.select(configuration_name(mixed))["feedback"].to_list() == [
        "fb1-tac1-multi", "fb1-tac1-multi-tanh"]


def test_map_comparisons_hold_each_comparison_within_a_form_and_test_the_form():
    comps = map_comparisons(COMPARISONS, ["linear", "tanh"])
    names = [c.name for c in comps]
    assert names[:len(COMPARISONS)] == [c.name for c in COMPARISONS]  # linear: the names kept
    assert f"{COMPARISONS[0].name}_tanh" in names
    assert "map_tanh_fb1-tac1-multi" in names and "map_tanh_fb0-tac0-single" in names
    assert all("activation" in lv.filters for c in comps for lv in (c.level_a, c.level_b))
    assert map_comparisons(COMPARISONS, ["linear"]) == COMPARISONS


def test_a_form_comparison_names_and_words_come_from_one_rule_each():
    """The summary, figures and design tables look comparisons up by ``form_name`` and read a
    map comparison's configuration off its levels: both must agree with what
    ``map_comparisons`` built, on the quadruped and on a one-limb body without touch."""
    one_limb, _ = body_comparisons(1, False)
    for comparisons in (COMPARISONS, one_limb):
        comps = map_comparisons(comparisons, ["linear", "tanh"])
        names = {c.name for c in comps}
        assert {form_name(c.name, f) for c in comparisons for f in ("linear", "tanh")} <= names
        forms = [c for c in comps if is_form_comparison(c)]
        assert len(forms) == len(comps) - 2 * len(comparisons)  # the rest: within a form
        for comp in forms:
            f = comp.level_a.filters
            conf = Configuration(f["feedback"], f["tactile"], f["ann"])
            assert comp.name == form_comparison_name("tanh", conf.name)
            words = configuration_words(comp.level_a)
            assert words == configuration_words(comp.level_b)
            assert comp.description.endswith(words)
    assert configuration_words(comps[-1].level_a) == "feedback off, tactile off, single ANN"
    assert form_name("feedback", "linear") == "feedback"
    assert form_name("feedback", "tanh") == "feedback_tanh"


def test_the_forms_anova_separates_linear_from_nonlinear_runs():
    """A nonlinear map 10x better in every seed: the form's test finds it, and the linear
    comparison is computed on the linear runs only (the tanh rows do not enter it)."""
    rng = np.random.default_rng(0)
    frames = []
    for seed in range(6):
        for fb in (True, False):
            e = 0.1 + 0.01 * rng.random()
            frames.append(_run(Configuration(fb, False, "multi"), seed, {"air": e}))
            frames.append(_run(Configuration(fb, False, "multi", "tanh"), seed, {"air": e / 10}))
    bwd = stack_runs(frames)
    fwd = bwd.select("curriculum", "task", "feedback", "tactile", "ann", "activation", "seed",
                     "case", "rmse_rad", "rmse_rel").with_columns(
        stage=pl.lit(0, pl.Int64), refinement=pl.lit(1, pl.Int64))
    assert final_forward(fwd).height == fwd.height
    comps = map_comparisons(COMPARISONS[:1], ["linear", "tanh"])
    tab = anova_table(fwd, bwd, comps).filter(pl.col("metric") == "backward")
    form = tab.filter(pl.col("comparison") == "map_tanh_fb1-tac0-multi").row(0, named=True)
    assert form["p"] < 1e-6 and form["mean_a"] < form["mean_b"] / 5
    linear = tab.filter(pl.col("comparison") == "feedback").row(0, named=True)
    assert (linear["n_a"], linear["n_b"]) == (6, 6) and linear["mean_a"] > 0.09


# --- the learnable ceiling -------------------------------------------------------------------

def test_ceiling_spec_splits_its_units_over_a_per_leg_nets(cfg):
    ceiling = settings_mod.from_config({"ceiling": {**cfg["ceiling"], "hidden_units": 128}}
                                       ).ceiling
    multi = NetSpec("multi", True, 24, 6, QUADRUPED)
    single = NetSpec("single", True, 24, 6, QUADRUPED)
    assert ceiling_spec(multi, ceiling).hidden_multi == 32
    assert ceiling_spec(single, ceiling).hidden_single == 128
    assert ceiling_spec(multi, ceiling).activation == cfg["ceiling"]["activation"]
    odd = settings_mod.from_config({"ceiling": {**cfg["ceiling"], "hidden_units": 30}}).ceiling
    with pytest.raises(ValueError, match="hidden_units 30"):
        ceiling_spec(multi, odd)


def test_the_ceiling_learns_a_saturating_map_the_least_squares_one_cannot(settings):
    """On rows of a saturating function the ceiling net predicts held-out rows better than
    the least-squares affine map of the same rows; the same seed gives the same weights."""
    rng = np.random.default_rng(5)
    X = rng.normal(size=(6000, N_IN))
    A = np.random.default_rng(6).normal(size=(N_IN, N_MUSCLES)) * 0.6
    Y = 0.5 + 0.45 * np.tanh(X @ A)
    fit, test = slice(0, 5000), slice(5000, None)
    rows = sample_rows(X[fit], Y[fit])
    spec = NetSpec("single", True, 24, 6, QUADRUPED)
    ceiling = settings_mod.from_config({"ceiling": {"seeds": [0], "activation": "tanh",
                                                    "hidden_units": 64, "max_epochs": 60,
                                                    "batch_size": 256}}).ceiling
    conf = Configuration(True, True, "single")
    net, result = learnable_ceiling(rows, spec, input_scale(X[fit]), ceiling, settings.ann, 3,
                                    "E2H", "cyclical", conf)
    assert 1 <= result.epochs_run <= 60
    from g2p.learning.net import predict
    W, b = least_squares_affine(rows, spec)
    err_net = np.mean((predict(net, X[test]) - Y[test]) ** 2)
    err_lsq = np.mean((X[test] @ W.T + b - Y[test]) ** 2)
    assert err_net < 0.5 * err_lsq
    again, _ = learnable_ceiling(rows, spec, input_scale(X[fit]), ceiling, settings.ann, 3,
                                 "E2H", "cyclical", conf)
    assert np.array_equal(again.flat.detach().numpy(), net.flat.detach().numpy())


def test_binds_names_the_form_only_when_the_ceiling_is_clearly_lower():
    assert binds(2.0, 1.7) == "form"
    assert binds(2.0, 1.9) == "data"
    assert binds(2.0, 2.5) == "data"
    assert binds(math.nan, 1.0) == "undetermined"


def test_limits_table_means_the_three_maps_on_the_ceilings_seeds():
    conf = Configuration(True, True, "multi")
    bwd = stack_runs([_run(conf, s, {"air": 0.02 * (s + 1), "floor": 0.03}) for s in range(4)])
    ceil = bwd.filter(pl.col("seed") < 2).select(
        "curriculum", "task", "feedback", "tactile", "ann", "seed", "case",
        (pl.col("rmse_rad") * 0.5).alias("rmse_rad"), "rmse_rel").with_columns(
        epochs=pl.lit(9, pl.Int64))
    lim = limits_table(bwd, ceil)
    air = lim.filter(pl.col("case") == "air").row(0, named=True)
    deg = 180 / math.pi
    assert air["n"] == 2 and air["configuration"] == "fb1-tac1-multi"
    assert air["g2p_deg"] == pytest.approx(0.03 * deg)  # seeds 0 and 1 only
    assert air["lsq_deg"] == pytest.approx(0.06 * deg)
    assert air["ceiling_deg"] == pytest.approx(0.015 * deg)
    assert air["binds"] == "form"
    assert lim["case"].to_list() == ["air", "floor"]


def test_replication_keeps_the_forms_apart_and_sets_the_authors_beside_the_linear_map():
    from g2p.analysis.replication import replication_table

    best, best_tanh = Configuration(True, True, "multi"), Configuration(True, True, "multi",
                                                                        "tanh")
    bwd = stack_runs([_run(c, s, {"air": 0.05 if c.linear else 0.01}) for c in (best, best_tanh)
                 for s in range(3)])
    authors = {"best": {"cyclical": {"air": 3.0}}}
    tab = replication_table(bwd, authors, 0.15, 200, 0).sort("configuration")
    assert tab["configuration"].to_list() == ["fb1-tac1-multi", "fb1-tac1-multi-tanh"]
    assert tab["n"].to_list() == [3, 3]
    assert tab["authors_deg"].to_list() == [3.0, None]
    assert tab["median_deg"][1] == pytest.approx(0.01 * 180 / math.pi)


def test_limits_page_reports_the_best_configurations_and_counts_by_form():
    from g2p.analysis.limits import limits_markdown

    best, twin = Configuration(True, True, "multi"), Configuration(True, True, "multi", "tanh")
    bwd = stack_runs([_run(c, s, {"air": 0.02 if c.linear else 0.01, "floor": math.nan})
                      for c in (best, twin) for s in range(3)])
    ceil = bwd.filter(pl.col("seed") == 0).with_columns(
        rmse_rad=pl.col("rmse_rad") * 0.5, epochs=pl.lit(3, pl.Int64)).drop(
        "lsq_rmse_rad", "lsq_rmse_rel")
    page = limits_markdown(bwd, limits_table(bwd, ceil), [best.name, twin.name],
                           {"commit": "abc", "ceiling_seeds": [0]})
    assert "## fb1-tac1-multi: backward RMSE" in page and "## fb1-tac1-multi-tanh:" in page
    assert f"Worst cell of fb1-tac1-multi: {0.02 * 180 / math.pi:.2f} deg." in page
    assert "| floor | n/a |" in page  # a case whose every run diverged
    assert "| linear | form | 1 |" in page and "| tanh | form | 1 |" in page
    assert "| linear | undetermined | 1 |" in page
