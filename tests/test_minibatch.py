"""Tests of the compiled row-by-row epoch (``g2p.learning.minibatch``, ``ann.batch_block: 1``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from g2p.learning import minibatch
from g2p.learning.moments import (
    Moments,
    Params,
    compiled_row_epochs,
    numpy_epochs,
    row_batches,
    row_width,
)
from g2p.learning.net import InverseMap, NetSpec, input_scale
from g2p.learning.training import TrainParams, sample_rows, train_rows
from g2p.names import QUADRUPED

# the quadruped's layout, as the tests name it
N_ROW = row_width(QUADRUPED)
N_MUSCLES = QUADRUPED.n_muscles

N_IN = 28
ARCHS = [("single", False), ("single", True), ("multi", True), ("hybrid", True)]


#: Bitwise reproducibility needs one torch thread (conftest.py).
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def spec(ann: str, tactile: bool) -> NetSpec:
    return NetSpec(ann=ann, tactile=tactile, hidden_single=24, hidden_multi=6, layout=QUADRUPED)


def params(**kw) -> TrainParams:
    base = dict(lr=1e-2, val_fraction=0.2, patience=5, batch_size=32)
    return TrainParams(**{**base, **kw})


def dyadic_rows(n: int, seed: int) -> torch.Tensor:
    """Random rows on a grid of 1/8 within +-8: every product and every sum of a batch's
    products is exact in float32, so the numpy path's float32 Gram matrix is exact too and
    the two paths differ only in the order of the float64 sums after it."""
    rng = np.random.default_rng(seed)
    X = rng.integers(-64, 65, size=(n, N_IN)) / 8.0
    X[:, :4] += 2.0  # offsets, as real kinematics have
    Y = rng.integers(-64, 65, size=(n, N_MUSCLES)) / 8.0
    return sample_rows(X, Y)


def one_epoch(kind: str, model: InverseMap, rows: torch.Tensor, p: TrainParams,
              seed: int) -> tuple[float, int, np.ndarray, np.ndarray, np.ndarray]:
    """One epoch from a warm Adam state (step 3, random moments) on the numpy path
    (``row_batches``, the per-batch numpy code ``train_rows`` used before) or the compiled
    one, both drawing the epoch's order from the same seeded generator."""
    mom = Moments.of(model)
    n = rows.shape[0]
    train_idx = torch.randperm(n, generator=torch.Generator().manual_seed(0))[n // 5 :]
    gen = torch.Generator().manual_seed(seed)
    w = Params.from_model_layout(model, model.flat.detach())
    rng = np.random.default_rng(1)
    m = rng.normal(0, 1e-2, w.flat.shape)
    v = rng.uniform(0, 1e-3, w.flat.shape)
    if kind == "numpy":
        epoch = numpy_epochs(row_batches(rows, train_idx, p, mom, gen), p.lr, mom, model,
                              w, m, v)
    else:
        epoch = compiled_row_epochs(rows, train_idx, p, mom, gen, model, w, m, v)
    total, step = epoch(3)
    return total, step, w.flat, m, v


@pytest.mark.parametrize("ann,tactile", ARCHS)
@pytest.mark.parametrize("n", [1000, 1013])  # 800 training rows: 25 full batches, or a short one
def test_compiled_epoch_equals_numpy_epoch(ann, tactile, n):
    s = spec(ann, tactile)
    rows = dyadic_rows(n, seed=2)
    model = InverseMap(s, input_scale(rows[:, :N_IN].numpy()), seed=3)
    p = params()
    want = one_epoch("numpy", model, rows, p, seed=4)
    got = one_epoch("compiled", model, rows, p, seed=4)
    assert got[1] == want[1] == 3 + -(-(n - n // 5) // p.batch_size)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-9)
    for g, w in zip(got[2:], want[2:], strict=True):
        assert np.max(np.abs(g - w)) <= 1e-9 * np.max(np.abs(w))
    start = Params.from_model_layout(model, model.flat.detach()).flat
    assert np.max(np.abs(got[2] - start)) > 1e-3  # the epoch moved the weights


def test_compiled_epoch_near_numpy_epoch_on_float32_data():
    """On generic float32 rows the numpy path's float32 Gram matrix rounds; the compiled
    path sums in float64, so the two agree to float32 rounding, not bit for bit."""
    s = spec("multi", True)
    rng = np.random.default_rng(5)
    rows = sample_rows(rng.normal(size=(1000, N_IN)) * 3 + 1, rng.normal(size=(1000, 12)))
    model = InverseMap(s, input_scale(rows[:, :N_IN].numpy()), seed=3)
    want = one_epoch("numpy", model, rows, params(), seed=4)
    got = one_epoch("compiled", model, rows, params(), seed=4)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-5)
    np.testing.assert_allclose(got[2], want[2], rtol=1e-4, atol=1e-6)


def rows_and_split(n: int, seed: int, p: TrainParams) -> tuple[torch.Tensor, torch.Tensor]:
    """Random rows, and the training rows ``train_rows`` splits off with ``seed``."""
    rng = np.random.default_rng(7)
    rows = sample_rows(rng.normal(size=(n, N_IN)), rng.normal(size=(n, N_MUSCLES)))
    perm = torch.randperm(n, generator=torch.Generator().manual_seed(seed))
    return rows, perm[round(p.val_fraction * n) :]


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("col", [0, N_ROW - 1])  # an input, a target
def test_non_finite_training_row_raises(bad, col):
    s = spec("multi", True)
    p = params()
    rows, train_idx = rows_and_split(500, seed=4, p=p)
    rows[train_idx[123], col] = bad  # in the training split: seen first by the compiled loop
    model = InverseMap(s, torch.ones(N_IN), seed=3)
    with pytest.raises(ValueError, match="training samples are not finite"):
        train_rows(model, rows, 2, p, seed=4)


@pytest.mark.parametrize("ann,tactile", [("single", True), ("multi", True)])
def test_same_seed_same_bits(ann, tactile):
    s = spec(ann, tactile)
    rows, _ = rows_and_split(3000, seed=4, p=params())
    out = []
    for _ in range(2):
        model = InverseMap(s, input_scale(rows[:, :N_IN].numpy()), seed=3)
        res = train_rows(model, rows, 5, params(), seed=4)
        out.append((model.flat.clone(), model.adam.exp_avg.clone(), model.adam.exp_avg_sq.clone(),
                    model.adam.step, res.train_loss, res.val_loss))
    a, b = out
    assert all(torch.equal(x, y) for x, y in zip(a[:3], b[:3], strict=True))
    assert a[3:] == b[3:]


@pytest.mark.parametrize("ann,tactile", ARCHS)
def test_narrow_and_wide_loops_give_the_same_bits(ann, tactile):
    """``row_epoch`` picks one of two loop forms by the groups' width; both sum every
    quantity in the same order, so either gives the same epoch bit for bit."""
    s = spec(ann, tactile)
    rows, train_idx = rows_and_split(1013, seed=4, p=params())
    model = InverseMap(s, input_scale(rows[:, :N_IN].numpy()), seed=3)
    mom = Moments.of(model)
    order = train_idx[torch.randperm(len(train_idx), generator=torch.Generator().manual_seed(1))]
    start = Params.from_model_layout(model, model.flat.detach()).flat
    out = []
    for kernel in (minibatch._epoch_narrow, minibatch._epoch_wide):
        theta, m, v = start.copy(), np.zeros_like(start), np.zeros_like(start)
        total, step, ok = kernel(rows.numpy(), order.numpy(), 32, mom.cols, mom.z,
                                 np.arange(N_IN + 1, N_ROW), mom.n_in, model.w1.shape[2],
                                 theta, m, v, 0, 1e-2, 0.9, 0.999, 1e-8)
        assert ok and step == 26
        out.append((total, theta, m, v))
    assert out[0][0] == out[1][0]
    for a, b in zip(out[0][1:], out[1][1:], strict=True):
        np.testing.assert_array_equal(a, b)
