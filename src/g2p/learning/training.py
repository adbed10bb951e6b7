"""Training the inverse map: Adam on the MSE over all activations, with early stopping.

Because both layers of the linear net are linear, a batch enters the loss and its exact
gradient only through its second moments, so training reads every minibatch off its moments
(``train_rows``; the moments and their epochs: ``g2p.learning.moments``): summed blocks of
rows in numpy, or, row by row, in one compiled loop per epoch (``g2p.learning.minibatch``). A
nonlinear net (``tanh``, ``logistic``) trains on ordinary
minibatch gradients from autograd (``_train_gradient``), with the same split, Adam and early
stopping. Bitwise-identical results for the same seed and data require
torch to run on one thread (``torch.set_num_threads(1)``, set by the caller), because
multi-threaded CPU kernels may sum in a different order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from g2p.config import check_batch_block
from g2p.learning.moments import (
    Epoch,
    Moments,
    Params,
    adam_step,
    block_batches,
    compiled_row_epochs,
    moment_sse_and_grads,
    numpy_epochs,
    row_width,
)
from g2p.learning.net import AdamState, InverseMap, grouped_forward


@dataclass(frozen=True)
class TrainParams:
    """Optimiser and early-stopping settings (all supplied by the configuration)."""

    lr: float
    val_fraction: float
    patience: int
    batch_size: int
    #: Rows that share every minibatch (``train_rows``): 1 reshuffles each row every epoch.
    batch_block: int = 1
    #: Every n-th row of the shuffled split is used (1: every row; the authors' single net 20).
    row_stride: int = 1
    #: The starting weights are a candidate for the kept best-validation weights.
    keep_start: bool = True
    #: Adam starts afresh at this call instead of continuing the model's moments.
    reset_optimizer: bool = False

    def __post_init__(self) -> None:
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"lr must be positive and finite, got {self.lr!r}")
        if not 0 < self.val_fraction < 1:
            raise ValueError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")
        if self.patience < 1:
            raise ValueError(f"patience must be >= 1, got {self.patience!r}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size!r}")
        check_batch_block(self.batch_size, self.batch_block)
        if self.row_stride < 1:
            raise ValueError(f"row_stride must be >= 1, got {self.row_stride!r}")


@dataclass
class TrainResult:
    """Learning curve of one ``train`` call (losses are MSE over all muscle activations).

    ``initial_val_loss`` is the validation loss of the weights the call started from;
    ``best_epoch`` is the 1-based epoch whose weights were kept (0: none beat the start).
    """

    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    epochs_run: int = 0
    best_epoch: int = 0
    initial_val_loss: float = float("nan")
    best_val_loss: float = float("nan")



def sample_rows(X: np.ndarray | torch.Tensor, Y: np.ndarray | torch.Tensor) -> torch.Tensor:
    """Samples as training rows: float32 (N, inputs + 1 + muscles) = [raw inputs, 1,
    activations] (the quadruped's (N, 41) = [28 inputs, 1, 12 activations]).

    The constant column makes a batch's Gram matrix hold its sums and its size too, so
    ``train_rows`` needs nothing else from the batch (see ``moment_sse_and_grads``).
    """
    if X.ndim != 2 or Y.ndim != 2:
        raise ValueError(f"X and Y must be 2-D, got shapes {tuple(X.shape)} and {tuple(Y.shape)}")
    x = torch.as_tensor(X, dtype=torch.float32)
    y = torch.as_tensor(Y, dtype=torch.float32)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"X and Y differ in length: {x.shape[0]} vs {y.shape[0]}")
    return torch.cat([x, torch.ones((x.shape[0], 1), dtype=torch.float32), y], dim=1)


def train(
    model: InverseMap,
    X: np.ndarray,
    Y: np.ndarray,
    epochs: int,
    params: TrainParams,
    seed: int,
) -> TrainResult:
    """Fit ``model`` in place to Y (N, muscles) from X (N, inputs); see ``train_rows``."""
    X, Y = np.asarray(X), np.asarray(Y)
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError("X and Y must be finite")
    return train_rows(model, sample_rows(X, Y), epochs, params, seed)


def train_rows(
    model: InverseMap,
    rows: torch.Tensor,
    epochs: int,
    params: TrainParams,
    seed: int,
    weights: np.ndarray | None = None,
) -> TrainResult:
    """Fit ``model`` in place to samples given as ``sample_rows``, continuing from its state.

    Adam (state kept on ``model.adam``) on the MSE over all activations; a seeded random
    ``val_fraction`` split; seeded shuffled minibatches; early stopping after ``patience``
    epochs without a strictly lower validation loss. At the end the weights and the Adam
    state of the best-validation epoch are restored; the starting weights count as a
    candidate (``keep_start``), so a warm-started call never leaves the map worse on its
    validation split. The authors' protocol differs in three settings: no starting weights
    among the candidates, Adam afresh at every call (``reset_optimizer``), and the single net
    on every 20th row of its split (``row_stride``).

    Minibatches (``params.batch_block``): 1 reshuffles every row each epoch, and one compiled
    loop per epoch reads each minibatch's moments off its rows and takes its step
    (``compiled_row_epochs``, ``g2p.learning.minibatch``); more sums, in numpy, the moments of
    blocks
    of that many rows cut once per call (``block_batches``). Either way the loss and the
    exact gradient of each minibatch follow from its moments (``moment_sse_and_grads``); the
    validation split is reduced once per call, so each epoch's validation loss costs no pass
    over the data.
    Weights and Adam moments are float32 (as checkpointed); the update arithmetic is float64.
    A nonlinear net takes ordinary minibatch gradients instead (``_train_gradient``).

    ``weights`` (one per row, a data policy's ``Dataset.weights``; None: 1 each) make every
    loss a weighted one. They are scaled to mean 1 over ``rows``, so a minibatch's loss
    sum w e^2 / (its rows x muscles) is an unbiased estimate of the weighted MSE of all rows;
    the validation (and each epoch's training) loss is the weighted mean sum w e^2 /
    (sum w x muscles) over its split. The linear net reads them as a weighted Gram matrix:
    each row scaled by sqrt(w) (in float32, as the rows: a copy of them for the call).
    """
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 0:
        raise ValueError(f"epochs must be a non-negative int, got {epochs!r}")
    n_row = row_width(model.layout)
    if rows.ndim != 2 or rows.shape[1] != n_row or rows.dtype != torch.float32:
        raise ValueError(f"rows must be float32 of shape (N, {n_row}) (see sample_rows), got "
                         f"{rows.dtype} {tuple(rows.shape)}")
    w = None if weights is None else _mean_one(weights, rows.shape[0])
    gen, val_idx, train_idx = _split(rows.shape[0], params, seed)
    if not model.spec.linear:
        return _train_gradient(model, rows, epochs, params, gen, val_idx, train_idx, w)
    n_val, n_train = len(val_idx), len(train_idx)  # the losses' denominators: rows ...
    if w is not None:  # the weighted Gram: sum w r r^T = (sqrt(w) r)^T (sqrt(w) r)
        rows = rows * torch.from_numpy(np.sqrt(w).astype(np.float32))[:, None]  # one copy
        n_val, n_train = float(w[val_idx.numpy()].sum()), float(w[train_idx.numpy()].sum())
        # ... or, weighted, the weights' sums
    mom = Moments.of(model)
    val = rows.index_select(0, val_idx).double()
    S_val, yy_val = mom.blocks((val.T @ val).numpy().ravel())
    del val
    if not (np.all(np.isfinite(S_val)) and math.isfinite(yy_val)):
        raise ValueError("training samples are not finite")

    if model.adam is None or params.reset_optimizer:
        model.adam = AdamState.zeros(model.flat.numel())
    p = Params.from_model_layout(model, model.flat.detach())
    m = Params.from_model_layout(model, model.adam.exp_avg).flat
    v = Params.from_model_layout(model, model.adam.exp_avg_sq).flat
    step = model.adam.step

    def val_loss() -> float:
        """On the float32 weights that would be kept, so every reported loss is reproducible."""
        return moment_sse_and_grads(p.rounded(model), S_val, yy_val, mom.n_in) / (
            n_val * model.layout.n_muscles)

    def keep(step: int) -> tuple:
        return (p.to_model_layout(model), p.to_model_layout(model, m),
                p.to_model_layout(model, v), step)

    if params.batch_block == 1:
        run_epoch = compiled_row_epochs(rows, train_idx, params, mom, gen, model, p, m, v)
    else:
        run_epoch = numpy_epochs(block_batches(rows, train_idx, params, mom, gen),
                                  params.lr, mom, model, p, m, v)
    return _early_stopping(model, epochs, params, step, run_epoch, val_loss, keep,
                           n_train * model.layout.n_muscles)


def _mean_one(weights: np.ndarray, n: int) -> np.ndarray:
    """``weights`` of ``n`` rows as float64 scaled to mean 1 (``train_rows``); each must be
    finite and non-negative, some positive."""
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n,):
        raise ValueError(f"{w.shape} weights for {n} rows")
    if not (np.all(np.isfinite(w)) and np.all(w >= 0) and w.sum() > 0):
        raise ValueError("row weights must be finite and non-negative, and not all 0")
    return w / w.mean()


def _early_stopping(model: InverseMap, epochs: int, params: TrainParams, step: int,
                    run_epoch: Epoch, val_loss: Callable[[], float],
                    keep: Callable[[int], tuple], n_values: float) -> TrainResult:
    """The epochs of a training call, linear or nonlinear: ``run_epoch(step)`` trains one
    epoch and returns (its summed squared error, Adam's step count); after each, the
    validation loss; stop after ``patience`` epochs without a strictly lower one; then restore
    the kept weights and Adam state (``keep(step)``: float32 weights, moments, step), the
    starting ones among the candidates unless ``keep_start`` is off (as Keras's checkpoint:
    the first epoch is kept, better or not). ``n_values``: training rows x muscles."""
    result = TrainResult()
    best = result.initial_val_loss = val_loss()
    if not params.keep_start:
        best = math.inf
    kept = keep(step)
    stale = 0
    for epoch in range(1, epochs + 1):
        total, step = run_epoch(step)
        loss = val_loss()
        result.train_loss.append(total / n_values)
        result.val_loss.append(loss)
        result.epochs_run = epoch
        if loss < best:
            best, stale, result.best_epoch = loss, 0, epoch
            kept = keep(step)
        else:
            stale += 1
            if stale >= params.patience:
                break
    flat32, m32, v32, step = kept
    with torch.no_grad():
        model.flat.copy_(torch.from_numpy(flat32))
    model.adam = AdamState(step, torch.from_numpy(m32), torch.from_numpy(v32))
    result.best_val_loss = best if math.isfinite(best) else result.initial_val_loss
    return result


def _train_gradient(model: InverseMap, rows: torch.Tensor, epochs: int, params: TrainParams,
                    gen: torch.Generator, val_idx: torch.Tensor, train_idx: torch.Tensor,
                    weights: np.ndarray | None = None) -> TrainResult:
    """``train_rows`` for a nonlinear net: ordinary minibatch gradients, from torch autograd.

    A nonlinear net's loss is no function of a batch's moments, so the moment form and its
    blocks (``batch_block``) do not apply: each epoch reshuffles every training row (one
    ``randperm`` from the split's generator, as ``batch_block: 1`` does) and cuts them into
    minibatches of ``batch_size``; each minibatch's MSE over all activations and its gradient
    come from autograd through the float64 forward pass (``net.grouped_forward``, inputs
    scaled as ``net.predict64``). Everything else is the linear path's: the split, Adam
    (``adam_step``), early stopping on the validation loss of the float32 weights, the kept
    best-validation weights and Adam state (``keep_start``, ``reset_optimizer``). The weights
    are float64 within the call and float32 at its end, as checkpointed. ``weights`` (mean 1,
    ``train_rows``): each row's squared errors weighted by its entry.
    """
    lay = model.layout
    cols, outs = model.in_idx.reshape(-1), model.out_idx.reshape(-1)
    inv_scale = (1.0 / model.scale)[cols]
    n_muscles = lay.n_muscles

    def grouped(idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rows ``idx`` as float64 (N, G * n_in) scaled inputs and (N, G * n_out) targets."""
        r = rows.index_select(0, idx).double()
        x = r[:, : lay.n_inputs].index_select(1, cols).mul_(inv_scale)
        y = r[:, lay.n_inputs + 1 :].index_select(1, outs)
        if not (torch.isfinite(x).all() and torch.isfinite(y).all()):
            raise ValueError("training samples are not finite")
        return x, y

    x_val, y_val = grouped(val_idx)
    x_train, y_train = grouped(train_idx)
    n_val, n_train = len(val_idx), len(train_idx)
    w_val = w_train = None
    val_rows, train_rows_sum = n_val, n_train  # the losses' denominators: rows, or weights
    if weights is not None:
        w_all = torch.from_numpy(weights)
        w_val, w_train = w_all.index_select(0, val_idx), w_all.index_select(0, train_idx)
        val_rows, train_rows_sum = float(w_val.sum()), float(w_train.sum())
    shapes = [model.w1.shape, model.b1.shape, model.w2.shape, model.b2.shape]
    bounds = np.cumsum([0] + [math.prod(sh) for sh in shapes])

    def sse(theta: torch.Tensor, x: torch.Tensor, y: torch.Tensor,
            w_rows: torch.Tensor | None = None) -> torch.Tensor:
        w = [theta[a:b].view(sh) for a, b, sh in zip(bounds[:-1], bounds[1:], shapes,
                                                      strict=True)]
        d = grouped_forward(model.group_view(x), *w, model.spec.activation) - model.group_view(y)
        if w_rows is None:
            return (d * d).sum()
        return (d * d * w_rows[None, :, None]).sum()  # d: (G, N, n_out)

    if model.adam is None or params.reset_optimizer:
        model.adam = AdamState.zeros(model.flat.numel())
    theta = model.flat.detach().double().numpy().copy()
    m = model.adam.exp_avg.double().numpy().copy()
    v = model.adam.exp_avg_sq.double().numpy().copy()
    step = model.adam.step
    leaf = torch.from_numpy(theta).requires_grad_()  # shares theta's memory: Adam updates it
    denom = np.empty_like(theta)

    def val_loss() -> float:
        """On the float32 weights that would be kept, so every reported loss is reproducible."""
        with torch.no_grad():
            rounded = torch.from_numpy(theta.astype(np.float32).astype(np.float64))
            return float(sse(rounded, x_val, y_val, w_val)) / (val_rows * n_muscles)

    def keep(step: int) -> tuple:
        return (theta.astype(np.float32), m.astype(np.float32), v.astype(np.float32), step)

    bs = params.batch_size

    def run_epoch(step: int) -> tuple[float, int]:
        order = torch.randperm(n_train, generator=gen)
        total = 0.0
        for s in range(0, n_train, bs):
            pick = order[s : s + bs]
            batch = sse(leaf, x_train.index_select(0, pick), y_train.index_select(0, pick),
                        None if w_train is None else w_train.index_select(0, pick))
            (batch / (len(pick) * n_muscles)).backward()
            total += float(batch.detach())
            if not math.isfinite(total):
                raise ValueError("training samples are not finite")
            step += 1
            adam_step(theta, m, v, leaf.grad.numpy(), denom, step, params.lr)
            leaf.grad = None
        return total, step

    return _early_stopping(model, epochs, params, step, run_epoch, val_loss, keep,
                           train_rows_sum * n_muscles)


def _split(n: int, params: TrainParams, seed: int
           ) -> tuple[torch.Generator, torch.Tensor, torch.Tensor]:
    """A call's seeded split of its ``n`` rows: the generator (which then draws the epochs'
    shuffles), the validation rows and the training rows, every ``row_stride``-th of each."""
    n_val = int(round(params.val_fraction * n))
    if n_val < 1 or n - n_val < 1:
        raise ValueError(f"{n} samples are too few for val_fraction {params.val_fraction}")
    gen = torch.Generator().manual_seed(int(seed))
    perm = torch.randperm(n, generator=gen)
    val_idx, train_idx = perm[:n_val], perm[n_val:]
    if params.row_stride > 1:  # every n-th row of each shuffled part (the authors' single net)
        val_idx, train_idx = val_idx[:: params.row_stride], train_idx[:: params.row_stride]
    return gen, val_idx, train_idx


