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
    start = len(q_desired) - max(1, int(round(window * len(q_desired))))
    err = q_desired[start:] - q_measured[start:]
    return float(np.sqrt(np.mean(err**2)))
