"""The study's error measure, in one place."""

from __future__ import annotations

import numpy as np


def rmse(q_desired: np.ndarray, q_measured: np.ndarray, window: float = 0.5) -> float:
    """Joint-angle RMSE (rad) over all joints and the last ``window`` fraction of the trial.

    The paper scores the last half of each 10 s trial, after the start-up transient.
    """
    q_desired, q_measured = np.asarray(q_desired), np.asarray(q_measured)
    if q_desired.shape != q_measured.shape:
        raise ValueError(f"shapes differ: desired {q_desired.shape}, measured {q_measured.shape}")
    if not 0 < window <= 1:
        raise ValueError(f"window must be in (0, 1], got {window}")
    err = _window(q_desired, window) - _window(q_measured, window)
    return float(np.sqrt(np.mean(err**2)))


def _window(q: np.ndarray, window: float) -> np.ndarray:
    return q[len(q) - max(1, int(round(window * len(q)))):]


def rmse_rel(q_desired: np.ndarray, q_measured: np.ndarray, window: float = 0.5) -> float:
    """RMSE over the RMS swing of the desired angles: a box-independent error (1 = no tracking).

    The denominator is the RMS of each joint's desired angle about that joint's own mean over
    the same window, pooled over the joints (the motion the controller must produce), so the
    narrow and the wide task box are compared fairly. NaN when the desired angles are constant.
    """
    num = rmse(q_desired, q_measured, window)
    qd = _window(np.asarray(q_desired, dtype=np.float64), window)
    swing = float(np.sqrt(np.mean((qd - qd.mean(axis=0)) ** 2)))
    return num / swing if swing > 0 else float("nan")
