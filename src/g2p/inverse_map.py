"""The G2P inverse map: kinematics (and touch) -> muscle activations.

The map is a multilayer perceptron with one hidden layer and identity activations, so the
whole net is affine. Three architectures (``NetSpec.ann``) share one batched module of G
groups: ``single`` (one net over all legs, G=1), ``multi`` (one net per leg, G=4) and
``hybrid`` (per-leg nets that also see the touch of all four feet, G=4). Every group has the
same input and output width, so the four per-leg nets are trained together by batched matrix
products instead of a Python loop over legs.

Reproducibility: all randomness comes from ``torch.Generator`` objects seeded by explicit
arguments; nothing global is seeded or read. Bitwise-identical results for the same seed and
data additionally require torch to run on one thread (``torch.set_num_threads(1)``, set by
the caller), because multi-threaded CPU kernels may sum in a different order.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from g2p.config import check_ann, check_batch_block
from g2p.io import atomic_write
from g2p.layout import (
    INPUT_COLS,
    N_KINEMATIC_INPUTS,
    N_LEGS,
    N_MUSCLES,
    leg_kinematic_inputs,
    leg_muscles,
    leg_touch_input,
)

N_INPUTS = len(INPUT_COLS)  # 28

#: Adam's moment decay rates and epsilon, fixed to the standard values of Kingma & Ba (2015)
#: (also torch.optim.Adam's); only the learning rate is a study parameter.
ADAM_BETAS: tuple[float, float] = (0.9, 0.999)
ADAM_EPS = 1e-8

CHECKPOINT_FORMAT = "g2p-inverse-map"
CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class NetSpec:
    """Architecture of the inverse map; validated on construction so bad configs fail early."""

    ann: str
    tactile: bool
    hidden_single: int
    hidden_multi: int

    def __post_init__(self) -> None:
        check_ann(self.ann, self.tactile)
        for name in ("hidden_single", "hidden_multi"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")


@dataclass(frozen=True)
class TrainParams:
    """Optimiser and early-stopping settings (all supplied by the configuration)."""

    lr: float
    val_fraction: float
    patience: int
    batch_size: int
    #: Rows that share every minibatch (``train_rows``): 1 reshuffles each row every epoch.
    batch_block: int = 1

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


@dataclass
class AdamState:
    """Adam's moment estimates over the flat parameter vector, kept for warm starts."""

    step: int
    exp_avg: torch.Tensor
    exp_avg_sq: torch.Tensor

    @classmethod
    def zeros(cls, n: int) -> AdamState:
        return cls(0, torch.zeros(n, dtype=torch.float32), torch.zeros(n, dtype=torch.float32))

    def clone(self) -> AdamState:
        return AdamState(self.step, self.exp_avg.clone(), self.exp_avg_sq.clone())


def group_indices(spec: NetSpec) -> tuple[list[list[int]], list[list[int]], int]:
    """Per-group input indices (into INPUT_COLS), output indices (into ACT_COLS), hidden size."""
    touch_all = [leg_touch_input(leg) for leg in range(N_LEGS)]
    if spec.ann == "single":
        inputs = list(range(N_KINEMATIC_INPUTS)) + (touch_all if spec.tactile else [])
        return [inputs], [list(range(N_MUSCLES))], spec.hidden_single
    if spec.ann == "multi":
        ins = [
            leg_kinematic_inputs(leg) + ([leg_touch_input(leg)] if spec.tactile else [])
            for leg in range(N_LEGS)
        ]
    else:  # hybrid (NetSpec guarantees tactile)
        ins = [leg_kinematic_inputs(leg) + touch_all for leg in range(N_LEGS)]
    return ins, [leg_muscles(leg) for leg in range(N_LEGS)], spec.hidden_multi


def input_scale(X: np.ndarray) -> np.ndarray:
    """Per-column standard deviation of X, with zero or non-finite spreads replaced by 1.0.

    Dividing by it puts every input on a comparable scale; constant columns (e.g. touch when
    the foot never lands) are left unscaled instead of producing inf/NaN.
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"X must be 2-D, got shape {X.shape}")
    with np.errstate(invalid="ignore", over="ignore"):
        s = np.std(X, axis=0) if X.shape[0] else np.ones(X.shape[1])
    return np.where(np.isfinite(s) & (s > 0), s, 1.0)


class InverseMap(torch.nn.Module):
    """Batched group of linear one-hidden-layer nets; see the module docstring.

    Weights: ``w1`` (G, n_in, H), ``b1`` (G, H), ``w2`` (G, H, n_out), ``b2`` (G, n_out).
    The nets see ``x / scale``. The four weight tensors are views of one flat vector
    (``flat``), so that one Adam update touches one vector.
    ``adam`` holds the Adam state so that training the same object again continues it
    (warm start); it is created by the first ``train`` call.
    """

    def __init__(self, spec: NetSpec, scale: np.ndarray, seed: int) -> None:
        super().__init__()
        scale = np.asarray(scale, dtype=np.float64)
        if scale.shape != (N_INPUTS,) or not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"scale must be a positive finite vector of shape ({N_INPUTS},)")
        self.spec = spec
        ins, outs, hidden = group_indices(spec)
        n_groups, n_in, n_out = len(ins), len(ins[0]), len(outs[0])
        flat_out = [i for o in outs for i in o]
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float64))
        self.register_buffer("in_idx", torch.tensor(ins, dtype=torch.long))
        self.register_buffer("out_idx", torch.tensor(outs, dtype=torch.long))
        # Column of the flattened (group, output) vector that holds each ACT_COLS entry.
        self.register_buffer("out_perm", torch.tensor(np.argsort(flat_out), dtype=torch.long))
        gen = torch.Generator().manual_seed(int(seed))

        shapes = {
            "w1": ((n_groups, n_in, hidden), n_in),
            "b1": ((n_groups, hidden), n_in),
            "w2": ((n_groups, hidden, n_out), hidden),
            "b2": ((n_groups, n_out), hidden),
        }
        sizes = [math.prod(shape) for shape, _ in shapes.values()]
        # Explicit dtypes: torch's global default dtype must not change the weights.
        self.flat = torch.empty(sum(sizes), dtype=torch.float32)
        offset = 0
        for (name, (shape, fan_in)), size in zip(shapes.items(), sizes, strict=True):
            bound = 1.0 / math.sqrt(fan_in)  # PyTorch's nn.Linear default range
            view = self.flat[offset : offset + size].view(shape)
            view.copy_(torch.rand(shape, generator=gen, dtype=torch.float32) * (2 * bound) - bound)
            param = torch.nn.Parameter(view)  # shares storage with self.flat
            self.register_parameter(name, param)
            offset += size
        self.adam: AdamState | None = None

    @property
    def n_groups(self) -> int:
        return self.w1.shape[0]

    def scaled_rows(self, X: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Raw (N, 28) inputs -> float32 (N, G * n_in): each group's inputs, divided by scale."""
        x = torch.as_tensor(_check_2d(X, N_INPUTS, "X"), dtype=torch.float32)
        cols = self.in_idx.reshape(-1)
        return x.index_select(1, cols).mul_((1.0 / self.scale[cols]).to(torch.float32))

    def grouped_targets(self, Y: np.ndarray | torch.Tensor) -> torch.Tensor:
        """(N, 12) activations in ACT_COLS order -> float32 (N, G * n_out) in group order."""
        y = torch.as_tensor(_check_2d(Y, N_MUSCLES, "Y"), dtype=torch.float32)
        return y.index_select(1, self.out_idx.reshape(-1))

    def group_view(self, rows: torch.Tensor) -> torch.Tensor:
        """(N, G * k) row-major samples -> (G, N, k) view (no copy; bmm takes the strides)."""
        return rows.view(rows.shape[0], self.n_groups, -1).permute(1, 0, 2)

    def forward_grouped(self, xg: torch.Tensor) -> torch.Tensor:
        """(G, B, n_in) scaled inputs -> (G, B, n_out) activations (identity activations)."""
        # bmm + add_ is several times faster on CPU than baddbmm with a broadcast bias.
        h = torch.bmm(xg, self.w1).add_(self.b1.unsqueeze(1))
        return torch.bmm(h, self.w2).add_(self.b2.unsqueeze(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw (N, 28) float inputs -> (N, 12) activations in ACT_COLS order."""
        y = self.forward_grouped(self.group_view(self.scaled_rows(x)))
        return y.permute(1, 0, 2).reshape(y.shape[1], -1)[:, self.out_perm]


def _check_2d(A: np.ndarray | torch.Tensor, n_cols: int, name: str) -> np.ndarray | torch.Tensor:
    if A.ndim != 2 or A.shape[1] != n_cols:
        raise ValueError(f"{name} must have shape (N, {n_cols}), got {tuple(A.shape)}")
    return A


def sample_rows(X: np.ndarray | torch.Tensor, Y: np.ndarray | torch.Tensor) -> torch.Tensor:
    """Samples as training rows: float32 (N, 41) = [28 raw inputs, 1, 12 activations].

    The constant column makes a batch's Gram matrix hold its sums and its size too, so
    ``train_rows`` needs nothing else from the batch (see ``_moment_sse_and_grads``).
    """
    x = torch.as_tensor(_check_2d(X, N_INPUTS, "X"), dtype=torch.float32)
    y = torch.as_tensor(_check_2d(Y, N_MUSCLES, "Y"), dtype=torch.float32)
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"X and Y differ in length: {x.shape[0]} vs {y.shape[0]}")
    return torch.cat([x, torch.ones((x.shape[0], 1), dtype=torch.float32), y], dim=1)


N_ROW = N_INPUTS + 1 + N_MUSCLES  # 41: the width of ``sample_rows``


@dataclass
class _Moments:
    """How ``train_rows`` reads a model's loss off a (41, 41) Gram matrix of raw rows.

    ``index`` cuts each group's block [scaled inputs, 1, targets] (G, m, m) out of the
    flattened Gram matrix, ``factor`` applies the input scaling to it, ``yy`` picks the
    diagonal entries of the 12 targets (their sum of squares). m = n_in + 1 + n_out.
    """

    index: np.ndarray
    factor: np.ndarray
    yy: np.ndarray
    n_in: int

    @classmethod
    def of(cls, model: InverseMap) -> _Moments:
        ins, outs = model.in_idx.numpy(), model.out_idx.numpy()
        ones = np.full((ins.shape[0], 1), N_INPUTS)
        cols = np.concatenate([ins, ones, N_INPUTS + 1 + outs], axis=1)
        z = np.concatenate([1.0 / model.scale.numpy(), np.ones(1 + N_MUSCLES)])
        index = cols[:, :, None] * N_ROW + cols[:, None, :]
        yy = (N_INPUTS + 1 + np.arange(N_MUSCLES)) * (N_ROW + 1)
        return cls(index, z[cols][:, :, None] * z[cols][:, None, :], yy, ins.shape[1])

    def stacked(self, grams: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``blocks`` of K flattened Gram matrices (K, 41 * 41) at once, unscaled:
        (K, G * m * m) float64 and the targets' sums of squares (K,). Sums of them are the
        moments of the union of their rows; ``scaled`` then applies ``factor``."""
        k = grams.shape[0]
        return (np.take(grams, self.index.ravel(), axis=1).astype(np.float64)
                .reshape(k, self.index.size),
                np.take(grams, self.yy, axis=1).astype(np.float64).sum(axis=1))

    def scaled(self, moments: np.ndarray) -> np.ndarray:
        """One row of ``stacked`` (or a sum of rows) as (G, m, m) scaled moments."""
        return moments.reshape(self.factor.shape) * self.factor

    def blocks(self, gram: np.ndarray) -> tuple[np.ndarray, float]:
        """(G, m, m) float64 moments of each group's scaled rows, and the targets' sum of
        squares, from a flattened (41 * 41,) Gram matrix."""
        moments, sq = self.stacked(gram.reshape(1, -1))
        return self.scaled(moments[0]), float(sq[0])


@dataclass
class _Params:
    """The weights as the moment form uses them: A1 = [W1; b1] (G, n_in + 1, H), W2, b2,
    as views of one flat float64 vector (so Adam updates one vector)."""

    flat: np.ndarray
    a1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray

    @classmethod
    def like(cls, model: InverseMap, flat: np.ndarray | None = None) -> _Params:
        g, n_in, h = model.w1.shape
        n_out = model.w2.shape[2]
        sizes = [g * (n_in + 1) * h, g * h * n_out, g * n_out]
        flat = np.zeros(sum(sizes)) if flat is None else flat
        a1, w2, b2 = np.split(flat, np.cumsum(sizes)[:-1])
        return cls(flat, a1.reshape(g, n_in + 1, h), w2.reshape(g, h, n_out),
                   b2.reshape(g, n_out))

    def rounded(self, model: InverseMap) -> _Params:
        """The float32 weights these would be saved as (in float64 arithmetic)."""
        return _Params.like(model, self.flat.astype(np.float32).astype(np.float64))

    def to_model_layout(self, model: InverseMap, vec: np.ndarray | None = None) -> np.ndarray:
        """This layout's vector (default: the weights) in ``model.flat``'s order, float32."""
        src = _Params.like(model, self.flat if vec is None else vec)
        n_in = model.w1.shape[1]
        return np.concatenate([src.a1[:, :n_in].ravel(), src.a1[:, n_in].ravel(),
                               src.w2.ravel(), src.b2.ravel()]).astype(np.float32)

    @classmethod
    def from_model_layout(cls, model: InverseMap, vec: torch.Tensor) -> _Params:
        """A vector in ``model.flat``'s order (the weights, an Adam moment) in this layout."""
        sizes = [model.w1.numel(), model.b1.numel(), model.w2.numel(), model.b2.numel()]
        w1, b1, w2, b2 = np.split(vec.numpy().astype(np.float64), np.cumsum(sizes)[:-1])
        out = cls.like(model)
        n_in = model.w1.shape[1]
        out.a1[:, :n_in] = w1.reshape(model.w1.shape)
        out.a1[:, n_in] = b1.reshape(model.b1.shape)
        out.w2[...] = w2.reshape(model.w2.shape)
        out.b2[...] = b2.reshape(model.b2.shape)
        return out


def _moment_sse_and_grads(p: _Params, S: np.ndarray, yy: float, n_in: int,
                          grad: _Params | None = None) -> float:
    """Sum of squared errors of a batch from its second moments; optionally the gradient of
    its MSE, written into ``grad``.

    Because both layers are linear, the prediction is [x, 1] A with A = A1 W2 + [0; b2] and
    A1 = [W1; b1], so the batch enters the loss only through its moments
    S = [x, 1, y]^T [x, 1, y] (per group, inputs scaled):
    SSE = <A, Sxx A> - 2 <A, Sxy> + sum y^2, and with the residual correlation
    C = Sxx A - Sxy: dA1 = C W2^T, dW2 = A1^T C, db2 = C's last row. This is the gradient
    autograd gives through the two layers, at a cost independent of the batch size: the
    batch itself is touched once, by the Gram product. S: (G, m, m) float64.
    """
    a = n_in + 1
    A = p.a1 @ p.w2  # (G, a, n_out)
    A[:, n_in] += p.b2
    Sxy = S[:, :a, a:]
    SA = S[:, :a, :a] @ A
    C = SA - Sxy
    sse = float(np.vdot(A, C - Sxy)) + yy
    if grad is not None:
        C *= 2.0 / (S[0, n_in, n_in] * A.shape[0] * A.shape[2])  # batch size x all outputs
        np.matmul(C, p.w2.transpose(0, 2, 1), out=grad.a1)
        np.matmul(p.a1.transpose(0, 2, 1), C, out=grad.w2)
        grad.b2[...] = C[:, n_in]
    return max(sse, 0.0)  # rounding can take an exact fit a hair below zero


def train(
    model: InverseMap,
    X: np.ndarray,
    Y: np.ndarray,
    epochs: int,
    params: TrainParams,
    seed: int,
) -> TrainResult:
    """Fit ``model`` in place to Y (N, 12) from X (N, 28); see ``train_rows``."""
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
) -> TrainResult:
    """Fit ``model`` in place to samples given as ``sample_rows``, continuing from its state.

    Adam (state kept on ``model.adam``) on the MSE over all activations; a seeded random
    ``val_fraction`` split; seeded shuffled minibatches; early stopping after ``patience``
    epochs without a strictly lower validation loss. At the end the weights and the Adam
    state of the best-validation epoch are restored; the starting weights count as a
    candidate, so a warm-started call never leaves the map worse on its validation split.

    Minibatches (``params.batch_block``): 1 reshuffles every row each epoch and reduces each
    minibatch to its (41, 41) Gram matrix (``_row_batches``); more sums the moments of blocks
    of that many rows cut once per call (``_block_batches``). Either way the loss and the
    exact gradient of each minibatch follow from its moments (``_moment_sse_and_grads``); the
    validation split is reduced once per call, so each epoch's validation loss costs no pass
    over the data.
    Weights and Adam moments are float32 (as checkpointed); the update arithmetic is float64.
    """
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 0:
        raise ValueError(f"epochs must be a non-negative int, got {epochs!r}")
    if rows.ndim != 2 or rows.shape[1] != N_ROW or rows.dtype != torch.float32:
        raise ValueError(f"rows must be float32 of shape (N, {N_ROW}) (see sample_rows), got "
                         f"{rows.dtype} {tuple(rows.shape)}")
    n = rows.shape[0]
    n_val = int(round(params.val_fraction * n))
    n_train = n - n_val
    if n_val < 1 or n_train < 1:
        raise ValueError(f"{n} samples are too few for val_fraction {params.val_fraction}")
    mom = _Moments.of(model)
    gen = torch.Generator().manual_seed(int(seed))
    perm = torch.randperm(n, generator=gen)
    val = rows.index_select(0, perm[:n_val]).double()
    S_val, yy_val = mom.blocks((val.T @ val).numpy().ravel())
    del val
    if not (np.all(np.isfinite(S_val)) and math.isfinite(yy_val)):
        raise ValueError("training samples are not finite")
    train_idx = perm[n_val:]

    if model.adam is None:
        model.adam = AdamState.zeros(model.flat.numel())
    beta1, beta2 = ADAM_BETAS
    lr = params.lr
    p = _Params.from_model_layout(model, model.flat.detach())
    theta = p.flat
    m = _Params.from_model_layout(model, model.adam.exp_avg).flat
    v = _Params.from_model_layout(model, model.adam.exp_avg_sq).flat
    step = model.adam.step
    grad = _Params.like(model)
    g = grad.flat
    denom = np.empty_like(theta)

    def val_loss() -> float:
        """On the float32 weights that would be kept, so every reported loss is reproducible."""
        return _moment_sse_and_grads(p.rounded(model), S_val, yy_val, mom.n_in) / (
            n_val * N_MUSCLES)

    def keep() -> tuple:
        return (p.to_model_layout(model), p.to_model_layout(model, m),
                p.to_model_layout(model, v), step)

    result = TrainResult()
    best = result.initial_val_loss = val_loss()
    kept = keep()
    epoch_batches = (_row_batches if params.batch_block == 1 else _block_batches)(
        rows, train_idx, params, mom, gen)
    stale = 0
    for epoch in range(1, epochs + 1):
        total = 0.0
        for S, yy in epoch_batches():
            sse = _moment_sse_and_grads(p, S, yy, mom.n_in, grad)
            if not math.isfinite(sse):
                raise ValueError("training samples are not finite")
            total += sse
            # Adam (Kingma & Ba 2015; torch.optim.Adam's formula, no weight decay)
            step += 1
            m *= beta1
            m += (1 - beta1) * g
            v *= beta2
            v += (1 - beta2) * (g * g)
            np.sqrt(v, out=denom)
            denom *= 1.0 / math.sqrt(1 - beta2**step)
            denom += ADAM_EPS
            theta -= (lr / (1 - beta1**step)) * (m / denom)
        loss = val_loss()
        result.train_loss.append(total / (n_train * N_MUSCLES))
        result.val_loss.append(loss)
        result.epochs_run = epoch
        if loss < best:
            best, stale, result.best_epoch = loss, 0, epoch
            kept = keep()
        else:
            stale += 1
            if stale >= params.patience:
                break
    flat32, m32, v32, step = kept
    model.flat.copy_(torch.from_numpy(flat32))
    model.adam = AdamState(step, torch.from_numpy(m32), torch.from_numpy(v32))
    result.best_val_loss = best
    return result


Batches = Callable[[], Iterator[tuple[np.ndarray, float]]]


def _row_batches(rows: torch.Tensor, train_idx: torch.Tensor, params: TrainParams,
                 mom: _Moments, gen: torch.Generator) -> Batches:
    """Each epoch: every training row reshuffled, each minibatch gathered and reduced to its
    Gram matrix by one matrix product."""
    n_train, bs = len(train_idx), params.batch_size
    starts = range(0, n_train, bs)
    buf = torch.empty((min(bs, n_train), N_ROW), dtype=torch.float32)
    batches = [buf[: min(bs, n_train - s)] for s in starts]
    batches_t = [b.T for b in batches]
    gram = torch.empty((N_ROW, N_ROW), dtype=torch.float32)
    gram_flat = gram.numpy().reshape(-1)

    def epoch() -> Iterator[tuple[np.ndarray, float]]:
        order = train_idx.index_select(0, torch.randperm(n_train, generator=gen))
        for s, xb, xb_t in zip(starts, batches, batches_t, strict=True):
            torch.index_select(rows, 0, order[s : s + bs], out=xb)
            torch.mm(xb_t, xb, out=gram)
            yield mom.blocks(gram_flat)

    return epoch


#: Blocks ``_block_batches`` reduces at once (its rows and Gram matrices in float32): small
#: against a call's moments, large enough that one ``bmm`` covers many blocks.
BLOCK_CHUNK = 256


def _block_batches(rows: torch.Tensor, train_idx: torch.Tensor, params: TrainParams,
                   mom: _Moments, gen: torch.Generator) -> Batches:
    """Each epoch: the call's blocks of ``batch_block`` rows reshuffled, each minibatch the
    sum of its blocks' moments.

    The training rows, in the random order of the call's split, are cut into blocks once per
    call and each block is reduced to its moments once, so an epoch costs a sum over blocks,
    not a pass over the rows. A minibatch is still a uniformly random set of ``batch_size``
    rows and the batches of an epoch still partition the training rows, with the same sizes
    as ``_row_batches``' (the block short of ``batch_block`` rows, if any, always goes last);
    what differs is that rows of one block meet in the same minibatch in every epoch of the
    call.
    """
    n_train, bs, blk = len(train_idx), params.batch_size, params.batch_block
    n_blocks, rest = divmod(n_train, blk)
    # The rows in the split's random order, cut into random blocks, reduced a chunk of blocks
    # at a time: the call holds its float64 moments, not a copy of the rows and their Grams.
    moments = np.empty((n_blocks, mom.index.size))
    sq = np.empty(n_blocks)
    for s in range(0, n_blocks, BLOCK_CHUNK):
        e = min(s + BLOCK_CHUNK, n_blocks)
        x = rows.index_select(0, train_idx[s * blk : e * blk]).view(e - s, blk, N_ROW)
        moments[s:e], sq[s:e] = mom.stacked(torch.bmm(x.transpose(1, 2), x)
                                            .reshape(e - s, N_ROW * N_ROW).numpy())
    tail = rows.index_select(0, train_idx[n_blocks * blk :])
    tail_moments, tail_sq = mom.stacked((tail.T @ tail).reshape(1, N_ROW * N_ROW).numpy())
    per_batch = bs // blk
    n_batches = -(-n_train // bs)

    def epoch() -> Iterator[tuple[np.ndarray, float]]:
        order = torch.randperm(n_blocks, generator=gen).numpy()
        for b in range(n_batches):
            pick = order[b * per_batch : (b + 1) * per_batch]
            S, yy = moments[pick].sum(axis=0), float(sq[pick].sum())
            if b == n_batches - 1 and rest:
                S, yy = S + tail_moments[0], yy + float(tail_sq[0])
            yield mom.scaled(S), yy

    return epoch


def predict(model: InverseMap, X: np.ndarray) -> np.ndarray:
    """Activations (N, 12) in ACT_COLS order, float64, for raw inputs X (N, 28)."""
    with torch.no_grad():
        return model(torch.as_tensor(np.asarray(X))).double().numpy()


def to_affine(model: InverseMap) -> tuple[np.ndarray, np.ndarray]:
    """The whole map as act = W @ x + b over the RAW 28-vector: W (12, 28), b (12,), float64.

    Possible because every activation is the identity. The input scaling and the group
    structure are folded in; W is zero where a net does not see an input.
    """
    w1 = model.w1.detach().double().numpy()
    b1 = model.b1.detach().double().numpy()
    w2 = model.w2.detach().double().numpy()
    b2 = model.b2.detach().double().numpy()
    scale = model.scale.numpy()
    ins, outs = model.in_idx.numpy(), model.out_idx.numpy()
    W = np.zeros((N_MUSCLES, N_INPUTS))
    b = np.zeros(N_MUSCLES)
    for g in range(ins.shape[0]):  # at most 4 tiny groups, once per trial
        A = w1[g] @ w2[g]  # (n_in, n_out)
        W[np.ix_(outs[g], ins[g])] += A.T / scale[ins[g]]
        b[outs[g]] += b1[g] @ w2[g] + b2[g]
    return W, b


def row_moments(rows: torch.Tensor) -> np.ndarray:
    """Second moments sum r r^T (41, 41), float64, of samples given as ``sample_rows``.

    The constant column makes them hold the row count and the column sums too, so they are
    all ``least_squares_from_moments`` needs; the moments of two sets add up to their union's,
    so a growing dataset keeps them up to date at the cost of its new rows only.
    """
    r = torch.as_tensor(_check_2d(rows, N_ROW, "rows")).double()
    return (r.T @ r).numpy()


def least_squares_affine(rows: torch.Tensor, spec: NetSpec) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares reference on ``rows`` (``sample_rows`` layout); see
    ``least_squares_from_moments``."""
    return least_squares_from_moments(row_moments(rows), spec)


#: An input whose variance is at most this fraction of its squared mean is constant (touch in
#: air): rounding leaves such a column a variance of a few ulps, not 0.
CONSTANT_INPUT_RTOL = 1e-12


def least_squares_from_moments(moments: np.ndarray, spec: NetSpec
                               ) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares reference: the best affine map of ``spec``'s inputs and leg structure.

    Fits, per net of ``spec`` (one for ``single``, one per leg otherwise), the affine map of
    that net's inputs to its activations with the smallest squared error on the samples whose
    ``row_moments`` are given, in closed form. It is what a perfectly trained linear net could
    reach on the same data (the net's hidden width can only restrict it), so its error beside
    G2P's tells whether the body or the learning sets the error. Returned like ``to_affine``:
    act = W @ x + b over the raw 28 inputs.

    The normal equations of the standardised inputs (their correlation matrix) are solved by
    ``numpy.linalg.lstsq`` (minimum norm if they are singular); a constant input gets the
    weight 0. Working from the moments, the fit costs nothing per sample: the learning loop
    refits it after every stage.
    """
    moments = np.asarray(moments, dtype=np.float64)
    if moments.shape != (N_ROW, N_ROW):
        raise ValueError(f"moments must have shape ({N_ROW}, {N_ROW}), got {moments.shape}")
    n = moments[N_INPUTS, N_INPUTS]
    if not n >= 1:
        raise ValueError("least_squares_affine needs at least one row")
    mean = moments[N_INPUTS] / n  # of every column (the constant's is 1)
    cov = moments / n - np.outer(mean, mean)
    ins, outs, _ = group_indices(spec)
    W = np.zeros((N_MUSCLES, N_INPUTS))
    b = np.zeros(N_MUSCLES)
    for i, o in zip(ins, outs, strict=True):
        i, y = np.asarray(i), N_INPUTS + 1 + np.asarray(o)
        var = np.diag(cov)[i]
        varying = var > CONSTANT_INPUT_RTOL * mean[i] ** 2
        sd = np.sqrt(np.where(varying, var, 1.0))
        v = i[varying]  # a constant input's weight stays 0
        corr = cov[np.ix_(v, v)] / np.outer(sd[varying], sd[varying])
        beta = np.zeros((len(i), len(y)))
        beta[varying], *_ = np.linalg.lstsq(corr, cov[np.ix_(v, y)] / sd[varying, None],
                                            rcond=None)
        W[np.ix_(o, i)] = (beta / sd[:, None]).T
        b[o] = mean[y] - (mean[i] / sd) @ beta
    return W, b


def save_checkpoint(model: InverseMap, path: str | os.PathLike, metadata: dict) -> None:
    """Write weights, scale, NetSpec, Adam state and metadata atomically (``io.atomic_write``).

    ``metadata`` must be JSON-serialisable; it is stored as a JSON string so that what is
    loaded back compares exactly like JSON values (tuples become lists, and so on).
    """
    path = Path(path)
    try:
        meta_json = json.dumps(metadata, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"checkpoint metadata is not JSON-serialisable: {exc}") from exc
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "spec": asdict(model.spec),
        "scale": model.scale.clone(),
        "weights": {k: v.detach().clone() for k, v in model.state_dict().items()},
        "adam": None if model.adam is None else asdict(model.adam),
        "metadata": meta_json,
    }
    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            torch.save(payload, fh)

    atomic_write(path, write)


def load_checkpoint(
    path: str | os.PathLike, expect: dict | None = None
) -> tuple[InverseMap, dict]:
    """Load a checkpoint written by ``save_checkpoint``; returns (model, metadata).

    Raises ValueError naming the file if it is not a valid checkpoint, or if any key of
    ``expect`` is missing from the metadata or differs from it (e.g. another configuration).
    """
    path = Path(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many types for truncated or foreign files
        raise ValueError(f"{path}: not a readable inverse-map checkpoint ({exc})") from exc
    try:
        if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("missing inverse-map format marker")
        if payload.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"unsupported version {payload.get('version')!r}")
        metadata = json.loads(payload["metadata"])
        if not isinstance(metadata, dict):
            raise ValueError("metadata is not a JSON object")
        spec = NetSpec(**payload["spec"])
        model = InverseMap(spec, payload["scale"].numpy(), seed=0)
        model.load_state_dict(payload["weights"], strict=True)
        adam = payload["adam"]
        if adam is not None:
            n = model.flat.numel()
            moments = (adam["exp_avg"], adam["exp_avg_sq"])
            if any(m.shape != (n,) or m.dtype != torch.float32 for m in moments):
                raise ValueError("Adam state does not match the weights")
            model.adam = AdamState(int(adam["step"]), *(m.contiguous() for m in moments))
    except Exception as exc:
        raise ValueError(f"{path}: invalid inverse-map checkpoint ({exc})") from exc
    for key, want in (expect or {}).items():
        want = json.loads(json.dumps(want))  # compare as JSON values, like the stored ones
        if key not in metadata:
            raise ValueError(f"{path}: metadata has no key {key!r} (expected {want!r})")
        if metadata[key] != want:
            raise ValueError(
                f"{path}: metadata {key!r} is {metadata[key]!r}, expected {want!r}"
            )
    return model, metadata
