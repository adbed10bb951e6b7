"""The authors' protocol as settings (config/authors.yaml): each does what its key says, and a
bad value is a config error naming the key. The defaults are the study's (their bits are
checked by the tiny and quick presets against main, ``g2p compare``)."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.signal import filtfilt

from g2p import settings as settings_mod
from g2p.body.cases import load_case
from g2p.config import ConfigError, Configuration, rng
from g2p.learning import curriculum as learn
from g2p.learning.babble import scaling_babble
from g2p.learning.net import InverseMap, NetSpec, input_scale
from g2p.learning.perform import attempt, task_trajectory
from g2p.learning.tasks import p2p
from g2p.learning.training import TrainParams, sample_rows, train_rows
from g2p.names import LEGS, QUADRUPED

# the quadruped's layout, as the tests name it
N_KINEMATIC_INPUTS = QUADRUPED.n_kinematic_inputs

DT = 0.0025


@pytest.mark.parametrize(("path", "value"), [
    (("task", "p2p", "smoothing"), "gaussian"),
    (("task", "p2p", "refilter_second_pair"), "yes"),
    (("task", "p2p", "thigh_targets"), "per_seed"),
    (("ann", "single_row_stride"), 0),
    (("ann", "keep_start"), 1),
    (("ann", "reset_optimizer"), "no"),
    (("learn", "scaling_babbling"), "per_case"),
    (("learn", "scaling_seed"), -1),
    (("learn", "touch_scale"), "max"),
    (("learn", "targets"), "clipped"),
])
def test_bad_protocol_setting_names_its_key(fresh_cfg, path, value):
    d = fresh_cfg
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    with pytest.raises(ConfigError, match=r"\.".join(path)):
        settings_mod.validate(fresh_cfg)


def test_missing_protocol_setting_names_its_key(fresh_cfg):
    del fresh_cfg["learn"]["touch_scale"]
    with pytest.raises(ConfigError, match="touch_scale"):
        settings_mod.validate(fresh_cfg)


def _p2p(settings, **kw):
    return replace(settings.task.p2p, **kw)


def test_filtfilt_smoothing_is_scipys_and_the_second_pair_is_refiltered(settings):
    task = _p2p(settings, smoothing="filtfilt", smoothing_s=0.01, refilter_second_pair=True)
    d = p2p(task, DT, np.random.default_rng(4), QUADRUPED)
    raw = p2p(_p2p(settings, smoothing_s=0.0), DT, np.random.default_rng(4), QUADRUPED).q[:, :2]
    once = filtfilt(np.ones(4) / 4, 1.0, raw, axis=0)
    for i, leg in enumerate(LEGS):
        got = d.q[:, 2 * i : 2 * i + 2]
        want = filtfilt(np.ones(4) / 4, 1.0, once, axis=0) if leg in ("rf", "lb") else once
        np.testing.assert_array_equal(got, want)
    assert not np.array_equal(d.q[:, 0], d.q[:, 2])  # rb and rf differ


def test_per_run_thigh_targets_are_shared_by_cases_and_the_backward_test(settings):
    task = _p2p(settings, thigh_targets="per_run")
    runs = [task_trajectory(task, case, 5, backward, DT, layout=QUADRUPED)
            for case, backward in (("air", False), ("heavy", False), ("air", True))]
    for d in runs[1:]:
        np.testing.assert_array_equal(d.q[:, 0], runs[0].q[:, 0])  # the thigh's targets
        assert not np.array_equal(d.q[:, 1], runs[0].q[:, 1])  # the shin's are drawn anew
    other_seed = task_trajectory(task, "air", 6, False, DT, layout=QUADRUPED)
    assert not np.array_equal(other_seed.q[:, 0], runs[0].q[:, 0])
    per_case = [task_trajectory(settings.task.p2p, c, 5, False, DT, layout=QUADRUPED)
                for c in ("air", "heavy")]
    assert not np.array_equal(per_case[0].q[:, 0], per_case[1].q[:, 0])


def _rows(n=2000, seed=0):
    g = np.random.default_rng(seed)
    X = g.normal(size=(n, 28)).astype(np.float32)
    Y = (X[:, :12] * 0.1 + 0.5 + 0.01 * g.normal(size=(n, 12))).astype(np.float32)
    return X, sample_rows(X, Y)


def _params(**kw):
    return TrainParams(lr=0.01, val_fraction=0.2, patience=5, batch_size=32, **kw)


def test_single_net_on_every_nth_row_sees_a_twentieth(monkeypatch):
    X, rows = _rows()
    spec = NetSpec("single", True, 24, 6, QUADRUPED)
    seen = []
    real = torch.Tensor.index_select
    monkeypatch.setattr(torch.Tensor, "index_select",
                        lambda self, dim, idx: seen.append(len(idx)) or real(self, dim, idx))
    train_rows(InverseMap(spec, input_scale(X), 1), rows, 1, _params(row_stride=20), seed=2)
    # the validation rows: every 20th of 400; the training rows, every 20th of 1,600 (in
    # minibatches of at most 32)
    assert seen[0] == 20 and sum(seen[1:]) == 80


def test_without_the_start_as_candidate_the_first_epoch_is_kept_even_if_worse():
    X, rows = _rows()
    spec = NetSpec("multi", True, 24, 6, QUADRUPED)
    model = InverseMap(spec, input_scale(X), 1)
    train_rows(model, rows, 20, _params(), seed=2)  # near its optimum
    params = _params(keep_start=False, reset_optimizer=True)
    hot = TrainParams(lr=1.0, val_fraction=0.2, patience=5, batch_size=32, keep_start=False)
    for p in (params, hot):
        m = copy.deepcopy(model)
        r = train_rows(m, rows, 1, p, seed=3)
        assert r.best_epoch == 1 and r.best_val_loss == r.val_loss[0]
    worse = train_rows(copy.deepcopy(model), rows, 1, hot, seed=3)
    assert worse.val_loss[0] > worse.initial_val_loss  # kept although worse than the start
    kept = train_rows(copy.deepcopy(model), rows, 1, replace(hot, keep_start=True), seed=3)
    assert kept.best_epoch == 0 and kept.best_val_loss == kept.initial_val_loss


def test_reset_optimizer_starts_adam_afresh():
    X, rows = _rows()
    spec = NetSpec("multi", True, 24, 6, QUADRUPED)
    model = InverseMap(spec, input_scale(X), 1)
    train_rows(model, rows, 2, _params(), seed=2)
    steps = model.adam.step
    warm, fresh = copy.deepcopy(model), copy.deepcopy(model)
    # the epoch is kept either way (keep_start false), so its Adam state is the call's
    train_rows(warm, rows, 1, _params(keep_start=False), seed=3)
    train_rows(fresh, rows, 1, _params(keep_start=False, reset_optimizer=True), seed=3)
    n_batches = -(-1600 // 32)
    assert warm.adam.step == steps + n_batches and fresh.adam.step == n_batches
    assert not torch.equal(warm.flat, fresh.flat)


def test_touch_scaled_by_the_mean_of_the_four_spreads(bodies, settings):
    s = replace(settings, babble=replace(settings.babble, duration_s=2.0))
    trial = scaling_babble(s, "E2H", 0)
    per_sensor, mean = learn.input_scale(trial), learn.input_scale(trial, "mean")
    np.testing.assert_array_equal(per_sensor[:N_KINEMATIC_INPUTS], mean[:N_KINEMATIC_INPUTS])
    X = learn.samples(trial)[0].astype(np.float64)
    want = np.std(X[:, N_KINEMATIC_INPUTS:], axis=0).mean()
    assert want > 0 and np.all(mean[N_KINEMATIC_INPUTS:] == want)


def test_shared_scaling_babbling_is_one_for_every_run(settings):
    s = replace(settings, babble=replace(settings.babble, duration_s=1.0))
    shared = replace(s, learn=replace(s.learn, scaling_babbling="shared", scaling_seed=0))
    a, b = scaling_babble(shared, "E2H", 3), scaling_babble(shared, "H2E", 11)
    np.testing.assert_array_equal(a.act, b.act)
    assert not np.array_equal(scaling_babble(s, "E2H", 3).act, scaling_babble(s, "H2E", 11).act)


@pytest.mark.parametrize("conf", [Configuration(False, False, "single"),
                                  Configuration(True, True, "multi")], ids=lambda c: c.name)
def test_raw_targets_record_the_maps_unclipped_outputs(settings, conf):
    body = load_case(settings, "floor")
    target = task_trajectory(settings.task.cyclical, "floor", 0, False, body.dt, layout=QUADRUPED)
    W = rng(0, "test").normal(scale=0.5, size=(12, 28))
    b = np.full(12, 0.5)
    args = (body, (W, b), conf, settings.feedback, target, "test")
    applied, raw = attempt(*args), attempt(*args, raw_act=True)
    np.testing.assert_array_equal(applied.q, raw.q)  # the same physics: MuJoCo clamps
    assert raw.act.min() < 0 or raw.act.max() > 1
    np.testing.assert_array_equal(np.clip(raw.act, 0.0, 1.0), applied.act)
