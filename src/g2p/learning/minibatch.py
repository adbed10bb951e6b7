"""One training epoch of row-by-row reshuffled minibatches, compiled (``ann.batch_block: 1``).

With small minibatches (the authors' protocol: Keras's 32 rows, every row reshuffled each
epoch) a curriculum makes ~500k minibatch steps, and numpy's per-step overhead (a gather, a
float32 Gram matrix, small matmuls and Adam on a few hundred weights, each a separate call)
dominated the run. ``row_epoch`` does one epoch in one numba loop: per minibatch it gathers
each group's moments straight from the batch's rows, takes its loss and exact gradient from
them (the math of ``g2p.learning.training._moment_sse_and_grads``) and the Adam step written in
``g2p.learning.training.train_rows`` (torch.optim.Adam's formula).

The moments are summed in float64 from the float32 rows (the numpy path summed a float32
Gram matrix), and the small products sum in another order than numpy's, so with
``batch_block: 1`` the weights differ from the numpy path's at rounding level (a test checks
one epoch against it to 1e-9 relative on rows whose float32 Gram matrix is exact, and
training against textbook torch.optim.Adam on autograd's gradient). The loops are plain IEEE
double arithmetic: no fastmath, so no fused multiply-add or reassociation, and every sum runs
in a fixed order (the same seed and data give the same bits); ``error_model="numpy"`` only
drops Python's zero-division checks (no divisor here is zero), which lets LLVM vectorize
Adam's elementwise loop. The ``batch_block > 1`` path does not come here and is unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Groups up to this many columns [inputs, 1, targets] take the register-blocked loops.
NARROW = 16


def row_epoch(rows: np.ndarray, order: np.ndarray, batch_size: int, cols: np.ndarray,
              z: np.ndarray, yy_cols: np.ndarray, n_in: int, n_hidden: int, theta: np.ndarray,
              m: np.ndarray, v: np.ndarray, step: int, lr: float, beta1: float, beta2: float,
              eps: float) -> tuple[float, int, bool]:
    """One epoch of minibatch Adam over ``rows[order]``; ``theta``, ``m``, ``v`` in place.

    rows: float32 (N, R) as ``sample_rows``; order: int64, this epoch's training rows in
    order, cut into minibatches of ``batch_size`` (the last one shorter). cols: int64 (G, mm)
    each group's columns [inputs, the constant 1, targets], z: float64 (G, mm) their scaling,
    so a batch's moment is S[g, i, j] = z[g, i] z[g, j] sum_r x[r, cols[g, i]] x[r, cols[g, j]].
    yy_cols: the target columns (the loss's sum of squares). theta, m, v: float64 in
    ``_Params`` layout, a1 (G, n_in + 1, H), w2 (G, H, n_out), b2 (G, n_out), with
    n_out = mm - n_in - 1 and H = ``n_hidden``.

    Returns (the epoch's summed SSE, the new Adam step, ok); ok is False, and the epoch stops
    at that batch, if a batch's SSE is not finite. Two loop forms, for narrow groups (multi,
    hybrid) and wide ones (single), sum every quantity in the same order: the same bits.
    """
    kernel = _epoch_narrow if cols.shape[1] <= NARROW else _epoch_wide
    return kernel(rows, order, batch_size, cols, z, yy_cols, n_in, n_hidden, theta, m, v, step,
                  lr, beta1, beta2, eps)


@njit(cache=True, nogil=True, error_model="numpy")
def _epoch_narrow(rows, order, batch_size, cols, z, yy_cols, n_in, n_hidden, theta, m, v, step,
                  lr, beta1, beta2, eps):  # pragma: no cover - compiled
    """``row_epoch`` for narrow groups (multi, hybrid): each moment summed over the batch's
    rows in registers, four at a time, from the group's columns gathered transposed."""
    n_groups, mm = cols.shape
    nh = n_hidden
    a = n_in + 1
    n_out = mm - a
    s_a1 = n_groups * a * nh
    s_w2 = n_groups * nh * n_out
    n_par = theta.shape[0]
    grad = np.zeros(n_par)
    mm4 = (mm + 3) // 4 * 4
    factor = np.zeros((n_groups, a, mm4))
    for g in range(n_groups):
        for i in range(a):
            for j in range(mm):
                factor[g, i, j] = z[g, i] * z[g, j]
    ut = np.zeros((mm4, batch_size))  # a group's columns of the batch, transposed
    S = np.zeros((a, mm4))
    A = np.zeros((a, n_out))
    C = np.zeros((a, n_out))
    w2t = np.zeros((n_out, nh))
    n_train = order.shape[0]
    total = 0.0
    for start in range(0, n_train, batch_size):
        nb = min(batch_size, n_train - start)
        yy = 0.0
        for k in range(nb):
            r = order[start + k]
            for c in range(yy_cols.shape[0]):
                y = np.float64(rows[r, yy_cols[c]])
                yy += y * y
        scale = 2.0 / (np.float64(nb) * n_groups * n_out)
        sse = 0.0
        for g in range(n_groups):
            for k in range(nb):
                r = order[start + k]
                for j in range(mm):
                    ut[j, k] = rows[r, cols[g, j]]
            # moments: the upper triangle of [x, 1] x [x, 1, y], rows summed in order
            for i in range(a):
                xi = ut[i]
                for j in range((i // 4) * 4, mm4, 4):
                    x0 = ut[j]
                    x1 = ut[j + 1]
                    x2 = ut[j + 2]
                    x3 = ut[j + 3]
                    s0 = 0.0
                    s1 = 0.0
                    s2 = 0.0
                    s3 = 0.0
                    for k in range(nb):
                        u = xi[k]
                        s0 += u * x0[k]
                        s1 += u * x1[k]
                        s2 += u * x2[k]
                        s3 += u * x3[k]
                    f = factor[g, i]
                    S[i, j] = s0 * f[j]
                    S[i, j + 1] = s1 * f[j + 1]
                    S[i, j + 2] = s2 * f[j + 2]
                    S[i, j + 3] = s3 * f[j + 3]
                for j in range((i // 4) * 4):
                    S[i, j] = S[j, i]
            oa = g * a * nh
            ow = s_a1 + g * nh * n_out
            ob = s_a1 + s_w2 + g * n_out
            for h in range(nh):
                for o in range(n_out):
                    w2t[o, h] = theta[ow + h * n_out + o]
            for i in range(a):
                for o in range(n_out):
                    wo = w2t[o]
                    acc = 0.0
                    for h in range(nh):
                        acc += theta[oa + i * nh + h] * wo[h]
                    A[i, o] = acc
            for o in range(n_out):
                A[n_in, o] += theta[ob + o]
            for i in range(a):
                si = S[i]
                for o in range(n_out):
                    acc = 0.0
                    for k in range(a):
                        acc += si[k] * A[k, o]
                    sxy = si[a + o]
                    c = acc - sxy
                    sse += A[i, o] * (c - sxy)
                    C[i, o] = c * scale
            for i in range(a):
                ci = C[i]
                for h in range(nh):
                    acc = 0.0
                    for o in range(n_out):
                        acc += ci[o] * w2t[o, h]
                    grad[oa + i * nh + h] = acc
            for h in range(nh):
                for o in range(n_out):
                    acc = 0.0
                    for i in range(a):
                        acc += theta[oa + i * nh + h] * C[i, o]
                    grad[ow + h * n_out + o] = acc
            for o in range(n_out):
                grad[ob + o] = C[n_in, o]
        sse += yy
        if not math.isfinite(sse):
            return total, step, False
        total += max(sse, 0.0)  # rounding can take an exact fit a hair below zero
        step += 1
        _adam(theta, m, v, grad, step, lr, beta1, beta2, eps)
    return total, step, True


@njit(cache=True, nogil=True, error_model="numpy")
def _epoch_wide(rows, order, batch_size, cols, z, yy_cols, n_in, n_hidden, theta, m, v, step,
                lr, beta1, beta2, eps):  # pragma: no cover - compiled
    """``row_epoch`` for wide groups (the single net): per row, each moment row updated
    along the group's columns, so the innermost loops are long."""
    n_groups, mm = cols.shape
    n_hid = n_hidden
    a = n_in + 1
    n_out = mm - a
    s_a1 = n_groups * a * n_hid
    s_w2 = n_groups * n_hid * n_out
    a1 = theta[:s_a1].reshape((n_groups, a, n_hid))
    w2 = theta[s_a1 : s_a1 + s_w2].reshape((n_groups, n_hid, n_out))
    b2 = theta[s_a1 + s_w2 :].reshape((n_groups, n_out))
    grad = np.empty_like(theta)
    ga1 = grad[:s_a1].reshape((n_groups, a, n_hid))
    gw2 = grad[s_a1 : s_a1 + s_w2].reshape((n_groups, n_hid, n_out))
    gb2 = grad[s_a1 + s_w2 :].reshape((n_groups, n_out))

    factor = np.empty((n_groups, a, mm))
    for g in range(n_groups):
        for i in range(a):
            for j in range(mm):
                factor[g, i, j] = z[g, i] * z[g, j]
    u = np.empty(mm)
    S = np.empty((n_groups, a, mm))
    A = np.empty((n_groups, a, n_out))
    C = np.empty((n_groups, a, n_out))
    n_train = order.shape[0]
    total = 0.0
    for start in range(0, n_train, batch_size):
        stop = min(start + batch_size, n_train)
        # The batch's moments, float64 from its rows (only the rows [x, 1] of each block).
        S[:] = 0.0
        yy = 0.0
        for k in range(start, stop):
            r = order[k]
            for c in range(yy_cols.shape[0]):
                y = np.float64(rows[r, yy_cols[c]])
                yy += y * y
            for g in range(n_groups):
                for j in range(mm):
                    u[j] = rows[r, cols[g, j]]
                for i in range(a):
                    ui = u[i]
                    for j in range(mm):
                        S[g, i, j] += ui * u[j]
        for g in range(n_groups):
            for i in range(a):
                for j in range(mm):
                    S[g, i, j] *= factor[g, i, j]
        # SSE and gradient from the moments (as _moment_sse_and_grads).
        sse = 0.0
        for g in range(n_groups):
            for i in range(a):
                for o in range(n_out):
                    A[g, i, o] = 0.0
                for h in range(n_hid):
                    w = a1[g, i, h]
                    for o in range(n_out):
                        A[g, i, o] += w * w2[g, h, o]
            for o in range(n_out):
                A[g, n_in, o] += b2[g, o]
            for i in range(a):
                for o in range(n_out):
                    C[g, i, o] = 0.0
                for k in range(a):
                    s = S[g, i, k]
                    for o in range(n_out):
                        C[g, i, o] += s * A[g, k, o]
                for o in range(n_out):
                    sxy = S[g, i, a + o]
                    C[g, i, o] -= sxy
                    sse += A[g, i, o] * (C[g, i, o] - sxy)
        sse += yy
        if not math.isfinite(sse):
            return total, step, False
        total += max(sse, 0.0)  # rounding can take an exact fit a hair below zero
        # batch rows x all outputs (as the narrow loop: with weighted rows, not their sum)
        scale = 2.0 / (np.float64(stop - start) * n_groups * n_out)
        for g in range(n_groups):
            for h in range(n_hid):
                for o in range(n_out):
                    gw2[g, h, o] = 0.0
            for i in range(a):
                for o in range(n_out):
                    C[g, i, o] *= scale
                for h in range(n_hid):
                    acc = 0.0
                    for o in range(n_out):
                        acc += C[g, i, o] * w2[g, h, o]
                    ga1[g, i, h] = acc
                    w = a1[g, i, h]
                    for o in range(n_out):
                        gw2[g, h, o] += w * C[g, i, o]
            for o in range(n_out):
                gb2[g, o] = C[g, n_in, o]
        step += 1
        _adam(theta, m, v, grad, step, lr, beta1, beta2, eps)
    return total, step, True


@njit(cache=True, nogil=True, error_model="numpy")
def _adam(theta, m, v, grad, step, lr, beta1, beta2, eps):  # pragma: no cover - compiled
    """Adam step ``step`` (Kingma & Ba 2015; torch.optim.Adam's formula, no weight decay),
    each operation as ``train_rows`` writes it in numpy, in place."""
    bc2 = 1.0 / math.sqrt(1.0 - math.pow(beta2, float(step)))
    step_size = lr / (1.0 - math.pow(beta1, float(step)))
    c1 = 1.0 - beta1
    c2 = 1.0 - beta2
    for p in range(theta.shape[0]):
        gp = grad[p]
        mp = m[p] * beta1 + c1 * gp
        vp = v[p] * beta2 + c2 * (gp * gp)
        m[p] = mp
        v[p] = vp
        theta[p] = theta[p] - step_size * (mp / (math.sqrt(vp) * bc2 + eps))
