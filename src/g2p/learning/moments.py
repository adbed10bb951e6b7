"""The linear map's loss read off second moments, and the epochs of Adam steps built on it.

Because both layers of the linear net are linear, a batch enters the loss and its exact
gradient only through its second moments ``S = [x, 1, y]^T [x, 1, y]``: a minibatch is reduced
to its moments (summed blocks of rows, or row by row in one compiled loop per epoch,
``g2p.learning.minibatch``), and the loss and gradient are read off them at a cost
independent of the batch size. ``g2p.learning.training`` chooses the path and runs the
epochs with early stopping; Adam's step (``adam_step``) is shared with the gradient path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch

from g2p.learning import minibatch
from g2p.learning.net import InverseMap
from g2p.names import Layout


class TrainParams(Protocol):
    """What the epochs read of ``g2p.learning.training.TrainParams`` (named here, so the
    moments need nothing of the training loop that runs them)."""

    batch_size: int
    batch_block: int
    lr: float

#: Adam's moment decay rates and epsilon, fixed to the standard values of Kingma & Ba (2015)
#: (also torch.optim.Adam's); only the learning rate is a study parameter.
ADAM_BETAS: tuple[float, float] = (0.9, 0.999)
ADAM_EPS = 1e-8


def row_width(layout: Layout) -> int:
    """The width of ``sample_rows`` for a body: its inputs, the constant, its muscles."""
    return layout.n_inputs + 1 + layout.n_muscles


@dataclass
class Moments:
    """How ``train_rows`` reads a model's loss off a (R, R) Gram matrix of raw rows
    (R = ``row_width``: the quadruped's 41).

    ``index`` cuts each group's block [scaled inputs, 1, targets] (G, m, m) out of the
    flattened Gram matrix, ``factor`` applies the input scaling to it, ``yy`` picks the
    diagonal entries of the targets (their sum of squares). m = n_in + 1 + n_out.
    ``cols`` (G, m) are those columns of the rows and ``z`` (G, m) their scaling, as the
    compiled row-by-row epoch (``g2p.learning.minibatch``) reads them off the rows.
    """

    index: np.ndarray
    factor: np.ndarray
    yy: np.ndarray
    n_in: int
    cols: np.ndarray
    z: np.ndarray
    n_row: int  # the rows' width (``row_width``)

    @classmethod
    def of(cls, model: InverseMap) -> Moments:
        ins, outs = model.in_idx.numpy(), model.out_idx.numpy()
        n_inputs, n_muscles = model.layout.n_inputs, model.layout.n_muscles
        n_row = row_width(model.layout)
        ones = np.full((ins.shape[0], 1), n_inputs)
        cols = np.concatenate([ins, ones, n_inputs + 1 + outs], axis=1)
        z = np.concatenate([1.0 / model.scale.numpy(), np.ones(1 + n_muscles)])
        index = cols[:, :, None] * n_row + cols[:, None, :]
        yy = (n_inputs + 1 + np.arange(n_muscles)) * (n_row + 1)
        return cls(index, z[cols][:, :, None] * z[cols][:, None, :], yy, ins.shape[1],
                   np.ascontiguousarray(cols, dtype=np.int64), np.ascontiguousarray(z[cols]),
                   n_row)

    def stacked(self, grams: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``blocks`` of K flattened Gram matrices (K, R * R) at once, unscaled:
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
        squares, from a flattened (R * R,) Gram matrix."""
        moments, sq = self.stacked(gram.reshape(1, -1))
        return self.scaled(moments[0]), float(sq[0])


@dataclass
class Params:
    """The weights as the moment form uses them: A1 = [W1; b1] (G, n_in + 1, H), W2, b2,
    as views of one flat float64 vector (so Adam updates one vector)."""

    flat: np.ndarray
    a1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray

    @classmethod
    def like(cls, model: InverseMap, flat: np.ndarray | None = None) -> Params:
        g, n_in, h = model.w1.shape
        n_out = model.w2.shape[2]
        sizes = [g * (n_in + 1) * h, g * h * n_out, g * n_out]
        flat = np.zeros(sum(sizes)) if flat is None else flat
        a1, w2, b2 = np.split(flat, np.cumsum(sizes)[:-1])
        return cls(flat, a1.reshape(g, n_in + 1, h), w2.reshape(g, h, n_out),
                   b2.reshape(g, n_out))

    def rounded(self, model: InverseMap) -> Params:
        """The float32 weights these would be saved as (in float64 arithmetic)."""
        return Params.like(model, self.flat.astype(np.float32).astype(np.float64))

    def to_model_layout(self, model: InverseMap, vec: np.ndarray | None = None) -> np.ndarray:
        """This layout's vector (default: the weights) in ``model.flat``'s order, float32."""
        src = Params.like(model, self.flat if vec is None else vec)
        n_in = model.w1.shape[1]
        return np.concatenate([src.a1[:, :n_in].ravel(), src.a1[:, n_in].ravel(),
                               src.w2.ravel(), src.b2.ravel()]).astype(np.float32)

    @classmethod
    def from_model_layout(cls, model: InverseMap, vec: torch.Tensor) -> Params:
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


def moment_sse_and_grads(p: Params, S: np.ndarray, yy: float, n_in: int,
                          grad: Params | None = None, n_rows: float | None = None) -> float:
    """Sum of squared errors of a batch from its second moments; optionally the gradient of
    its MSE, written into ``grad``.

    Because both layers are linear, the prediction is [x, 1] A with A = A1 W2 + [0; b2] and
    A1 = [W1; b1], so the batch enters the loss only through its moments
    S = [x, 1, y]^T [x, 1, y] (per group, inputs scaled):
    SSE = <A, Sxx A> - 2 <A, Sxy> + sum y^2, and with the residual correlation
    C = Sxx A - Sxy: dA1 = C W2^T, dW2 = A1^T C, db2 = C's last row. This is the gradient
    autograd gives through the two layers, at a cost independent of the batch size: the
    batch itself is touched once, by the Gram product. S: (G, m, m) float64.

    Rows scaled by sqrt(w) give the weighted moments sum w r r^T and so the weighted SSE;
    the MSE's gradient then divides by ``n_rows``, the batch's rows (default: the constant's
    moment, which is the row count of unweighted rows and the weights' sum of weighted ones).
    """
    a = n_in + 1
    A = p.a1 @ p.w2  # (G, a, n_out)
    A[:, n_in] += p.b2
    Sxy = S[:, :a, a:]
    SA = S[:, :a, :a] @ A
    C = SA - Sxy
    sse = float(np.vdot(A, C - Sxy)) + yy
    if grad is not None:
        n = S[0, n_in, n_in] if n_rows is None else n_rows
        C *= 2.0 / (n * A.shape[0] * A.shape[2])  # batch size x all outputs
        np.matmul(C, p.w2.transpose(0, 2, 1), out=grad.a1)
        np.matmul(p.a1.transpose(0, 2, 1), C, out=grad.w2)
        grad.b2[...] = C[:, n_in]
    return max(sse, 0.0)  # rounding can take an exact fit a hair below zero


#: One epoch of Adam steps: takes the Adam step count, returns (the epoch's summed SSE, the
#: new step count); the weights and Adam moments are updated in place.
Epoch = Callable[[int], tuple[float, int]]
#: Each epoch's minibatches as (moments, targets' sum of squares[, rows]): the rows, where
#: given, set the MSE's denominator (``moment_sse_and_grads``' ``n_rows``).
Batches = Callable[[], Iterator[tuple]]


def numpy_epochs(batches: Batches, lr: float, mom: Moments, model: InverseMap, p: Params,
                  m: np.ndarray, v: np.ndarray) -> Epoch:
    """Each epoch: an Adam step on ``p.flat`` (moments ``m``, ``v``) per minibatch of
    ``batches``, in numpy."""
    grad = Params.like(model)
    denom = np.empty_like(p.flat)

    def epoch(step: int) -> tuple[float, int]:
        total = 0.0
        for S, yy, *n in batches():
            sse = moment_sse_and_grads(p, S, yy, mom.n_in, grad, n[0] if n else None)
            if not math.isfinite(sse):
                raise ValueError("training samples are not finite")
            total += sse
            step += 1
            adam_step(p.flat, m, v, grad.flat, denom, step, lr)
        return total, step

    return epoch


def adam_step(theta: np.ndarray, m: np.ndarray, v: np.ndarray, g: np.ndarray,
               denom: np.ndarray, step: int, lr: float) -> None:
    """Adam (Kingma & Ba 2015; torch.optim.Adam's formula, no weight decay): step ``step``
    on ``theta`` and its moments, in place, with gradient ``g`` (``denom`` is scratch)."""
    beta1, beta2 = ADAM_BETAS
    m *= beta1
    m += (1 - beta1) * g
    v *= beta2
    v += (1 - beta2) * (g * g)
    np.sqrt(v, out=denom)
    denom *= 1.0 / math.sqrt(1 - beta2**step)
    denom += ADAM_EPS
    theta -= (lr / (1 - beta1**step)) * (m / denom)


def row_order(train_idx: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """An epoch's training rows, every one reshuffled (one ``randperm`` from ``gen``)."""
    return train_idx.index_select(0, torch.randperm(len(train_idx), generator=gen))


def compiled_row_epochs(rows: torch.Tensor, train_idx: torch.Tensor, params: TrainParams,
                         mom: Moments, gen: torch.Generator, model: InverseMap, p: Params,
                         m: np.ndarray, v: np.ndarray) -> Epoch:
    """Each epoch: every training row reshuffled (the order drawn here, in torch), then one
    compiled loop (``g2p.learning.minibatch.row_epoch``) over its minibatches: each one's moments
    summed in float64 from its rows, its loss and gradient, its Adam step."""
    rows_np = np.ascontiguousarray(rows.numpy())
    yy_cols = np.arange(model.layout.n_inputs + 1, mom.n_row, dtype=np.int64)
    n_hidden = model.w1.shape[2]
    beta1, beta2 = ADAM_BETAS

    def epoch(step: int) -> tuple[float, int]:
        order = row_order(train_idx, gen).numpy()
        total, step, ok = minibatch.row_epoch(
            rows_np, order, params.batch_size, mom.cols, mom.z, yy_cols, mom.n_in, n_hidden,
            p.flat, m, v, step, params.lr, beta1, beta2, ADAM_EPS)
        if not ok:
            raise ValueError("training samples are not finite")
        return total, step

    return epoch


def row_batches(rows: torch.Tensor, train_idx: torch.Tensor, params: TrainParams,
                 mom: Moments, gen: torch.Generator) -> Batches:
    """Each epoch: every training row reshuffled, each minibatch gathered and reduced to its
    float32 Gram matrix by one matrix product. The numpy form of the row-by-row epoch, which
    ``train_rows`` used before the compiled one; kept as its reference (tests)."""
    n_train, bs = len(train_idx), params.batch_size
    starts = range(0, n_train, bs)
    buf = torch.empty((min(bs, n_train), mom.n_row), dtype=torch.float32)
    batches = [buf[: min(bs, n_train - s)] for s in starts]
    batches_t = [b.T for b in batches]
    gram = torch.empty((mom.n_row, mom.n_row), dtype=torch.float32)
    gram_flat = gram.numpy().reshape(-1)

    def epoch() -> Iterator[tuple[np.ndarray, float]]:
        order = row_order(train_idx, gen)
        for s, xb, xb_t in zip(starts, batches, batches_t, strict=True):
            torch.index_select(rows, 0, order[s : s + bs], out=xb)
            torch.mm(xb_t, xb, out=gram)
            yield mom.blocks(gram_flat)

    return epoch


#: Blocks ``block_batches`` reduces at once (its rows and Gram matrices in float32): small
#: against a call's moments, large enough that one ``bmm`` covers many blocks.
BLOCK_CHUNK = 256


def block_batches(rows: torch.Tensor, train_idx: torch.Tensor, params: TrainParams,
                   mom: Moments, gen: torch.Generator) -> Batches:
    """Each epoch: the call's blocks of ``batch_block`` rows reshuffled, each minibatch the
    sum of its blocks' moments.

    The training rows, in the random order of the call's split, are cut into blocks once per
    call and each block is reduced to its moments once, so an epoch costs a sum over blocks,
    not a pass over the rows. A minibatch is still a uniformly random set of ``batch_size``
    rows and the batches of an epoch still partition the training rows, with the same sizes
    as ``row_batches``' (the block short of ``batch_block`` rows, if any, always goes last);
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
        x = rows.index_select(0, train_idx[s * blk : e * blk]).view(e - s, blk, mom.n_row)
        moments[s:e], sq[s:e] = mom.stacked(torch.bmm(x.transpose(1, 2), x)
                                            .reshape(e - s, mom.n_row ** 2).numpy())
    tail = rows.index_select(0, train_idx[n_blocks * blk :])
    tail_moments, tail_sq = mom.stacked((tail.T @ tail).reshape(1, mom.n_row ** 2).numpy())
    per_batch = bs // blk
    n_batches = -(-n_train // bs)

    def epoch() -> Iterator[tuple[np.ndarray, float]]:
        order = torch.randperm(n_blocks, generator=gen).numpy()
        for b in range(n_batches):
            pick = order[b * per_batch : (b + 1) * per_batch]
            S, yy = moments[pick].sum(axis=0), float(sq[pick].sum())
            n = len(pick) * blk
            if b == n_batches - 1 and rest:
                S, yy, n = S + tail_moments[0], yy + float(tail_sq[0]), n + rest
            yield mom.scaled(S), yy, float(n)

    return epoch
