"""Motor babbling and the two tasks' desired trajectories."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from g2p.body.sim import run_open_loop
from g2p.config import ConfigError, rng
from g2p.learning.babble import babble_activations, n_steps
from g2p.learning.tasks import DIAGONAL_PHASE, TASKS, Desired, cyclical, desired, p2p
from g2p.names import LEGS, QUADRUPED

# the quadruped's layout, as the tests name it
N_JOINTS = QUADRUPED.n_joints
N_MUSCLES = QUADRUPED.n_muscles

DT = 0.0025


def _babble(cfg, seed, duration=None, **kw):
    b = dict(cfg["babble"], **kw)
    n = n_steps(duration or b["duration_s"], DT)
    return babble_activations(n, N_MUSCLES, DT, b["switch_rate_hz"], rng(seed, "babble", "air"),
                              low=b["low"], high=b["high"])


# ----------------------------------------------------------------------------- babbling


def test_n_steps():
    assert n_steps(60.0, DT) == 24000
    assert n_steps(10.0, DT) == 4000
    assert n_steps(1.5, DT) == 600


def test_babble_same_seed_identical(cfg):
    np.testing.assert_array_equal(_babble(cfg, 3), _babble(cfg, 3))


def test_babble_different_seed_differs(cfg):
    a, b = _babble(cfg, 3), _babble(cfg, 4)
    assert a.shape == b.shape == (24000, N_MUSCLES)
    assert not np.allclose(a, b)
    # streams keyed by name differ too
    c = babble_activations(100, N_MUSCLES, DT, 1.0, rng(3, "babble", "floor"))
    assert not np.array_equal(c, a[:100])


def test_babble_same_seed_identical_trial(bodies, cfg):
    b = bodies["floor"]
    t1 = run_open_loop(b, _babble(cfg, 11, duration=1.5))
    t2 = run_open_loop(b, _babble(cfg, 11, duration=1.5))
    np.testing.assert_array_equal(t1.matrix(), t2.matrix())
    t3 = run_open_loop(b, _babble(cfg, 12, duration=1.5))
    assert not np.allclose(t1.q, t3.q)


@pytest.mark.parametrize("low, high", [(0.0, 1.0), (0.2, 0.6)])
def test_babble_bounds(cfg, low, high):
    a = _babble(cfg, 0, low=low, high=high)
    assert a.min() >= low and a.max() <= high
    # uniform over the range: quantiles close to the expected ones (many draws pooled)
    values = np.unique(a)
    assert len(values) > 500
    assert np.mean(values) == pytest.approx((low + high) / 2, abs=0.05 * (high - low))
    assert values.min() < low + 0.05 * (high - low) and values.max() > high - 0.05 * (high - low)


def test_babble_piecewise_constant_switch_rate(cfg):
    """About switch_rate_hz * duration redraws per muscle; constant in between."""
    a = _babble(cfg, 1)
    expected = cfg["babble"]["switch_rate_hz"] * cfg["babble"]["duration_s"]  # 60
    changes = (np.diff(a, axis=0) != 0).sum(axis=0)
    # binomial(24000, 0.0025): sd ~ 7.7 per muscle, ~27 over all 12
    assert (np.abs(changes - expected) < 5 * np.sqrt(expected)).all()
    assert abs(changes.sum() - expected * N_MUSCLES) < 5 * np.sqrt(expected * N_MUSCLES)
    # muscles switch independently: not all at the same steps
    switch_steps = [set(np.flatnonzero(np.diff(a[:, k]))) for k in range(N_MUSCLES)]
    assert len(switch_steps[0] & switch_steps[1]) < 5
    # segments are constant: number of distinct values per muscle == changes + 1
    for k in range(N_MUSCLES):
        assert len(np.unique(a[:, k])) == changes[k] + 1


def test_babble_rate_scales(cfg):
    a = _babble(cfg, 2, switch_rate_hz=5.0, duration=20.0)
    changes = (np.diff(a, axis=0) != 0).sum()
    expected = 5.0 * 20.0 * N_MUSCLES  # 1200
    assert abs(changes - expected) < 5 * np.sqrt(expected)


def test_babble_first_step_drawn_and_bad_steps():
    a = babble_activations(1, N_MUSCLES, DT, 1.0, np.random.default_rng(0))
    assert a.shape == (1, N_MUSCLES) and len(np.unique(a)) == N_MUSCLES
    with pytest.raises(ValueError):
        babble_activations(0, N_MUSCLES, DT, 1.0, np.random.default_rng(0))


# ----------------------------------------------------------------------------- cyclical


@pytest.fixture(scope="module")
def cyc(settings) -> Desired:
    return cyclical(settings.task.cyclical, DT, QUADRUPED)


def _col(leg: str, joint: int) -> int:
    return 2 * LEGS.index(leg) + joint


def test_cyclical_shape(cyc, cfg):
    n = n_steps(cfg["task"]["cyclical"]["duration_s"], DT)
    assert len(cyc) == n == 4000
    assert cyc.q.shape == cyc.dq.shape == cyc.ddq.shape == (n, N_JOINTS)


def test_cyclical_frequency(cyc, cfg):
    f = cfg["task"]["cyclical"]["frequency_hz"]
    assert f == 1.5
    for col in range(N_JOINTS):
        x = cyc.q[:, col] - cyc.q[:, col].mean()
        spec = np.abs(np.fft.rfft(x))
        freqs = np.fft.rfftfreq(len(x), DT)
        assert freqs[np.argmax(spec)] == pytest.approx(f)
        # 15 cycles in 10 s: 30 sign changes (+-1 at the edges)
        crossings = np.count_nonzero(np.diff(np.sign(x)) != 0)
        assert abs(crossings - 2 * f * cfg["task"]["cyclical"]["duration_s"]) <= 1


def _phase_at(x: np.ndarray, f: float) -> float:
    t = np.arange(len(x)) * DT
    return float(np.angle(np.sum((x - x.mean()) * np.exp(-2j * np.pi * f * t))))


def _wrap(a: float) -> float:
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_cyclical_shin_lags_thigh(cyc, cfg):
    f = cfg["task"]["cyclical"]["frequency_hz"]
    for leg in LEGS:
        lag = _phase_at(cyc.q[:, _col(leg, 0)], f) - _phase_at(cyc.q[:, _col(leg, 1)], f)
        assert _wrap(lag) == pytest.approx(np.pi / 2, abs=1e-3)
    # shin starts at its bottom at t = 0 for the RB leg (sin(-pi/2))
    lo, _ = cfg["task"]["cyclical"]["shin_range"]
    assert cyc.q[0, _col("rb", 1)] == pytest.approx(lo)


def test_cyclical_diagonal_pairs(cyc, cfg):
    q = cyc.q
    np.testing.assert_array_equal(q[:, _col("rb", 0):_col("rb", 0) + 2],
                                  q[:, _col("lf", 0):_col("lf", 0) + 2])
    np.testing.assert_array_equal(q[:, _col("rf", 0):_col("rf", 0) + 2],
                                  q[:, _col("lb", 0):_col("lb", 0) + 2])
    f = cfg["task"]["cyclical"]["frequency_hz"]
    for j in (0, 1):
        d = _wrap(_phase_at(q[:, _col("rb", j)], f) - _phase_at(q[:, _col("rf", j)], f))
        assert abs(d) == pytest.approx(np.pi, abs=1e-3)
        # half a cycle apart: mirror images about the range centre
        key = ("thigh_range", "shin_range")[j]
        mid = sum(cfg["task"]["cyclical"][key]) / 2
        np.testing.assert_allclose(q[:, _col("rb", j)] - mid, -(q[:, _col("rf", j)] - mid),
                                   atol=1e-12)
    assert DIAGONAL_PHASE["rb"] == DIAGONAL_PHASE["lf"] != DIAGONAL_PHASE["rf"]


def test_cyclical_ranges(cyc, cfg):
    c = cfg["task"]["cyclical"]
    for j, key in enumerate(("thigh_range", "shin_range")):
        lo, hi = c[key]
        x = cyc.q[:, j::2]
        assert x.min() >= lo - 1e-12 and x.max() <= hi + 1e-12
        assert x.min() == pytest.approx(lo, abs=1e-3)
        assert x.max() == pytest.approx(hi, abs=1e-3)


def test_cyclical_derivatives(cyc, cfg):
    c = cfg["task"]["cyclical"]
    w = 2 * np.pi * c["frequency_hz"]
    t = np.arange(len(cyc)) * DT
    lo, hi = c["thigh_range"]
    amp = (hi - lo) / 2
    inner = slice(2, -2)
    # RB thigh: mid + amp sin(w t)
    np.testing.assert_allclose(cyc.dq[inner, 0], (amp * w * np.cos(w * t))[inner],
                               atol=1e-3 * amp * w)
    np.testing.assert_allclose(cyc.ddq[inner, 0], (-amp * w**2 * np.sin(w * t))[inner],
                               atol=1e-2 * amp * w**2)
    # and they are the numerical derivatives of the positions
    np.testing.assert_allclose(cyc.dq[1:-1], (cyc.q[2:] - cyc.q[:-2]) / (2 * DT), atol=1e-12)
    np.testing.assert_allclose(cyc.ddq[1:-1], (cyc.dq[2:] - cyc.dq[:-2]) / (2 * DT), atol=1e-9)


def test_cyclical_uses_config(settings):
    c = replace(settings.task.cyclical, frequency_hz=0.5, duration_s=4.0)
    q = cyclical(c, DT, QUADRUPED).q
    assert len(q) == 1600
    freqs = np.fft.rfftfreq(len(q), DT)
    assert freqs[np.argmax(np.abs(np.fft.rfft(q[:, 0] - q[:, 0].mean())))] == pytest.approx(0.5)


# ----------------------------------------------------------------------------- p2p


@pytest.fixture(scope="module")
def pp(settings) -> Desired:
    return desired(settings.task.p2p, DT, rng(0, "p2p", "air"), QUADRUPED)


def _plateaus(cfg, d: Desired) -> np.ndarray:
    """The value in the middle of each hold, per joint type (thigh, shin)."""
    c = cfg["task"]["p2p"]
    hold = len(d) // c["n_targets"]
    mids = np.arange(c["n_targets"]) * hold + hold // 2
    return d.q[mids][:, :2]


def test_p2p_targets_within_range(pp, cfg):
    c = cfg["task"]["p2p"]
    for j, key in enumerate(("thigh_range", "shin_range")):
        lo, hi = c[key]
        assert pp.q[:, j::2].min() >= lo and pp.q[:, j::2].max() <= hi
    assert len(pp) == n_steps(c["duration_s"], DT)


def test_p2p_all_legs_share_trajectory(pp):
    for leg in range(1, len(LEGS)):
        np.testing.assert_array_equal(pp.q[:, 2 * leg:2 * leg + 2], pp.q[:, :2])
        np.testing.assert_array_equal(pp.dq[:, 2 * leg:2 * leg + 2], pp.dq[:, :2])


def test_p2p_plateaus(pp, cfg):
    c = cfg["task"]["p2p"]
    k = c["n_targets"]
    hold = len(pp) // k
    w = int(round(c["smoothing_s"] / DT))
    plateaus = _plateaus(cfg, pp)
    for j in range(2):
        assert len(np.unique(np.round(plateaus[:, j], 9))) == k
    # each target is held flat for the hold minus the smoothing window
    for i in range(k):
        seg = pp.q[i * hold + w:(i + 1) * hold - w, :2]
        np.testing.assert_allclose(seg, np.broadcast_to(plateaus[i], seg.shape), atol=1e-12)
    # the targets are the ones drawn from the rng, thigh then shin
    g = rng(0, "p2p", "air")
    th = g.uniform(*c["thigh_range"], size=k)
    sh = g.uniform(*c["shin_range"], size=k)
    np.testing.assert_allclose(plateaus, np.column_stack([th, sh]), atol=1e-12)


def test_p2p_smoothing_limits_velocity(pp, cfg):
    c = cfg["task"]["p2p"]
    span = np.ptp([c["thigh_range"], c["shin_range"]], axis=1).max()
    # a step over the window is at most span / smoothing_s fast
    assert np.abs(pp.dq).max() <= span / c["smoothing_s"] * 1.01
    np.testing.assert_allclose(pp.dq[1:-1], (pp.q[2:] - pp.q[:-2]) / (2 * DT), atol=1e-12)
    np.testing.assert_allclose(pp.ddq[1:-1], (pp.dq[2:] - pp.dq[:-2]) / (2 * DT), atol=1e-6)


def test_p2p_seeded(settings, pp):
    again = desired(settings.task.p2p, DT, rng(0, "p2p", "air"), QUADRUPED)
    np.testing.assert_array_equal(again.q, pp.q)
    other = desired(settings.task.p2p, DT, rng(1, "p2p", "air"), QUADRUPED)
    assert not np.allclose(other.q, pp.q)


def test_p2p_without_smoothing_is_steps(settings):
    c = replace(settings.task.p2p, smoothing_s=0.0, n_targets=4, duration_s=1.0)
    d = p2p(c, DT, np.random.default_rng(0), QUADRUPED)
    assert len(np.unique(d.q[:, 0])) == 4
    assert len(d) == 400


def test_desired_dispatch(settings, cyc):
    d = desired(settings.task["cyclical"], DT, None, QUADRUPED)
    np.testing.assert_array_equal(d.q, cyc.q)
    assert TASKS == ("cyclical", "p2p")


def test_unknown_task_raises(settings):
    with pytest.raises(ConfigError) as err:
        settings.task["walk"]
    for name in ("walk", "cyclical", "p2p"):
        assert name in str(err.value)
    with pytest.raises(ValueError, match="unknown task"):
        desired("walk", DT, None, QUADRUPED)


def test_p2p_without_rng_raises(settings):
    with pytest.raises(ValueError, match="rng"):
        desired(settings.task.p2p, DT, None, QUADRUPED)
