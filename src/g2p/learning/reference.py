"""The least-squares reference: the best affine map of a configuration's inputs, in closed form.

Fitted on the same rows as G2P's net, it is what a perfectly trained linear net could reach,
so its error beside G2P's says whether the body or the learning sets the error.
"""

from __future__ import annotations

import numpy as np
import torch

from g2p.learning.moments import row_width
from g2p.learning.net import NetSpec, group_indices


def row_moments(rows: torch.Tensor, weights: np.ndarray | None = None) -> np.ndarray:
    """Second moments sum r r^T (R, R), float64, of samples given as ``sample_rows``.

    The constant column makes them hold the row count and the column sums too, so they are
    all ``least_squares_from_moments`` needs; the moments of two sets add up to their union's,
    so a growing dataset keeps them up to date at the cost of its new rows only. ``weights``
    (one per row, a data policy's): the weighted moments sum w r r^T, whose fit is the
    weighted least squares (the constant's entry is then the weights' sum).
    """
    if rows.ndim != 2:
        raise ValueError(f"rows must be 2-D (see sample_rows), got shape {tuple(rows.shape)}")
    r = torch.as_tensor(rows).double()
    if weights is None:
        return (r.T @ r).numpy()
    w = torch.as_tensor(np.asarray(weights, dtype=np.float64))
    if w.shape != (r.shape[0],):
        raise ValueError(f"{tuple(w.shape)} weights for {r.shape[0]} rows")
    return ((r * w[:, None]).T @ r).numpy()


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
    act = W @ x + b over the raw inputs.

    The normal equations of the standardised inputs (their correlation matrix) are solved by
    ``numpy.linalg.lstsq`` (minimum norm if they are singular); a constant input gets the
    weight 0. Working from the moments, the fit costs nothing per sample: the learning loop
    refits it after every stage.
    """
    moments = np.asarray(moments, dtype=np.float64)
    n_row, n_inputs, n_muscles = (row_width(spec.layout), spec.layout.n_inputs,
                                  spec.layout.n_muscles)
    if moments.shape != (n_row, n_row):
        raise ValueError(f"moments must have shape ({n_row}, {n_row}), got {moments.shape}")
    n = moments[n_inputs, n_inputs]
    if not n >= 1:
        raise ValueError("least_squares_affine needs at least one row")
    mean = moments[n_inputs] / n  # of every column (the constant's is 1)
    cov = moments / n - np.outer(mean, mean)
    ins, outs, _ = group_indices(spec)
    W = np.zeros((n_muscles, n_inputs))
    b = np.zeros(n_muscles)
    for i, o in zip(ins, outs, strict=True):
        i, y = np.asarray(i), n_inputs + 1 + np.asarray(o)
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


