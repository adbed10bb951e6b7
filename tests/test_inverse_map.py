"""Tests of the batched linear inverse map: learning, structure, warm starts, checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from g2p.config import ConfigError
from g2p.learning import moments
from g2p.learning.checkpoint import load_checkpoint, save_checkpoint
from g2p.learning.moments import (
    ADAM_BETAS,
    ADAM_EPS,
    Moments,
    Params,
    moment_sse_and_grads,
    row_width,
)
from g2p.learning.net import InverseMap, NetSpec, group_indices, input_scale, predict, to_affine
from g2p.learning.reference import least_squares_affine, least_squares_from_moments, row_moments
from g2p.learning.training import TrainParams, sample_rows, train
from g2p.names import N_LEGS, QUADRUPED

# the quadruped's layout, as the tests name it
N_ROW = row_width(QUADRUPED)
INPUT_COLS = QUADRUPED.input_cols
N_MUSCLES = QUADRUPED.n_muscles
leg_kinematic_inputs = QUADRUPED.limb_kinematic_inputs
leg_muscles = QUADRUPED.limb_muscles
leg_touch_input = QUADRUPED.limb_touch_input

N_IN = len(INPUT_COLS)
ARCHS = [("single", False), ("single", True), ("multi", False), ("multi", True), ("hybrid", True)]


#: Bitwise reproducibility needs one torch thread (conftest.py).
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def spec(ann: str, tactile: bool) -> NetSpec:
    return NetSpec(ann=ann, tactile=tactile, hidden_single=24, hidden_multi=6, layout=QUADRUPED)


def params(**kw) -> TrainParams:
    base = dict(lr=1e-2, val_fraction=0.2, patience=5, batch_size=128)
    return TrainParams(**{**base, **kw})


def random_inputs(n: int, seed: int) -> np.ndarray:
    """Inputs with very different spreads and offsets per column, like real kinematics.

    The column distribution is fixed; ``seed`` only draws the samples.
    """
    columns = np.random.default_rng(100)
    spread, offset = np.exp(columns.uniform(-3, 3, N_IN)), columns.normal(size=N_IN)
    return np.random.default_rng(seed).normal(size=(n, N_IN)) * spread + offset


def visible_mask(s: NetSpec) -> np.ndarray:
    """(12, 28) True where the architecture lets an output depend on an input."""
    mask = np.zeros((N_MUSCLES, N_IN), dtype=bool)
    ins, outs, _ = group_indices(s)
    for i, o in zip(ins, outs, strict=True):
        mask[np.ix_(o, i)] = True
    return mask


def linear_plant(s: NetSpec, X: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Y = A x + c with A restricted to what the architecture can see; returns (Y, [A | c])."""
    rng = np.random.default_rng(seed)
    spread = input_scale(random_inputs(10_000, seed=99))  # fixed, independent of X
    A = rng.normal(size=(N_MUSCLES, N_IN)) * visible_mask(s) / spread * 0.3
    c = rng.normal(size=N_MUSCLES)
    return X @ A.T + c, np.column_stack([A, c])


def test_group_indices_follow_layout():
    ins, outs, hidden = group_indices(spec("multi", True))
    assert hidden == 6
    assert ins[2] == [*leg_kinematic_inputs(2), leg_touch_input(2)]
    assert outs[2] == leg_muscles(2)
    ins, _, _ = group_indices(spec("hybrid", True))
    assert ins[1] == [*leg_kinematic_inputs(1), *(leg_touch_input(j) for j in range(N_LEGS))]
    ins, outs, hidden = group_indices(spec("single", False))
    assert (ins, outs, hidden) == ([list(range(24))], [list(range(12))], 24)


@pytest.mark.parametrize("ann,tactile", ARCHS)
def test_recovers_linear_plant(ann, tactile):
    s = spec(ann, tactile)
    X = random_inputs(3000, seed=1)
    Y, Ac = linear_plant(s, X, seed=2)
    model = InverseMap(s, input_scale(X), seed=3)
    # Patience 20: with 10, the single net stopped short of the plant's tolerance on some
    # rounding-level changes of the trajectory (float64 batch moments).
    res = train(model, X, Y, epochs=400, params=params(patience=20), seed=4)
    X_test = random_inputs(500, seed=5)
    err = predict(model, X_test) - linear_plant(s, X_test, seed=2)[0]
    assert res.best_val_loss < 1e-4 * res.initial_val_loss
    assert np.sqrt(np.mean(err**2)) < 1e-2 * np.std(Y)
    # The folded affine map is the plant itself (compared in units of each input's spread).
    W, b = to_affine(model)
    spread = input_scale(X)
    np.testing.assert_allclose(W * spread, Ac[:, :-1] * spread, atol=0.05)
    np.testing.assert_allclose(X.mean(0) @ W.T + b, X.mean(0) @ Ac[:, :-1].T + Ac[:, -1],
                               atol=0.02)


def test_multi_is_block_structured():
    s = spec("multi", True)
    X = random_inputs(200, seed=1)
    model = InverseMap(s, input_scale(X), seed=0)
    train(model, X, linear_plant(s, X, seed=2)[0], epochs=2, params=params(), seed=0)
    X2 = X.copy()
    X2[:, [*leg_kinematic_inputs(0), leg_touch_input(0)]] += 5.0
    before, after = predict(model, X), predict(model, X2)
    others = [m for leg in range(1, N_LEGS) for m in leg_muscles(leg)]
    np.testing.assert_array_equal(before[:, others], after[:, others])
    assert np.all(before[:, leg_muscles(0)] != after[:, leg_muscles(0)])
    W, _ = to_affine(model)
    assert np.all(W[~visible_mask(s)] == 0)


def test_hybrid_sees_all_feet_but_only_its_leg():
    s = spec("hybrid", True)
    X = random_inputs(50, seed=1)
    model = InverseMap(s, input_scale(X), seed=0)
    X2 = X.copy()
    X2[:, leg_touch_input(3)] += 1.0  # another foot's touch changes every leg's outputs
    assert np.all(predict(model, X) != predict(model, X2))
    X3 = X.copy()
    X3[:, leg_kinematic_inputs(3)] += 1.0  # leg 3's kinematics change only leg 3
    diff = predict(model, X) != predict(model, X3)
    assert diff[:, leg_muscles(3)].all() and not diff[:, leg_muscles(0)].any()


def test_hybrid_without_tactile_raises():
    # the same check, and the same error type, as the config's (Configuration)
    with pytest.raises(ConfigError, match=r"ann 'hybrid' needs tactile input \(tactile: true\)"):
        spec("hybrid", False)


def test_unknown_ann_raises():
    with pytest.raises(ValueError, match="'dual'.*single.*multi.*hybrid"):
        spec("dual", True)


def test_bad_train_params_raise():
    with pytest.raises(ValueError, match="val_fraction"):
        params(val_fraction=0.0)
    model = InverseMap(spec("single", False), np.ones(N_IN), seed=0)
    with pytest.raises(ValueError, match="too few"):
        train(model, np.zeros((1, N_IN)), np.zeros((1, N_MUSCLES)), 1, params(), seed=0)
    with pytest.raises(ValueError, match="shape"):
        train(model, np.zeros((10, 24)), np.zeros((10, N_MUSCLES)), 1, params(), seed=0)


def test_input_scale_replaces_degenerate_spreads():
    X = random_inputs(100, seed=0)
    X[:, 3] = 2.0  # constant
    X[0, 5] = np.inf
    s = input_scale(X)
    assert s.shape == (N_IN,)
    assert s[3] == 1.0 and s[5] == 1.0
    np.testing.assert_allclose(s[0], np.std(X[:, 0]))


def test_moment_gradient_matches_autograd():
    """Loss and gradient read off a batch's Gram matrix equal autograd through both layers."""
    for ann, tactile in ARCHS:
        s = spec(ann, tactile)
        X = random_inputs(64, seed=1)
        Y = np.random.default_rng(2).normal(size=(64, N_MUSCLES))
        model = InverseMap(s, input_scale(X), seed=3)
        rows = sample_rows(X, Y)
        mom = Moments.of(model)
        S, yy = mom.blocks((rows.T @ rows).numpy().ravel())  # float32 Gram, as in training
        p, grad = Params.from_model_layout(model, model.flat.detach()), Params.like(model)
        sse = moment_sse_and_grads(p, S, yy, mom.n_in, grad)

        xb = model.group_view(model.scaled_rows(X))
        yb = model.group_view(model.grouped_targets(Y))
        params_ = [model.w1, model.b1, model.w2, model.b2]
        loss = torch.mean((model.forward_grouped(xb) - yb) ** 2)
        dw1, db1, dw2, db2 = (g.double().numpy() for g in torch.autograd.grad(loss, params_))
        np.testing.assert_allclose(sse / yb.numel(), loss.item(), rtol=1e-5)
        n_in = mom.n_in
        for got, want in ((grad.a1[:, :n_in], dw1), (grad.a1[:, n_in], db1), (grad.w2, dw2),
                          (grad.b2, db2)):
            np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-6)
        # The moment layout maps back onto the model's flat vector exactly.
        np.testing.assert_array_equal(p.to_model_layout(model), model.flat.numpy())
        np.testing.assert_array_equal(
            Params.from_model_layout(model, model.flat.detach()).a1[:, :n_in],
            model.w1.detach().numpy())


def textbook_batches(n: int, p: TrainParams, epochs: int, seed: int) -> list[list[torch.Tensor]]:
    """Each epoch's minibatches (row indices) as ``train`` is documented to draw them: the
    seeded split, then per epoch every training row reshuffled (``batch_block`` 1), or the
    training rows in the split's order cut into blocks once and the full blocks reshuffled,
    the short block last."""
    gen = torch.Generator().manual_seed(seed)
    n_val = round(p.val_fraction * n)
    train_idx = torch.randperm(n, generator=gen)[n_val:]
    blk = p.batch_block
    n_blocks = len(train_idx) // blk
    blocks, tail = train_idx[: n_blocks * blk].view(n_blocks, blk), train_idx[n_blocks * blk :]
    out = []
    for _ in range(epochs):
        if blk == 1:
            order = train_idx[torch.randperm(len(train_idx), generator=gen)]
        else:
            order = torch.cat([blocks[torch.randperm(n_blocks, generator=gen)].ravel(), tail])
        out.append([order[s : s + p.batch_size] for s in range(0, len(order), p.batch_size)])
    return out


@pytest.mark.parametrize("n, block", [(700, 1), (700, 16), (733, 16), (700, 64), (50, 64)])
def test_training_equals_minibatch_adam_with_autograd(n, block):
    """``train`` takes the same steps as textbook minibatch training: torch.optim.Adam on
    autograd's MSE gradient over the same seeded split and minibatches (rows reshuffled, or
    blocks of rows; 733 samples leave a short block, 64 rows make one block a batch, and 40
    training rows are only a short block)."""
    s = spec("multi", True)
    X = random_inputs(n, seed=1)
    Y, _ = linear_plant(s, X, seed=2)
    Y = Y + np.random.default_rng(5).normal(0, 0.1, Y.shape)
    p = params(lr=1e-2, batch_size=64, batch_block=block)
    model = InverseMap(s, input_scale(X), seed=3)
    ref = InverseMap(s, input_scale(X), seed=3)
    res = train(model, X, Y, epochs=3, params=p, seed=4)
    assert res.best_epoch == 3  # so the kept weights are those after the last step

    weights = [ref.w1, ref.b1, ref.w2, ref.b2]
    opt = torch.optim.Adam(weights, lr=p.lr, betas=ADAM_BETAS, eps=ADAM_EPS)
    x, y = torch.as_tensor(X), torch.as_tensor(Y)
    epochs = textbook_batches(n, p, 3, seed=4)
    n_train = n - round(p.val_fraction * n)
    for batches in epochs:  # sizes as with reshuffled rows; together the training rows
        assert [len(b) for b in batches] == [len(r) for r in torch.arange(n_train).split(64)]
        assert sorted(torch.cat(batches).tolist()) == sorted(torch.cat(epochs[0]).tolist())
        assert len(torch.cat(batches)) == n_train  # each training row once an epoch
        for idx in batches:
            opt.zero_grad()
            torch.mean((ref(x[idx]) - y[idx].float()) ** 2).backward()
            opt.step()
    torch.testing.assert_close(model.flat, ref.flat, rtol=1e-4, atol=1e-5)
    # The steps differ with the batches: blocks are not rows reshuffled (unless one batch
    # holds every training row, as with 40 rows).
    if block > 1 and n_train > p.batch_size:
        rows_model = InverseMap(s, input_scale(X), seed=3)
        train(rows_model, X, Y, epochs=3, params=params(lr=1e-2, batch_size=64), seed=4)
        assert (rows_model.flat - model.flat).abs().max() > 1e-4


def test_blocks_reduced_a_chunk_at_a_time_train_the_same_bits(monkeypatch):
    """The blocks' moments are reduced ``BLOCK_CHUNK`` blocks at a time to bound a call's
    memory; any chunk size (one block, a few with a short last chunk, all at once) trains
    the same weights bit for bit."""
    s = spec("single", True)
    X = random_inputs(2000, seed=1)
    Y, _ = linear_plant(s, X, seed=2)
    p = params(batch_size=64, batch_block=16)  # 100 blocks of training rows, a short tail
    flats = []
    for chunk in (1, 7, 10_000):
        monkeypatch.setattr(moments, "BLOCK_CHUNK", chunk)
        model = InverseMap(s, input_scale(X), seed=3)
        train(model, X, Y + 0.01 * X[:, :12], epochs=3, params=p, seed=4)
        flats.append(model.flat.clone())
    assert torch.equal(flats[0], flats[1]) and torch.equal(flats[0], flats[2])


def test_blocks_stay_together_and_batches_change():
    """The minibatches ``train`` is matched against above: with blocks, the rows of one block
    share a minibatch in every epoch, while the minibatches themselves change."""
    p = params(batch_size=64, batch_block=16)
    epochs = textbook_batches(700, p, 4, seed=4)
    member = [{int(r): i for i, b in enumerate(batches) for r in b} for batches in epochs]
    first = epochs[0][0]
    for e in range(4):
        assert len({member[e][int(r)] for r in first[:16]}) == 1
    assert all(set(epochs[e][0].tolist()) != set(first.tolist()) for e in range(1, 4))


def test_bad_batch_block_raises():
    with pytest.raises(ValueError, match="batch_block"):
        params(batch_size=64, batch_block=48)
    with pytest.raises(ValueError, match="batch_block"):
        params(batch_block=0)


def test_warm_start_continues_training(tmp_path):
    s = spec("multi", True)
    X = random_inputs(2000, seed=1)
    Y, _ = linear_plant(s, X, seed=2)
    p = params(lr=3e-3)
    model = InverseMap(s, input_scale(X), seed=3)
    first = train(model, X, Y, epochs=8, params=p, seed=4)
    after_first = model.flat.clone()
    save_checkpoint(model, tmp_path / "m.pt", {"case": 0})

    second = train(model, X, Y, epochs=3, params=p, seed=4)
    # Same data and seed: same validation split, so training starts exactly where it ended.
    assert second.initial_val_loss == first.best_val_loss
    assert second.train_loss[0] < 2 * first.train_loss[first.best_epoch - 1]
    fresh = train(InverseMap(s, input_scale(X), seed=3), X, Y, epochs=1, params=p, seed=4)
    assert second.train_loss[0] < 0.5 * fresh.train_loss[0]
    assert model.adam.step > first.epochs_run  # the Adam state carried over too

    # A model loaded from the checkpoint holds the first call's weights and continues
    # bitwise like the in-memory model (weights and Adam state were both restored).
    loaded, _ = load_checkpoint(tmp_path / "m.pt")
    assert torch.equal(loaded.flat, after_first)
    train(loaded, X, Y, epochs=3, params=p, seed=4)
    assert torch.equal(loaded.flat, model.flat)


def test_best_weights_restored():
    s = spec("single", True)
    X = random_inputs(500, seed=1)
    Y, _ = linear_plant(s, X, seed=2)
    model = InverseMap(s, input_scale(X), seed=3)
    res = train(model, X, Y, epochs=40, params=params(lr=0.5, patience=3), seed=4)  # noisy lr
    assert res.best_val_loss == min([res.initial_val_loss, *res.val_loss])
    assert len(res.val_loss) == len(res.train_loss) == res.epochs_run
    # The restored weights reproduce the best validation loss.
    again = train(model, X, Y, epochs=0, params=params(), seed=4)
    assert again.initial_val_loss == res.best_val_loss


def test_same_seed_same_weights_different_seed_different():
    s = spec("hybrid", True)
    X = random_inputs(1500, seed=1)
    Y, _ = linear_plant(s, X, seed=2)

    def run(init_seed: int, train_seed: int) -> torch.Tensor:
        model = InverseMap(s, input_scale(X), seed=init_seed)
        train(model, X, Y, epochs=3, params=params(), seed=train_seed)
        return model.flat.clone()

    a = run(0, 0)
    assert torch.equal(a, run(0, 0))
    assert not torch.equal(a, run(0, 1))
    assert not torch.equal(a, run(1, 0))


@pytest.mark.parametrize("ann,tactile", ARCHS)
def test_to_affine_matches_predict(ann, tactile):
    s = spec(ann, tactile)
    X = random_inputs(400, seed=1)
    model = InverseMap(s, input_scale(X), seed=2)
    train(model, X, linear_plant(s, X, seed=3)[0], epochs=2, params=params(), seed=0)
    W, b = to_affine(model)
    assert W.shape == (N_MUSCLES, N_IN) and b.shape == (N_MUSCLES,)
    np.testing.assert_allclose(X @ W.T + b, predict(model, X), rtol=1e-5, atol=1e-5)
    assert np.all(W[~visible_mask(s)] == 0)
    if not tactile:
        assert np.all(W[:, [leg_touch_input(j) for j in range(N_LEGS)]] == 0)


def test_checkpoint_round_trip(tmp_path):
    s = spec("multi", True)
    X = random_inputs(300, seed=1)
    model = InverseMap(s, input_scale(X), seed=2)
    train(model, X, linear_plant(s, X, seed=3)[0], epochs=2, params=params(), seed=0)
    meta = {"config": "multi_tactile", "seed": 7, "case": 3, "gains": (1.0, 0.0, 0.1)}
    path = tmp_path / "sub" / "model.pt"
    save_checkpoint(model, path, meta)
    assert [p.name for p in path.parent.iterdir()] == ["model.pt"]  # no temp file left
    loaded, got = load_checkpoint(path, expect={"config": "multi_tactile", "seed": 7})
    assert got == {**meta, "gains": [1.0, 0.0, 0.1]}  # JSON semantics
    assert loaded.spec == s
    np.testing.assert_array_equal(predict(loaded, X), predict(model, X))
    assert loaded.adam.step == model.adam.step
    assert torch.equal(loaded.adam.exp_avg_sq, model.adam.exp_avg_sq)
    # Overwriting is atomic and replaces the content.
    train(model, X, linear_plant(s, X, seed=3)[0], epochs=1, params=params(), seed=1)
    save_checkpoint(model, path, meta)
    np.testing.assert_array_equal(predict(load_checkpoint(path)[0], X), predict(model, X))


def test_corrupted_checkpoint_raises(tmp_path):
    model = InverseMap(spec("single", True), np.ones(N_IN), seed=0)
    good = tmp_path / "good.pt"
    save_checkpoint(model, good, {"case": 1})
    data = good.read_bytes()
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(data[: len(data) // 2])
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint at all")
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    for bad in (truncated, garbage, foreign):
        with pytest.raises(ValueError, match=bad.name):
            load_checkpoint(bad)
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")


def test_mismatched_metadata_raises(tmp_path):
    path = tmp_path / "m.pt"
    save_checkpoint(InverseMap(spec("single", False), np.ones(N_IN), seed=0), path,
                    {"config": "single", "case": 2})
    with pytest.raises(ValueError, match=r"m\.pt.*'config'.*'single'.*expected 'multi'"):
        load_checkpoint(path, expect={"config": "multi"})
    with pytest.raises(ValueError, match=r"m\.pt.*'seed'"):
        load_checkpoint(path, expect={"seed": 1})
    with pytest.raises(ValueError, match="JSON"):
        save_checkpoint(InverseMap(spec("single", False), np.ones(N_IN), seed=0), path,
                        {"bad": object()})


@pytest.mark.parametrize("ann,tactile", ARCHS)
def test_least_squares_reference_recovers_affine_map(ann, tactile):
    s = spec(ann, tactile)
    X = random_inputs(4000, seed=11)
    Y, Ac = linear_plant(s, X, seed=12)
    noise = np.random.default_rng(13).normal(scale=1e-3, size=Y.shape)
    rows = sample_rows(X.astype(np.float32), (Y + noise).astype(np.float32))
    W, b = least_squares_affine(rows, s)
    spread = input_scale(X)
    np.testing.assert_allclose(W * spread, Ac[:, :-1] * spread, atol=2e-3)
    np.testing.assert_allclose(X.mean(0) @ W.T + b, X.mean(0) @ Ac[:, :-1].T + Ac[:, -1],
                               atol=2e-3)
    assert not W[~visible_mask(s)].any(), "the reference uses inputs its nets cannot see"


def test_least_squares_reference_beats_any_map_of_the_structure():
    # on data no affine map fits, the reference's squared error is the minimum: a trained net
    # (same inputs and legs) cannot be below it on its own training rows
    s = spec("multi", True)
    X = random_inputs(3000, seed=21)
    Y = np.tanh(X[:, :12] @ np.random.default_rng(22).normal(size=(12, N_MUSCLES)))
    rows = sample_rows(X.astype(np.float32), Y.astype(np.float32))
    W, b = least_squares_affine(rows, s)
    model = InverseMap(s, input_scale(X), seed=23)
    train(model, X, Y, epochs=60, params=params(), seed=24)
    Wn, bn = to_affine(model)
    sse_ref = np.sum((X @ W.T + b - Y) ** 2)
    assert sse_ref <= np.sum((X @ Wn.T + bn - Y) ** 2)
    constant = np.zeros_like(X)  # a constant input column (touch in air) gets weight 0
    rows0 = sample_rows(np.hstack([X[:, :24], constant[:, 24:]]).astype(np.float32),
                           Y.astype(np.float32))
    W0, _ = least_squares_affine(rows0, s)
    assert np.all(np.isfinite(W0)) and not W0[:, 24:].any()


def _lstsq_on_samples(X: np.ndarray, Y: np.ndarray, spec: NetSpec) -> tuple[np.ndarray, ...]:
    """The reference fitted the plain way: numpy's SVD least squares on each net's
    standardised samples (what ``least_squares_from_moments`` solves from the moments)."""
    ins, outs, _ = group_indices(spec)
    W, b = np.zeros((N_MUSCLES, N_IN)), np.zeros(N_MUSCLES)
    for i, o in zip(ins, outs, strict=True):
        mu, sd = X[:, i].mean(axis=0), input_scale(X[:, i])
        A = np.hstack([(X[:, i] - mu) / sd, np.ones((len(X), 1))])
        coef, *_ = np.linalg.lstsq(A, Y[:, o], rcond=None)
        W[np.ix_(o, i)] = (coef[:-1] / sd[:, None]).T
        b[o] = coef[-1] - (mu / sd) @ coef[:-1]
    return W, b


@pytest.mark.parametrize("ann,tactile", ARCHS)
def test_least_squares_from_moments_is_the_least_squares_fit(ann, tactile):
    s = spec(ann, tactile)
    X = random_inputs(5000, seed=31) * np.linspace(0.1, 30.0, N_IN) - 2.0  # uneven scales
    Y = np.tanh(X[:, :12] @ np.random.default_rng(32).normal(scale=0.1, size=(12, N_MUSCLES)))
    rows = sample_rows(X.astype(np.float32), Y.astype(np.float32))
    X64, Y64 = rows[:, :N_IN].double().numpy(), rows[:, N_IN + 1:].double().numpy()
    W, b = least_squares_affine(rows, s)
    W0, b0 = _lstsq_on_samples(X64, Y64, s)
    np.testing.assert_allclose(W, W0, rtol=0, atol=1e-10 * np.abs(W0).max())
    np.testing.assert_allclose(b, b0, rtol=0, atol=1e-10 * np.abs(b0).max())
    # the moments of parts add up to the whole's: a dataset keeps them as rows arrive
    parts = sum(row_moments(rows[k:k + 1700]) for k in range(0, len(rows), 1700))
    np.testing.assert_allclose(parts, row_moments(rows), rtol=1e-12)


def test_least_squares_reference_gives_a_constant_input_no_weight():
    # touch in air is exactly 0; a constant non-zero input keeps a variance of a few ulps
    # after rounding, which must not be read as a (huge, standardised) signal either
    s = spec("single", True)
    X = random_inputs(3000, seed=41)
    X[:, 24], X[:, 25] = 0.0, 0.3
    Y = X[:, :12] @ np.random.default_rng(42).normal(size=(12, N_MUSCLES))
    W, b = least_squares_affine(sample_rows(X.astype(np.float32), Y.astype(np.float32)), s)
    assert np.all(np.isfinite(W)) and not W[:, 24:26].any()
    with pytest.raises(ValueError, match="at least one row"):
        least_squares_from_moments(np.zeros((N_ROW, N_ROW)), s)
    with pytest.raises(ValueError, match="shape"):
        least_squares_from_moments(np.zeros((3, 3)), s)
