"""The error measure (RMSE over the last half) and the audit's grid coverage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from g2p.analysis.audit import free_postures, grid_coverage
from g2p.learning.metrics import rmse, rmse_rel
from g2p.names import QUADRUPED

THIGH = (-0.8, 0.6)
SHIN = (-1.0, 0.8)


def test_rmse_last_half_only():
    q_d = np.zeros((4, 2))
    q_m = np.array([[10.0, 10.0], [10.0, 10.0], [1.0, 1.0], [3.0, 3.0]])
    # last half: errors 1, 1, 3, 3 -> sqrt((1 + 1 + 9 + 9) / 4) = sqrt(5)
    assert rmse(q_d, q_m) == pytest.approx(math.sqrt(5))
    assert rmse(q_d, q_m, window=0.5) == pytest.approx(math.sqrt(5))
    # whole trial: (4 * 100 + 20) / 8
    assert rmse(q_d, q_m, window=1.0) == pytest.approx(math.sqrt(52.5))
    # the first half never matters
    q_m2 = q_m.copy()
    q_m2[:2] = -1e6
    assert rmse(q_d, q_m2) == pytest.approx(math.sqrt(5))


def test_rmse_known_values():
    assert rmse(np.zeros((10, 8)), np.zeros((10, 8))) == 0.0
    assert rmse(np.zeros((10, 8)), np.full((10, 8), 0.3)) == pytest.approx(0.3)
    assert rmse(np.ones((6, 8)), -np.ones((6, 8))) == pytest.approx(2.0)  # sign-free
    # 1-D input, last quarter of 8 samples = last 2: errors 3 and 4 -> sqrt(12.5)
    q = np.array([0, 0, 0, 0, 0, 0, 3.0, 4.0])
    assert rmse(np.zeros(8), q, window=0.25) == pytest.approx(math.sqrt(12.5))
    # a tiny window still scores the last sample
    assert rmse(np.zeros(8), q, window=1e-6) == pytest.approx(4.0)
    # symmetric in its arguments
    a, b = np.random.default_rng(0).normal(size=(2, 20, 8))
    assert rmse(a, b) == pytest.approx(rmse(b, a))
    assert rmse(a, b) == pytest.approx(np.sqrt(np.mean((a[10:] - b[10:]) ** 2)))


def test_rmse_shape_mismatch():
    with pytest.raises(ValueError, match="shape"):
        rmse(np.zeros((10, 8)), np.zeros((10, 7)))
    with pytest.raises(ValueError):
        rmse(np.zeros((10, 8)), np.zeros((9, 8)))


@pytest.mark.parametrize("window", [0.0, -0.5, 1.5])
def test_rmse_bad_window(window):
    with pytest.raises(ValueError, match="window"):
        rmse(np.zeros((4, 2)), np.zeros((4, 2)), window=window)


def _cell_centres(n: int) -> np.ndarray:
    """One (thigh, shin) posture at the centre of every cell of the n x n grid."""
    th = THIGH[0] + (np.arange(n) + 0.5) * (THIGH[1] - THIGH[0]) / n
    sh = SHIN[0] + (np.arange(n) + 0.5) * (SHIN[1] - SHIN[0]) / n
    return np.array([(a, b) for a in th for b in sh])


def _all_legs(pairs: np.ndarray) -> np.ndarray:
    return np.tile(pairs, (1, 4))


def test_grid_coverage_full():
    q = _all_legs(_cell_centres(8))
    assert q.shape == (64, 8)
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(1.0)
    # repeated postures do not count twice
    assert grid_coverage(np.vstack([q, q]), [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(1.0)


def test_grid_coverage_one_cell():
    c = _cell_centres(8)[20]  # cells are 0.175 x 0.225 rad
    q = _all_legs(c + np.array([[0.0, 0.0], [0.08, -0.1], [-0.08, 0.1], [0.01, 0.02]]))
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(1 / 64)


def test_grid_coverage_outside_box():
    q = _all_legs(np.array([[0.65, 0.0], [-0.9, 0.0], [0.0, 0.85], [0.0, -1.1], [1.0, 1.0]]))
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == 0.0


def test_grid_coverage_edges():
    # the lower edge belongs to the box, the upper edge does not
    q = _all_legs(np.array([[THIGH[0], SHIN[0]]]))
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(1 / 64)
    q = _all_legs(np.array([[THIGH[1], SHIN[1]]]))
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == 0.0


def test_grid_coverage_averages_legs():
    full = _cell_centres(8)
    q = np.full((64, 8), 5.0)  # legs outside the box...
    q[:, 0:2] = full  # ... except RB, which reaches every cell
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(0.25)
    q[:, 6:8] = full[0]  # LF: one cell
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx((1 + 1 / 64) / 4)


def test_grid_coverage_other_grid():
    q = _all_legs(_cell_centres(4))
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 4) == pytest.approx(1.0)
    assert grid_coverage(q, [THIGH, SHIN] * 4, QUADRUPED, 8) == pytest.approx(16 / 64)
    assert grid_coverage(q[:8], [THIGH, SHIN] * 4, QUADRUPED, 4) == pytest.approx(8 / 16)


def test_free_postures(bodies):
    b = bodies["floor"]
    m = b.model
    lo, hi = m.jnt_range[-8:, 0], m.jnt_range[-8:, 1]
    q = np.array([np.zeros(8), lo, hi, lo + 0.1, np.where(np.arange(8) == 3, hi - 0.01, 0.0)])
    np.testing.assert_array_equal(free_postures(q, b, 0.05), [True, False, False, True, False])
    np.testing.assert_array_equal(free_postures(q, b, 0.2), [True, False, False, False, False])


@pytest.mark.parametrize("offset", [0.02, -0.05])
def test_rmse_rel_of_offset_sinusoid(offset):
    # q_des = c + A sin(w t) per joint (whole cycles in the window): its swing about the mean is
    # A / sqrt(2); a constant tracking offset d gives RMSE |d|, so rmse_rel = |d| sqrt(2) / A.
    dt, f = 0.0025, 1.5
    t = np.arange(int(round(4 / f / dt))) * dt  # 4 cycles; the last half holds 2 whole cycles
    amps = np.array([0.25, 0.225] * 4)
    q_d = np.array([-0.55, 0.225] * 4) + amps * np.sin(2 * np.pi * f * t)[:, None]
    q_m = q_d + offset
    swing = math.sqrt(np.mean(amps**2) / 2)
    assert rmse(q_d, q_m) == pytest.approx(abs(offset))
    assert rmse_rel(q_d, q_m) == pytest.approx(abs(offset) / swing, rel=1e-3)
    # the same offset on a box twice as wide counts half as much
    q_d2 = q_d + amps * np.sin(2 * np.pi * f * t)[:, None]
    assert rmse_rel(q_d2, q_d2 + offset) == pytest.approx(abs(offset) / (2 * swing), rel=1e-3)


def test_rmse_rel_constant_target_is_nan():
    q_d = np.ones((10, 8))
    assert math.isnan(rmse_rel(q_d, q_d + 0.1))
