"""The nonlinear inverse map (``ann.activation`` tanh, logistic): training, the compiled
controller against the torch net and the plain reference, the compiled trial against the
Python loop, the setting's errors, and a short curriculum with its checkpoint."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from g2p import settings as settings_mod
from g2p.body.cases import load_case
from g2p.body.sim import run_closed_loop
from g2p.config import ConfigError, validate
from g2p.config import load as load_config
from g2p.learning import curriculum as learn
from g2p.learning import perform
from g2p.learning.checkpoint import load_checkpoint, save_checkpoint
from g2p.learning.controller import load_affine, save_affine
from g2p.learning.net import InverseMap, NetSpec, input_scale, predict, predict64, to_affine
from g2p.learning.nonlinear import (
    NetWeights,
    NonlinearController,
    reference_controls,
    reference_inputs,
)
from g2p.learning.reference import least_squares_affine
from g2p.learning.training import TrainParams, sample_rows, train_rows
from g2p.names import QUADRUPED

N_IN, N_MUSCLES, N_JOINTS, N_TOUCH = (QUADRUPED.n_inputs, QUADRUPED.n_muscles,
                                      QUADRUPED.n_joints, QUADRUPED.n_touch)
DT = 0.005
GAINS = (3.0, 0.7, 0.02)
ACTIVATIONS = ("tanh", "logistic")


#: Bitwise reproducibility needs one torch thread (conftest.py).
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def spec(ann: str, tactile: bool, activation: str) -> NetSpec:
    return NetSpec(ann=ann, tactile=tactile, hidden_single=24, hidden_multi=6,
                   layout=QUADRUPED, activation=activation)


def saturating_plant(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Activations a saturating function of the inputs (no affine map fits it)."""
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, N_IN)) * np.linspace(0.1, 3.0, N_IN) + np.linspace(-1, 1, N_IN)
    A = np.random.default_rng(100).normal(size=(N_IN, N_MUSCLES)) * 0.5
    Z = (X - np.linspace(-1, 1, N_IN)) / np.linspace(0.1, 3.0, N_IN)
    return X, 0.5 + 0.4 * np.tanh(Z @ A)


@pytest.mark.parametrize("activation", ACTIVATIONS)
def test_nonlinear_net_beats_the_least_squares_affine_fit(activation):
    """On held-out rows of a saturating plant the nonlinear net is closer than the best
    affine map of the same rows (what any linear net could reach)."""
    X, Y = saturating_plant(12_000, 0)
    n_fit = 10_000
    rows = sample_rows(X[:n_fit], Y[:n_fit])
    s = spec("single", True, activation)
    model = InverseMap(s, input_scale(X[:n_fit]), seed=1)
    result = train_rows(model, rows, 60, TrainParams(lr=1e-2, val_fraction=0.2, patience=5,
                                                     batch_size=256), seed=2)
    assert result.best_val_loss < result.initial_val_loss
    W, b = least_squares_affine(rows, s)
    X_test, Y_test = X[n_fit:], Y[n_fit:]
    affine = np.mean((X_test @ W.T + b - Y_test) ** 2)
    net = np.mean((predict(model, X_test) - Y_test) ** 2)
    assert net < 0.5 * affine


def test_training_is_deterministic_and_restores_the_best_weights():
    X, Y = saturating_plant(3000, 1)
    rows = sample_rows(X, Y)
    params = TrainParams(lr=1e-2, val_fraction=0.2, patience=2, batch_size=128)

    def fit(seed: int) -> tuple[InverseMap, object]:
        model = InverseMap(spec("multi", True, "tanh"), input_scale(X), seed=1)
        return model, train_rows(model, rows, 8, params, seed=seed)

    (a, ra), (b, _), (c, _) = fit(5), fit(5), fit(6)
    assert torch.equal(a.flat, b.flat) and torch.equal(a.adam.exp_avg, b.adam.exp_avg)
    assert not torch.equal(a.flat, c.flat)
    assert a.flat.dtype == torch.float32
    assert ra.best_val_loss == min([ra.initial_val_loss, *ra.val_loss])


def test_nonlinear_net_has_no_affine_export():
    model = InverseMap(spec("multi", True, "tanh"), np.ones(N_IN), seed=0)
    with pytest.raises(ValueError, match="not affine"):
        to_affine(model)


def trial_data(n_steps: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return {"q_des": rng.normal(size=(n_steps, N_JOINTS)),
            "dq_des": rng.normal(size=(n_steps, N_JOINTS)),
            "ddq_des": rng.normal(size=(n_steps, N_JOINTS)),
            "q_meas": rng.normal(size=(n_steps, N_JOINTS)),
            "touch_meas": rng.uniform(0, 5, size=(n_steps, N_TOUCH))}


def stepped(ctl: NonlinearController, d: dict) -> np.ndarray:
    """Drive the controller like the simulator: measurement buffers overwritten every step."""
    q, touch, out = np.zeros(N_JOINTS), np.zeros(N_TOUCH), np.zeros(N_MUSCLES)
    acts = np.empty((len(d["q_des"]), N_MUSCLES))
    for t in range(len(acts)):
        q[:] = d["q_meas"][t]
        touch[:] = d["touch_meas"][t]
        ctl.step(t, q, touch, out)
        acts[t] = out
    return acts


@pytest.mark.parametrize("activation", ACTIVATIONS)
@pytest.mark.parametrize("ann,tactile", [("single", True), ("multi", True), ("hybrid", True),
                                         ("multi", False)])
@pytest.mark.parametrize("feedback", [False, True])
def test_compiled_controller_gives_the_torch_nets_activations(activation, ann, tactile,
                                                              feedback):
    """Step by step, with feedback and touch, the compiled controller's activations are the
    torch net's forward pass on the same input vectors (float32 and float64), and the plain
    reference's."""
    rng = np.random.default_rng(7)
    model = InverseMap(spec(ann, tactile, activation), rng.uniform(0.3, 3.0, N_IN), seed=4)
    with torch.no_grad():  # weights of a trained net's size, not of its initialisation
        model.flat.mul_(3.0)
    net = NetWeights.of(model)
    d = trial_data(40, 8)
    ctl = NonlinearController(net, d["q_des"], d["dq_des"], d["ddq_des"], DT, feedback, GAINS,
                              tactile)
    acts = stepped(ctl, d)
    args = (d["q_des"], d["dq_des"], d["ddq_des"], d["q_meas"], d["touch_meas"], DT, feedback,
            GAINS, tactile)
    xs = reference_inputs(N_IN, *args)
    with torch.no_grad():
        torch32 = model(torch.as_tensor(xs)).double().numpy()
    np.testing.assert_allclose(acts, torch32, rtol=0, atol=1e-6)
    np.testing.assert_allclose(acts, predict64(model, xs), rtol=0, atol=1e-12)
    np.testing.assert_allclose(acts, reference_controls(net, *args), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ctl.commanded_velocity(), xs[-1, N_JOINTS : 2 * N_JOINTS])
    if tactile:  # the touch the net saw at the last step is the reading of the one before
        np.testing.assert_array_equal(xs[-1, 3 * N_JOINTS :], d["touch_meas"][-2])


def test_feedback_and_touch_change_the_controls():
    model = InverseMap(spec("multi", True, "tanh"), np.ones(N_IN), seed=4)
    net, d = NetWeights.of(model), trial_data(10, 9)
    runs = {(fb, tac): stepped(NonlinearController(net, d["q_des"], d["dq_des"], d["ddq_des"],
                                                   DT, fb, GAINS, tac), d)
            for fb in (False, True) for tac in (False, True)}
    assert len({r.tobytes() for r in runs.values()}) == 4
    # step 0: no previous touch, no previous error, so touch changes nothing yet
    np.testing.assert_array_equal(runs[False, False][0], runs[False, True][0])


@pytest.fixture(scope="module")
def floor(settings):
    return load_case(settings, "floor")


def a_net(activation: str = "tanh", tactile: bool = True) -> NetWeights:
    model = InverseMap(spec("multi", tactile, activation), np.full(N_IN, 2.0), seed=11)
    with torch.no_grad():
        model.b2.fill_(0.4)
    return NetWeights.of(model)


@pytest.mark.parametrize("activation", ACTIVATIONS)
@pytest.mark.parametrize("feedback,tactile", [(True, True), (True, False), (False, True)])
def test_compiled_trial_equals_the_python_loop(settings, floor, activation, feedback, tactile):
    """The compiled trial loop is, bit for bit, the trial ``run_closed_loop`` gives stepping
    the same controller from Python."""
    from g2p.learning.closed_loop import run_nonlinear

    net = a_net(activation, tactile)
    target = perform.task_trajectory(settings.task.cyclical, "floor", 0, backward=False,
                                     dt=floor.dt, layout=QUADRUPED)
    n = 400

    def controller() -> NonlinearController:
        return NonlinearController(net, target.q, target.dq, target.ddq, floor.dt, feedback,
                                   settings.feedback.gains, tactile)

    fast_ctl, slow_ctl = controller(), controller()
    fast = run_nonlinear(floor, fast_ctl, n)
    slow = run_closed_loop(floor, slow_ctl.step, n)
    for name in ("time", "q", "dq", "ddq", "touch", "act", "torso_z"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    np.testing.assert_array_equal(fast_ctl.state, slow_ctl.state)
    assert fast_ctl.steps_taken == slow_ctl.steps_taken == n


def test_open_loop_attempt_equals_the_closed_loop(settings, floor):
    """Without feedback and touch a nonlinear attempt runs open loop: the same trial, bitwise,
    as stepping the controller in the Python loop."""
    from g2p.config import Configuration

    net = a_net("logistic", tactile=False)
    target = perform.task_trajectory(settings.task.cyclical, "floor", 0, backward=False,
                                     dt=floor.dt, layout=QUADRUPED)
    conf = Configuration(feedback=False, tactile=False, ann="multi")
    fast = perform.attempt(floor, net, conf, settings.feedback, target, "test")
    ctl = NonlinearController(net, target.q, target.dq, target.ddq, floor.dt, False,
                              (0.0, 0.0, 0.0), False)
    slow = run_closed_loop(floor, ctl.step, len(target))
    for name in ("time", "q", "dq", "ddq", "touch", "act", "torso_z"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_unknown_activation_is_a_config_error_naming_the_key(cfg, config_path, tmp_path):
    bad = copy.deepcopy(cfg)
    bad["ann"]["activation"] = "relu"
    with pytest.raises(ConfigError, match=r"ann\.activation.*relu.*linear"):
        validate(bad)
    override = tmp_path / "relu.yaml"
    override.write_text("ann: {activation: relu}\n")
    with pytest.raises(ConfigError, match=r"ann\.activation"):
        load_config(config_path, override)
    with pytest.raises(ConfigError, match=r"ann\.activation.*relu"):  # the library's check
        spec("multi", True, "relu")
    with pytest.raises(ConfigError, match=r"ann\.activation"):  # settings from an unchecked dict
        settings_mod.from_config({"ann": bad["ann"]})


def test_the_default_is_linear(cfg):
    assert cfg["ann"]["activation"] == "linear"
    no_key = {k: v for k, v in cfg["ann"].items() if k != "activation"}
    assert settings_mod.from_config({"ann": no_key}).ann.activation == "linear"
    assert NetSpec("multi", True, 24, 6, QUADRUPED).activation == "linear"


def test_linear_checkpoint_is_written_and_read_without_the_field(tmp_path):
    """A linear net's checkpoint is the file it was before the setting (no ``activation``);
    a checkpoint without it loads linear."""
    model = InverseMap(spec("multi", True, "linear"), np.ones(N_IN), seed=0)
    save_checkpoint(model, tmp_path / "model.pt", {})
    payload = torch.load(tmp_path / "model.pt", weights_only=True)
    assert "activation" not in payload["spec"]
    assert load_checkpoint(tmp_path / "model.pt")[0].spec.activation == "linear"


def test_exported_file_of_a_nonlinear_net_holds_the_reference_only(tmp_path):
    W, b = np.ones((N_MUSCLES, N_IN)), np.zeros(N_MUSCLES)
    save_affine(tmp_path / "affine.npz", None, None, W, b, {"seed": 1, "activation": "tanh"})
    np.testing.assert_array_equal(load_affine(tmp_path / "affine.npz", {"seed": 1},
                                              reference=True)[0], W)
    with pytest.raises(ValueError, match="holds no affine map.*tanh"):
        load_affine(tmp_path / "affine.npz", {"seed": 1})


@pytest.fixture(scope="module")
def short_tanh_cfg(cfg) -> dict:
    """test_learn.py's short curriculum (2 s babbling, 1 s tasks, one refinement, air then
    floor) with tanh hidden units."""
    c = copy.deepcopy(cfg)
    c["babble"]["duration_s"] = 2.0
    c["task"]["cyclical"]["duration_s"] = 1.0
    c["learn"]["refinements"] = 1
    c["ann"].update(epochs_babble=3, epochs_refine=2, activation="tanh")
    c["curricula"] = {"short": ["air", "floor"]}
    return c


@pytest.fixture(scope="module")
def short_tanh(short_tanh_cfg) -> settings_mod.Settings:
    return settings_mod.from_config(short_tanh_cfg)


@pytest.mark.parametrize("conf_name", ["fb1-tac1-multi-tanh", "fb0-tac0-single-tanh"])
def test_a_nonlinear_curriculum_runs_and_its_checkpoint_round_trips(short_tanh, short_tanh_cfg,
                                                                   conf_name, tmp_path):
    import polars as pl

    from g2p.config import Configuration
    from g2p.pipeline.jobs import backward_job

    conf = Configuration.parse(conf_name)
    r = learn.run_curriculum(short_tanh, "short", "cyclical", conf, seed=3)
    assert r.model.spec.activation == "tanh"
    assert [a.case for a in r.backward] == ["air", "floor"]
    assert all(np.isfinite(a.rmse_rad) and a.rmse_rad > 0 for a in r.forward + r.backward)
    save_checkpoint(r.model, tmp_path / "model.pt", {"seed": 3})
    back, meta = load_checkpoint(tmp_path / "model.pt", {"seed": 3})
    assert back.spec == r.model.spec and meta == {"seed": 3}
    for name, tensor in r.model.state_dict().items():
        assert torch.equal(back.state_dict()[name], tensor), name
    assert torch.equal(back.adam.exp_avg, r.model.adam.exp_avg)
    # the reloaded net drives the same backward test, bit for bit
    bodies = [load_case(short_tanh, c) for c in ("air", "floor")]
    again = perform.backward(short_tanh, bodies, NetWeights.of(back), conf, "cyclical", 3)
    assert [a.rmse_rad for a in again] == [a.rmse_rad for a in r.backward]
    # the pipeline's backward job reads the net from the checkpoint, the reference from the
    # exported file (which has no affine map)
    labels = {"curriculum": "short", "task": "cyclical", **conf.as_dict(), "seed": 3}
    save_checkpoint(r.model, tmp_path / "run.pt", {**labels, "stage": 1})
    save_affine(tmp_path / "affine.npz", None, None, *r.reference_map,
                {**labels, "activation": "tanh"})
    job = (short_tanh_cfg, "short", "cyclical", conf.name, 3, tmp_path / "affine.npz",
           tmp_path / "errors.parquet", tmp_path / "trials.parquet")
    backward_job(*job, model=tmp_path / "run.pt")
    errors = pl.read_parquet(tmp_path / "errors.parquet")
    assert errors["rmse_rad"].to_list() == [a.rmse_rad for a in r.backward]
    assert errors["lsq_rmse_rad"].to_list() == [a.rmse_rad for a in r.reference]
    with pytest.raises(ValueError, match="holds no affine map"):
        backward_job(*job)
