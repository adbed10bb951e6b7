"""Trials: touch physics, recording layout, closed vs open loop, divergence detection."""

from __future__ import annotations

import copy
import re

import mujoco
import numpy as np
import polars as pl
import pytest

from g2p import settings as settings_mod
from g2p.body.quadruped import build
from g2p.body.sim import SimulationError, Trial, hold_postures, run_closed_loop, run_open_loop
from g2p.body.trial import read_trial, write_trial
from g2p.io import read_meta
from g2p.learning.babble import babble_activations, n_steps
from g2p.learning.closed_loop import run_affine
from g2p.names import JOINTS, LEGS, N_LEGS, QUADRUPED

# the quadruped's layout, as the tests name it
N_JOINTS = QUADRUPED.n_joints
N_MUSCLES = QUADRUPED.n_muscles
TRIAL_COLS = QUADRUPED.trial_cols


def _babble(body, seconds: float, seed: int = 0, rate: float = 1.0) -> np.ndarray:
    return babble_activations(n_steps(seconds, body.dt), N_MUSCLES, body.dt, rate,
                              np.random.default_rng(seed))


@pytest.fixture(scope="module")
def floor_babble(bodies):
    b = bodies["floor"]
    act = _babble(b, 2.0, seed=3, rate=2.0)
    return act, run_open_loop(b, act)


def test_air_feet_never_touch(bodies):
    b = bodies["air"]
    trial = run_open_loop(b, _babble(b, 10.0, rate=2.0))
    assert (trial.touch == 0).all()
    assert (trial.torso_z == 0).all()  # root fixed
    assert np.ptp(trial.q, axis=0).min() > 0.05  # the legs did move


def test_floor_supports_weight(bodies, cfg):
    """Constant activation 0.5 for 4 s: the feet carry the body's weight (within 10 %)."""
    b = bodies["floor"]
    n = n_steps(4.0, b.dt)
    trial = run_open_loop(b, np.full((n, N_MUSCLES), 0.5))
    last = trial.touch[-n_steps(1.0, b.dt):].sum(axis=1)
    weight = b.mass_kg * cfg["body"]["gravity"]
    assert abs(last.mean() - weight) < 0.1 * weight
    assert (trial.touch >= 0).all()
    assert trial.touch[0].sum() == 0  # starts just above the floor
    # the torso has come down from its start and rests above the ground
    assert 0 < trial.torso_z[-1] < b.start_height


def test_floor_babbling_touches(floor_babble):
    _, trial = floor_babble
    assert (trial.touch.max(axis=0) > 0).all()  # every foot touched at some point


def test_trial_layout(floor_babble, bodies):
    act, trial = floor_babble
    n = len(act)
    assert isinstance(trial, Trial) and len(trial) == n
    cols = trial.columns()
    assert tuple(cols) == TRIAL_COLS
    assert all(v.shape == (n,) for v in cols.values())
    assert trial.matrix().shape == (n, len(TRIAL_COLS))
    assert trial.matrix().dtype == np.float64
    assert trial.q.shape == trial.dq.shape == trial.ddq.shape == (n, N_JOINTS)
    assert trial.touch.shape == (n, N_LEGS) and trial.act.shape == (n, N_MUSCLES)
    assert trial.torso_z.shape == (n,)
    np.testing.assert_allclose(trial.time, np.arange(n) * bodies["floor"].dt)
    np.testing.assert_array_equal(trial.act, act)
    np.testing.assert_array_equal(cols["q_rb_thigh"], trial.q[:, 0])
    np.testing.assert_array_equal(cols["dq_lf_shin"], trial.dq[:, 7])
    np.testing.assert_array_equal(cols["touch_lb"], trial.touch[:, 2])
    np.testing.assert_array_equal(cols["act_rf_0"], trial.act[:, 3])
    assert np.isfinite(trial.matrix()).all()


def test_first_row_is_initial_state(floor_babble, bodies):
    _, trial = floor_babble
    b = bodies["floor"]
    d = mujoco.MjData(b.model)
    np.testing.assert_array_equal(trial.q[0], d.qpos[b.qpos_start:b.qpos_start + N_JOINTS])
    np.testing.assert_array_equal(trial.dq[0], 0.0)
    assert trial.torso_z[0] == pytest.approx(b.start_height)


def test_ddq_is_forward_difference(floor_babble, bodies):
    _, trial = floor_babble
    dt = bodies["floor"].dt
    np.testing.assert_allclose(trial.ddq[:-1], np.diff(trial.dq, axis=0) / dt, rtol=1e-9,
                               atol=1e-9)
    assert np.abs(trial.ddq).max() > 0


def test_open_loop_matches_manual_stepping(bodies):
    """The rollout equals stepping a fresh MjData by hand (state before each step)."""
    b = bodies["light"]
    act = _babble(b, 0.5, seed=5, rate=4.0)
    trial = run_open_loop(b, act)
    m = b.model
    d = mujoco.MjData(m)
    qs = b.qpos_start
    assert trial.qpos.shape == (len(act), m.nq) and m.nq == N_JOINTS + 4  # root on the floor
    for t, row in enumerate(act):
        np.testing.assert_allclose(trial.q[t], d.qpos[qs:qs + N_JOINTS], atol=1e-12)
        np.testing.assert_allclose(trial.qpos[t], d.qpos, atol=1e-12)
        np.testing.assert_allclose(trial.dq[t], d.qvel[qs:qs + N_JOINTS], atol=1e-12)
        d.ctrl[:] = row
        mujoco.mj_step(m, d)
        np.testing.assert_allclose(trial.touch[t], d.sensordata[:N_LEGS], atol=1e-9)


def test_open_loop_rejects_bad_shape(bodies):
    with pytest.raises(ValueError, match="12"):
        run_open_loop(bodies["air"], np.zeros((10, 11)))
    with pytest.raises(ValueError):
        run_open_loop(bodies["air"], np.zeros(12))


@pytest.mark.parametrize("case", ["air", "heavy"])
def test_closed_loop_equals_open_loop(bodies, case):
    b = bodies[case]
    act = _babble(b, 1.5, seed=7, rate=3.0)

    def controller(t, q, touch_prev, ctrl_out):
        ctrl_out[:] = act[t]

    closed = run_closed_loop(b, controller, len(act))
    opened = run_open_loop(b, act)
    for name in ("time", "q", "dq", "ddq", "touch", "act", "torso_z", "qpos"):
        np.testing.assert_allclose(getattr(closed, name), getattr(opened, name), atol=1e-9,
                                   rtol=0, err_msg=name)


def test_closed_loop_controller_sees_previous_touch(bodies):
    b = bodies["floor"]
    n = n_steps(1.0, b.dt)
    seen_touch, seen_q, seen_t = [], [], []

    def controller(t, q, touch_prev, ctrl_out):
        seen_t.append(t)
        seen_q.append(np.array(q))
        seen_touch.append(np.array(touch_prev))
        ctrl_out[:] = 0.5

    trial = run_closed_loop(b, controller, n)
    seen_touch = np.array(seen_touch)
    assert seen_t == list(range(n))
    np.testing.assert_array_equal(seen_touch[0], 0.0)
    np.testing.assert_array_equal(seen_touch[1:], trial.touch[:-1])
    np.testing.assert_array_equal(np.array(seen_q), trial.q)  # the current state's angles
    assert trial.touch.sum() > 0  # so the check above is not trivially on zeros


def test_closed_loop_records_clipped_activations(bodies):
    b = bodies["air"]

    def controller(t, q, touch_prev, ctrl_out):
        ctrl_out[:] = 2.0 if t % 2 else -1.0

    trial = run_closed_loop(b, controller, 20)
    np.testing.assert_array_equal(trial.act[0::2], 0.0)
    np.testing.assert_array_equal(trial.act[1::2], 1.0)


def test_hold_postures_matches_open_loop(bodies):
    b = bodies["floor"]
    acts = np.random.default_rng(2).uniform(0, 1, size=(3, N_MUSCLES))
    k = n_steps(0.5, b.dt)
    q, z = hold_postures(b, acts, k)
    assert q.shape == (3, N_JOINTS) and z.shape == (3,)
    for i in range(3):
        # the state after k steps = the state before step k of a (k + 1)-step trial
        trial = run_open_loop(b, np.tile(acts[i], (k + 1, 1)))
        np.testing.assert_allclose(q[i], trial.q[-1], atol=1e-9)
        assert z[i] == pytest.approx(trial.torso_z[-1], abs=1e-9)


def _diverging_body(cfg: dict, **muscle) -> object:
    c = copy.deepcopy(cfg)
    c["body"]["muscle"].update(muscle)
    s = settings_mod.from_config(c)
    return build(s.body, s.case("floor"))


def _assert_divergence_message(err: SimulationError, n: int) -> None:
    msg = str(err)
    assert "'floor'" in msg
    found = re.search(r"step (\d+)", msg)
    assert found, msg
    assert 0 <= int(found.group(1)) < n


def test_divergence_raises_open_loop(cfg):
    b = _diverging_body(cfg, gear=1e6, force=1e8)
    n = 200
    with pytest.raises(SimulationError) as err:
        run_open_loop(b, np.ones((n, N_MUSCLES)))
    _assert_divergence_message(err.value, n)


def test_divergence_raises_closed_loop(cfg):
    b = _diverging_body(cfg, gear=1e6, force=1e8)

    def controller(t, q, touch_prev, ctrl_out):
        ctrl_out[:] = 1.0

    with pytest.raises(SimulationError) as err:
        run_closed_loop(b, controller, 200)
    _assert_divergence_message(err.value, 200)


def test_divergence_large_timestep(cfg):
    c = copy.deepcopy(cfg)
    c["body"]["timestep"] = 0.5
    s = settings_mod.from_config(c)
    b = build(s.body, s.case("floor"))
    with pytest.raises(SimulationError, match=r"case 'floor'.*step \d+"):
        run_open_loop(b, np.full((50, N_MUSCLES), 0.5))


def test_divergence_in_hold_postures(cfg):
    b = _diverging_body(cfg, gear=1e6, force=1e8)
    with pytest.raises(SimulationError, match="step"):
        hold_postures(b, np.ones((2, N_MUSCLES)), 100)


@pytest.mark.parametrize("case", ["air", "floor"])
def test_qpos_joints_name_every_index(bodies, case):
    b = bodies[case]
    names = b.qpos_joints
    m = b.model
    assert len(names) == m.nq
    for j in range(m.njnt):  # every joint here has one coordinate: its own name at its index
        assert names[m.jnt_qposadr[j]] == m.joint(j).name
    legs = [f"{leg}_{j}" for leg in LEGS for j in JOINTS]
    assert list(names[b.qpos_legs]) == legs
    assert (case == "air") == (names == tuple(legs))


def test_trial_file_carries_qpos_and_joint_names(floor_babble, bodies, tmp_path):
    """The record stores each qpos coordinate once: the legs as q_*, the root as qpos_<joint>."""
    _, trial = floor_babble
    write_trial(trial, tmp_path / "t.parquet", {"seed": 3}, "floor")
    df = pl.read_parquet(tmp_path / "t.parquet")
    names = bodies["floor"].qpos_joints
    assert [c for c in df.columns if c.startswith("qpos_")] == [
        "qpos_rootx", "qpos_rootz", "qpos_root_pitch", "qpos_root_roll"]
    assert all(df[c].dtype == pl.Float32 for c in df.columns if c.startswith("qpos_"))
    k = names.index("root_pitch")
    np.testing.assert_array_equal(df["qpos_root_pitch"].to_numpy(),
                                  trial.qpos[:, k].astype(np.float32))
    meta = read_meta(tmp_path / "t.parquet")
    assert meta["qpos_joints"] == {"floor": list(names)}
    back = read_trial(tmp_path / "t.parquet", QUADRUPED)
    assert back.qpos_joints == names
    np.testing.assert_array_equal(back.qpos, trial.qpos.astype(np.float32))


def _affine(b, n: int, feedback: bool, tactile: bool):
    from g2p.learning.controller import AffineController

    rng = np.random.default_rng(11)
    t = np.arange(n)[:, None] * b.dt
    q_des = 0.3 * np.sin(2 * np.pi * t + np.arange(N_JOINTS))
    dq_des = 0.6 * np.pi * np.cos(2 * np.pi * t + np.arange(N_JOINTS))
    ddq_des = -1.2 * np.pi**2 * q_des
    W = rng.normal(0, 0.05, size=(N_MUSCLES, 28))
    return AffineController(W, np.full(N_MUSCLES, 0.4), q_des, dq_des, ddq_des, b.dt,
                            feedback, (2.0, 0.5, 0.01), tactile)


@pytest.mark.parametrize("feedback,tactile", [(False, True), (True, False), (True, True)])
def test_compiled_closed_loop_is_the_python_loop_bit_for_bit(bodies, feedback, tactile):
    b = bodies["floor"]
    n = n_steps(1.5, b.dt)
    compiled, python = _affine(b, n, feedback, tactile), _affine(b, n, feedback, tactile)
    fast = run_affine(b, compiled, n)
    slow = run_closed_loop(b, python.step, n)
    for name in ("time", "q", "dq", "ddq", "touch", "act", "torso_z", "qpos"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.touch.sum() > 0 and np.ptp(fast.act) > 0.1  # contacts and varied controls
    assert compiled.steps_taken == python.steps_taken == n
    np.testing.assert_array_equal(compiled.state, python.state)
    if feedback:
        np.testing.assert_array_equal(compiled.commanded_velocity(),
                                      python.commanded_velocity())


def test_compiled_closed_loop_wants_a_fresh_controller_and_enough_trajectory(bodies):
    b = bodies["air"]
    ctl = _affine(b, 10, True, True)
    with pytest.raises(ValueError, match="12 steps but the trajectory has 10"):
        run_affine(b, ctl, 12)
    run_affine(b, ctl, 10)
    with pytest.raises(ValueError, match="taken no step"):
        run_affine(b, ctl, 10)


def test_compiled_closed_loop_reports_divergence(cfg):
    b = _diverging_body(cfg, gear=1e6, force=1e8)
    ctl = _affine(b, 200, True, True)
    ctl.feedforward[:] = 1.0
    with pytest.raises(SimulationError) as err:
        run_affine(b, ctl, 200)
    _assert_divergence_message(err.value, 200)
