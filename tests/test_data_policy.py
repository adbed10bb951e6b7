"""The data policy (``learn.data``, a configuration's ``data``): which rows a retraining reads.

Each policy keeps or weights the rows it says, alike in the training (its loss), its
validation split, the least-squares reference's moments and the learnable ceiling's rows;
the policy is a factor of configurations, named only off the paper's ``keep_all``.
"""

from __future__ import annotations

import copy

import numpy as np
import polars as pl
import pytest
import torch

from g2p.config import ConfigError, Configuration, error_line, validate
from g2p.learning import ceiling as ceiling_mod
from g2p.learning.curriculum import Dataset, reference_map
from g2p.learning.moments import Moments, Params, moment_sse_and_grads, row_width
from g2p.learning.net import InverseMap, NetSpec, predict64
from g2p.learning.reference import least_squares_from_moments, row_moments
from g2p.learning.training import TrainParams, _split, sample_rows, train_rows
from g2p.names import QUADRUPED
from g2p.settings import Ann, Ceiling, DataPolicy

pytestmark = pytest.mark.usefixtures("one_torch_thread")

N_IN, N_MUSCLES = QUADRUPED.n_inputs, QUADRUPED.n_muscles


def random_rows(n: int, seed: int) -> torch.Tensor:
    """``n`` rows of varied inputs (every input varying) and activations in [0, 1]."""
    g = np.random.default_rng(seed)
    X = g.normal(size=(n, N_IN)) * np.exp(g.uniform(-1, 1, N_IN)) + g.normal(size=N_IN)
    return sample_rows(X.astype(np.float32), g.uniform(0, 1, (n, N_MUSCLES)).astype(np.float32))


def spec(ann: str = "multi", activation: str = "linear") -> NetSpec:
    return NetSpec(ann=ann, tactile=True, hidden_single=8, hidden_multi=3, layout=QUADRUPED,
                   activation=activation)


def dataset(policy: DataPolicy, sizes: tuple[int, ...], seed: int = 0) -> Dataset:
    data = Dataset(QUADRUPED, policy)
    for k, n in enumerate(sizes):
        data.add_rows(random_rows(n, seed + k))
    return data


def hand_moments(rows: torch.Tensor, w: np.ndarray) -> np.ndarray:
    """sum_i w_i r_i r_i^T, row by row."""
    r = rows.double().numpy()
    return sum(wi * np.outer(ri, ri) for wi, ri in zip(w, r, strict=True))


def weighted_mse(model: InverseMap, rows: torch.Tensor, w: np.ndarray) -> float:
    """sum_i w_i |pred_i - y_i|^2 / (sum_i w_i x muscles), the prediction in float64."""
    r = rows.double().numpy()
    err = predict64(model, r[:, :N_IN]) - r[:, N_IN + 1 :]
    return float((w[:, None] * err**2).sum() / (w.sum() * N_MUSCLES))


# --- the rows each policy keeps ------------------------------------------------------------------

def test_keep_all_keeps_every_row_unweighted():
    data = dataset(DataPolicy(), (4, 3, 5))
    every = torch.cat([random_rows(4, 0), random_rows(3, 1), random_rows(5, 2)])
    assert torch.equal(data.rows, every)
    assert data.weights is None
    np.testing.assert_allclose(data.moments, hand_moments(every, np.ones(12)), rtol=1e-12)


def test_window_keeps_the_newest_rows():
    data = dataset(DataPolicy("window", window_rows=5), (4, 3, 5))
    assert torch.equal(data.rows, random_rows(5, 2))  # the last attempt's five rows
    data.add_rows(random_rows(2, 7))
    assert torch.equal(data.rows, torch.cat([random_rows(5, 2)[2:], random_rows(2, 7)]))
    assert data.weights is None
    np.testing.assert_allclose(data.moments, hand_moments(data.rows, np.ones(5)), rtol=1e-12)
    short = dataset(DataPolicy("window", window_rows=50), (4, 3))  # fewer rows: all of them
    assert len(short.rows) == 7


def test_decay_weights_rows_by_their_age():
    data = dataset(DataPolicy("decay", half_life_rows=2.0), (3, 3))
    np.testing.assert_allclose(data.weights, [0.5**2.5, 0.5**2, 0.5**1.5, 0.5, 0.5**0.5, 1.0],
                               rtol=1e-15)
    assert len(data.rows) == 6
    np.testing.assert_allclose(data.moments, hand_moments(data.rows, data.weights), rtol=1e-12)


# --- the least-squares reference -----------------------------------------------------------------

def numpy_wls(rows: torch.Tensor, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """numpy's weighted least squares of the activations on [inputs, 1]: rows times sqrt(w)."""
    r = rows.double().numpy()
    sw = np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(r[:, : N_IN + 1] * sw, r[:, N_IN + 1 :] * sw, rcond=None)
    return coef[:N_IN].T, coef[N_IN]


def test_weighted_moments_fit_numpy_weighted_least_squares():
    rows = random_rows(200, 3)
    w = 0.5 ** (np.arange(199, -1, -1) / 40.0)
    W, b = least_squares_from_moments(row_moments(rows, w), spec("single"))
    W_np, b_np = numpy_wls(rows, w)
    np.testing.assert_allclose(W, W_np, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(b, b_np, rtol=1e-7, atol=1e-9)
    W0, _ = least_squares_from_moments(row_moments(rows), spec("single"))
    assert not np.allclose(W, W0, rtol=1e-3)  # the weights change the fit


@pytest.mark.parametrize("policy", [DataPolicy("window", window_rows=150),
                                    DataPolicy("decay", half_life_rows=60.0)])
def test_reference_reads_the_policys_rows(policy):
    data = dataset(policy, (120, 80, 60), seed=5)
    model = InverseMap(spec("single"), np.ones(N_IN), seed=0)
    w = np.ones(len(data.rows)) if data.weights is None else data.weights
    W, b = reference_map(model, data)
    W_np, b_np = numpy_wls(data.rows, w)
    np.testing.assert_allclose(W, W_np, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(b, b_np, rtol=1e-7, atol=1e-9)


# --- the training's loss and its validation split ------------------------------------------------

def params(batch_size: int = 256, batch_block: int = 1) -> TrainParams:
    return TrainParams(lr=1e-3, val_fraction=0.25, patience=3, batch_size=batch_size,
                       batch_block=batch_block)


@pytest.mark.parametrize("ann,activation,block", [("multi", "linear", 1), ("single", "linear", 1),
                                                  ("multi", "linear", 8), ("multi", "tanh", 1),
                                                  ("single", "logistic", 1)])
def test_training_loss_is_the_weighted_loss(ann, activation, block):
    """One minibatch of every training row: the epoch's training loss is the loss at the
    starting weights, the validation loss of the start the same on the validation rows;
    both the hand-computed weighted MSE (weights scaled to any mean: the loss is the same)."""
    rows = random_rows(200, 11)
    w = 3.0 * 0.5 ** (np.arange(199, -1, -1) / 30.0)
    model = InverseMap(spec(ann, activation), np.exp(np.linspace(-1, 1, N_IN)), seed=4)
    start = InverseMap(spec(ann, activation), np.exp(np.linspace(-1, 1, N_IN)), seed=4)
    p = params(batch_block=block)
    result = train_rows(model, rows, 1, p, seed=9, weights=w)
    _, val_idx, train_idx = _split(len(rows), p, 9)
    val, tr = val_idx.numpy(), train_idx.numpy()
    assert result.initial_val_loss == pytest.approx(weighted_mse(start, rows[val], w[val]),
                                                    rel=1e-6)
    assert result.train_loss[0] == pytest.approx(weighted_mse(start, rows[tr], w[tr]), rel=1e-6)
    unweighted = weighted_mse(start, rows[val], np.ones(len(val)))
    assert result.initial_val_loss != pytest.approx(unweighted, rel=1e-3)


def test_weighted_moment_gradient_is_the_weighted_mse_gradient():
    """The linear map's loss and gradient off the Gram matrix of rows scaled by sqrt(w) are
    autograd's of sum w e^2 / (rows x muscles) (weights of mean 1: train_rows')."""
    rows = random_rows(40, 2)
    w = 0.5 ** (np.arange(39, -1, -1) / 10.0)
    w = w / w.mean()
    model = InverseMap(spec("multi"), np.exp(np.linspace(-1, 1, N_IN)), seed=1)
    mom = Moments.of(model)
    rw = rows.double() * torch.from_numpy(np.sqrt(w))[:, None]
    S, yy = mom.blocks((rw.T @ rw).numpy().ravel())
    p = Params.from_model_layout(model, model.flat.detach())
    grad = Params.like(model)
    sse = moment_sse_and_grads(p, S, yy, mom.n_in, grad, n_rows=float(len(rows)))

    theta = torch.from_numpy(p.flat.copy()).requires_grad_()
    q = Params.like(model, theta)  # views of theta, autograd through them
    x = rows.double()[:, :N_IN] / model.scale.double()
    y = rows.double()[:, N_IN + 1 :]
    ins, outs = model.in_idx, model.out_idx
    total = 0.0
    for g in range(ins.shape[0]):
        xg = torch.cat([x[:, ins[g]], torch.ones(len(rows), 1, dtype=torch.float64)], dim=1)
        pred = xg @ q.a1[g] @ q.w2[g] + q.b2[g]
        total = total + (torch.from_numpy(w)[:, None] * (pred - y[:, outs[g]]) ** 2).sum()
    (total / (len(rows) * N_MUSCLES)).backward()
    assert sse == pytest.approx(float(total.detach()), rel=1e-9)
    np.testing.assert_allclose(grad.flat, theta.grad.numpy(), rtol=1e-7, atol=1e-12)


def test_window_validation_split_is_drawn_from_the_window():
    data = dataset(DataPolicy("window", window_rows=80), (100, 60), seed=3)
    model = InverseMap(spec("multi"), np.ones(N_IN), seed=0)
    p = params()
    result = train_rows(model, data.rows, 0, p, seed=5, weights=data.weights)
    _, val_idx, _ = _split(80, p, 5)
    newest = torch.cat([random_rows(100, 3), random_rows(60, 4)])[-80:]
    val = newest[val_idx.numpy()]
    assert result.initial_val_loss == pytest.approx(weighted_mse(model, val, np.ones(len(val))),
                                                    rel=1e-6)


def test_keep_all_training_is_unchanged_by_unit_weights_absent():
    """No weights is the paper's training, bit for bit; a decay policy's weights change it."""
    rows = random_rows(200, 6)
    a = InverseMap(spec("multi"), np.ones(N_IN), seed=2)
    b = InverseMap(spec("multi"), np.ones(N_IN), seed=2)
    c = InverseMap(spec("multi"), np.ones(N_IN), seed=2)
    train_rows(a, rows, 3, params(batch_size=32), seed=1)
    train_rows(b, rows, 3, params(batch_size=32), seed=1, weights=None)
    train_rows(c, rows, 3, params(batch_size=32), seed=1,
               weights=0.5 ** (np.arange(199, -1, -1) / 30.0))
    assert torch.equal(a.flat, b.flat)
    assert not torch.equal(a.flat, c.flat)


def test_learnable_ceiling_trains_on_the_policys_weights(monkeypatch):
    seen = {}

    def fake(model, rows, epochs, params, seed, weights=None):
        seen["rows"], seen["weights"] = rows, weights
        return None

    monkeypatch.setattr(ceiling_mod, "train_rows", fake)
    data = dataset(DataPolicy("decay", half_life_rows=10.0), (30,))
    ann = Ann(hidden_single=8, hidden_multi=3, lr=1e-3, val_fraction=0.2, patience=2,
              batch_size=32, batch_block=1, epochs_babble=1, epochs_refine=1)
    ceiling_mod.learnable_ceiling(data.rows, spec("multi"), np.ones(N_IN),
                                  Ceiling((0,), "tanh", 12, 1, 32), ann, 0, "E2H", "p2p",
                                  Configuration(True, True, "multi", data="decay"),
                                  weights=data.weights)
    assert seen["rows"] is data.rows or torch.equal(seen["rows"], data.rows)
    np.testing.assert_array_equal(seen["weights"], data.weights)


# --- the policy as a factor of configurations ----------------------------------------------------

def test_policy_names():
    assert Configuration(True, True, "multi").name == "fb1-tac1-multi"
    for conf in (Configuration(True, True, "multi", data="window"),
                 Configuration(False, True, "hybrid", "tanh", "decay")):
        assert Configuration.parse(conf.name) == conf
    assert Configuration(True, True, "multi", data="window").name == "fb1-tac1-multi-window"
    name = Configuration(False, True, "hybrid", "tanh", "decay").name
    assert name == "fb0-tac1-hybrid-tanh-decay"
    assert "data" not in Configuration(True, True, "multi").as_dict()
    assert Configuration(True, True, "multi", data="decay").as_dict()["data"] == "decay"
    for bad in ("fb1-tac1-multi-keep_all", "fb1-tac1-multi-window-tanh", "fb1-tac1-multi-x",
                "fb1-tac1-multi-window-window"):
        with pytest.raises(ConfigError, match="bad configuration name"):
            Configuration.parse(bad)


def test_tables_get_a_data_column_only_with_a_policy():
    from g2p.analysis.stats import CONFIG_COLS, config_cols, stack_runs
    from g2p.analysis.tables import FORWARD_SCHEMA, configuration_name, labelled

    paper = Configuration(True, False, "multi").as_dict()
    window = Configuration(True, False, "multi", data="window").as_dict()
    assert labelled(FORWARD_SCHEMA, paper) == FORWARD_SCHEMA
    schema = labelled(FORWARD_SCHEMA, window)
    keys = list(schema)
    assert keys[keys.index("ann") + 1] == "data"
    row = {k: None for k in FORWARD_SCHEMA} | {"curriculum": "E2H", "task": "p2p", "seed": 0}
    a = pl.DataFrame([{**row, **paper}], schema=FORWARD_SCHEMA)
    b = pl.DataFrame([{**row, **window}], schema=schema)
    assert "data" not in stack_runs([a, a]).columns
    both = stack_runs([a, b])
    assert both["data"].to_list() == ["keep_all", "window"]
    assert config_cols(both, CONFIG_COLS)[-1] == "data"
    names = both.select(configuration_name(both).alias("n"))["n"].to_list()
    assert names == ["fb1-tac0-multi", "fb1-tac0-multi-window"]


# --- the settings and their errors ---------------------------------------------------------------

def one_error(cfg: dict, *needles: str) -> None:
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    line = error_line(err.value)
    assert "\n" not in line
    for n in needles:
        assert n in line, f"{n!r} not in {line!r}"


def test_default_config_has_the_papers_policy(settings):
    assert settings.learn.data == DataPolicy()
    assert all(c.data == "keep_all" for c in settings.study.configurations)


def test_policy_settings_and_default(cfg):
    from g2p import settings as settings_mod

    c = copy.deepcopy(cfg)
    c["learn"]["data"] = {"policy": "window", "window_rows": 500, "half_life_rows": 200.0}
    c["study"]["configurations"] = [{"feedback": True, "tactile": False, "ann": "multi"},
                                    {"feedback": True, "tactile": False, "ann": "multi",
                                     "data": "keep_all"},
                                    {"feedback": True, "tactile": False, "ann": "multi",
                                     "data": "decay"}]
    s = settings_mod.from_config(validate(c))
    assert [x.name for x in s.study.configurations] == [
        "fb1-tac0-multi-window", "fb1-tac0-multi", "fb1-tac0-multi-decay"]
    assert s.learn.data.of("decay") == DataPolicy("decay", 500, 200.0)


@pytest.mark.parametrize("data,needle", [
    ({"policy": "forget"}, "learn.data.policy"),
    ({"policy": "window"}, "learn.data.window_rows"),
    ({"policy": "window", "window_rows": 0}, "learn.data.window_rows"),
    ({"policy": "decay"}, "learn.data.half_life_rows"),
    ({"policy": "decay", "half_life_rows": -1.0}, "learn.data.half_life_rows"),
    ({"policy": "keep_all", "window": 10}, "learn.data"),
    ({"window_rows": 10}, "learn.data"),
])
def test_bad_policy_is_one_error_naming_the_key(cfg, data, needle):
    c = copy.deepcopy(cfg)
    c["learn"]["data"] = data
    one_error(c, needle)


def test_configuration_policy_errors_name_the_key(cfg):
    c = copy.deepcopy(cfg)
    c["study"]["configurations"][0]["data"] = "forget"
    one_error(c, "study.configurations.0.data")
    c = copy.deepcopy(cfg)
    c["study"]["configurations"][0]["data"] = "window"  # no learn.data.window_rows
    one_error(c, "learn.data.window_rows")


def test_row_width_of_the_examples():
    assert random_rows(3, 0).shape == (3, row_width(QUADRUPED))


def test_comparisons_run_within_each_policy():
    from g2p.analysis.stats import COMPARISONS, policy_comparisons

    assert policy_comparisons(COMPARISONS, ["keep_all"]) == COMPARISONS
    comps = policy_comparisons(COMPARISONS, ["keep_all", "window"])
    by_name = {c.name: c for c in comps}
    assert by_name["feedback"].level_a.filters["data"] == "keep_all"
    assert by_name["feedback_window"].level_b.filters == {
        "feedback": False, "tactile": False, "ann": "multi", "data": "window"}
    versus = by_name["data_window_fb1-tac0-multi"]
    assert versus.level_a.filters["data"] == "window"
    assert versus.level_b.filters["data"] == "keep_all"
    assert all(c.level_a.filters.get("data") and c.level_b.filters.get("data") for c in comps)


def test_survival_of_a_policy_is_its_own_curve(tmp_path):
    """The injury study's recovery curves: a window policy's runs are their own group, named
    in full, in the colour of the paper's policy and their own line style."""
    from g2p.analysis import injury
    from g2p.analysis.figures import injury_survival_figure
    from g2p.analysis.stats import stack_runs

    def recovery(refinements: list[int | None]) -> pl.DataFrame:
        return pl.DataFrame([{"curriculum": "injury", "task": "cyclical", "feedback": True,
                              "tactile": False, "ann": "multi", "seed": s, "stage": 2,
                              "case": "weak", "baseline_rmse_rad": 0.1, "threshold_rad": 0.11,
                              "recovered": r is not None, "refinements": r, "censored_at": 4}
                             for s, r in enumerate(refinements)], schema=injury.RECOVERY_SCHEMA)

    paper = recovery([0, 2, None])
    cols = paper.columns
    window = recovery([1, 1, 1]).with_columns(data=pl.lit("window")).select(
        *cols[:5], "data", *cols[5:])
    surv = injury.survival(stack_runs([paper, window]))
    med = {r["data"]: r["median"] for r in injury.survival_medians(surv).iter_rows(named=True)}
    assert med == {"keep_all": 2.0, "window": 1.0}
    fig = injury_survival_figure(surv, "cyclical", tmp_path / "survival_cyclical")
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()
             if not ln.get_label().startswith("_")}
    assert sorted(lines) == ["fb1-tac0-multi", "fb1-tac0-multi-window"]
    assert lines["fb1-tac0-multi-window"].get_linestyle() == "-."
    assert lines["fb1-tac0-multi-window"].get_color() == lines["fb1-tac0-multi"].get_color()
