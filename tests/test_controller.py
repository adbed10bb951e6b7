"""Tests of the closed-loop affine controller against the plain step-by-step reference."""

from __future__ import annotations

import numpy as np
import pytest

from g2p.learning.controller import AffineController, reference_controls
from g2p.names import N_LEGS, QUADRUPED

# the quadruped's layout, as the tests name it
INPUT_COLS = QUADRUPED.input_cols
N_JOINTS = QUADRUPED.n_joints
N_MUSCLES = QUADRUPED.n_muscles

DT = 0.005
GAINS = (3.0, 0.7, 0.02)
COMBOS = [(fb, tac) for fb in (False, True) for tac in (False, True)]


def trial(n_steps: int = 300, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "W": rng.normal(size=(N_MUSCLES, len(INPUT_COLS))),
        "b": rng.normal(size=N_MUSCLES),
        "q_des": rng.normal(size=(n_steps, N_JOINTS)),
        "dq_des": rng.normal(size=(n_steps, N_JOINTS)),
        "ddq_des": rng.normal(size=(n_steps, N_JOINTS)),
        "q_meas": rng.normal(size=(n_steps, N_JOINTS)),
        "touch_meas": rng.uniform(0, 5, size=(n_steps, N_LEGS)),
    }


def make(d: dict, feedback: bool, tactile: bool, gains=GAINS) -> AffineController:
    return AffineController(d["W"], d["b"], d["q_des"], d["dq_des"], d["ddq_des"], DT,
                            feedback=feedback, gains=gains, tactile=tactile)


def run(ctrl: AffineController, d: dict, on_step=None) -> np.ndarray:
    """Drive the controller like the simulator: measurement buffers overwritten every step
    (so a kept view would see the new reading), controls written into one buffer."""
    qpos, sensor, ctrl_buf = np.zeros(N_JOINTS), np.zeros(N_LEGS), np.zeros(N_MUSCLES)
    acts = np.empty((len(d["q_des"]), N_MUSCLES))
    for t in range(len(acts)):
        qpos[:] = d["q_meas"][t]
        sensor[:] = d["touch_meas"][t]
        ctrl.step(t, qpos, sensor, ctrl_buf)
        acts[t] = ctrl_buf
        if on_step is not None:
            on_step(t, ctrl)
    return acts


def reference(d: dict, feedback: bool, tactile: bool, gains=GAINS) -> np.ndarray:
    return reference_controls(d["W"], d["b"], d["q_des"], d["dq_des"], d["ddq_des"],
                              d["q_meas"], d["touch_meas"], DT, feedback, gains, tactile)


@pytest.mark.parametrize("feedback,tactile", COMBOS)
def test_matches_reference(feedback, tactile):
    d = trial()
    np.testing.assert_allclose(run(make(d, feedback, tactile), d),
                               reference(d, feedback, tactile), rtol=1e-10, atol=1e-10)


def test_reference_is_the_affine_map_of_the_net_input():
    """Without feedback and touch, the controls are exactly the map of the desired state."""
    d = trial(20)
    x = np.hstack([d["q_des"], d["dq_des"], d["ddq_des"], np.zeros((20, N_LEGS))])
    np.testing.assert_allclose(reference(d, False, False), x @ d["W"].T + d["b"], rtol=1e-12)


def test_feedback_changes_commanded_velocity_by_pid_terms():
    d = trial(50, seed=1)
    kp, ki, kd = GAINS
    state = {"integral": np.zeros(N_JOINTS), "e_prev": np.zeros(N_JOINTS)}

    def check(t: int, ctrl: AffineController) -> None:
        e = d["q_des"][t] - d["q_meas"][t]
        state["integral"] = state["integral"] + e * DT
        pid = kp * e + ki * state["integral"] + kd * (e - state["e_prev"]) / DT
        state["e_prev"] = e
        np.testing.assert_allclose(ctrl.commanded_velocity() - d["dq_des"][t], pid,
                                   rtol=1e-10, atol=1e-12)

    run(make(d, True, True), d, on_step=check)

    def no_feedback(t: int, ctrl: AffineController) -> None:
        np.testing.assert_array_equal(ctrl.commanded_velocity(), d["dq_des"][t])

    run(make(d, False, True), d, on_step=no_feedback)


def test_first_step_uses_zero_previous_error():
    """At step 0: I = e dt and the derivative term is Kd e / dt (e_prev = 0)."""
    d = trial(1, seed=2)
    ctrl = make(d, True, False)
    run(ctrl, d)
    e = d["q_des"][0] - d["q_meas"][0]
    kp, ki, kd = GAINS
    np.testing.assert_allclose(ctrl.commanded_velocity(),
                               d["dq_des"][0] + kp * e + ki * e * DT + kd * e / DT, rtol=1e-12)


def test_commanded_velocity_before_any_step_raises():
    with pytest.raises(RuntimeError, match="step"):
        make(trial(3), True, False).commanded_velocity()


def test_only_gains_matter_when_feedback_on():
    d = trial(30, seed=3)
    np.testing.assert_allclose(run(make(d, True, False, gains=(0.0, 0.0, 0.0)), d),
                               run(make(d, False, False), d), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("feedback", [False, True])
def test_touch_input_is_previous_reading(feedback):
    d = trial(40, seed=4)
    base = run(make(d, feedback, True), d)
    t0 = 17
    d2 = {**d, "touch_meas": d["touch_meas"].copy()}
    d2["touch_meas"][t0] += 1.0
    changed = run(make(d2, feedback, True), d2)
    # A reading at t0 first affects the controls of step t0 + 1, and only those.
    np.testing.assert_array_equal(changed[: t0 + 1], base[: t0 + 1])
    wt = d["W"][:, 24:28]
    np.testing.assert_allclose(changed[t0 + 1] - base[t0 + 1], wt.sum(axis=1), rtol=1e-10)
    np.testing.assert_array_equal(changed[t0 + 2 :], base[t0 + 2 :])
    # At step 0 the touch input is zero: same controls as with touch disabled.
    no_touch = run(make(d, feedback, False), d)
    np.testing.assert_allclose(base[0], no_touch[0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(base[1], no_touch[1])


def test_tactile_off_ignores_touch():
    d = trial(20, seed=5)
    d2 = {**d, "touch_meas": d["touch_meas"] * 10}
    np.testing.assert_array_equal(run(make(d, True, False), d), run(make(d2, True, False), d2))


@pytest.mark.parametrize("feedback,tactile", COMBOS)
def test_each_activation_is_summed_in_input_order(feedback, tactile):
    """The compiled arithmetic is plain IEEE double, left to right: the same bits on every
    machine (no BLAS kernel, no fused multiply-add). Python's floats do the same sums."""
    d = trial(40, seed=8)
    ctrl = make(d, feedback, tactile)
    got = run(ctrl, d)
    z = [0.0] * len(ctrl.state)
    nj, n_err = N_JOINTS, 3 * N_JOINTS if feedback else 0
    want = np.empty_like(got)
    for t in range(len(got)):
        if feedback:
            cur = nj + nj * (t & 1)
            for j in range(nj):
                e = float(d["q_des"][t, j]) - float(d["q_meas"][t, j])
                z[cur + j] = e
                z[j] = z[j] + e
        mat = ctrl.matrices[t & 1].tolist()
        for i in range(N_MUSCLES):
            acc = 0.0
            for j in range(len(z)):
                acc += mat[i][j] * z[j]
            want[t, i] = acc + float(ctrl.feedforward[t, i]) if z else ctrl.feedforward[t, i]
        if tactile:
            z[n_err:] = [float(x) for x in d["touch_meas"][t]]
    np.testing.assert_array_equal(got, want)


def test_writes_into_given_buffer_and_rejects_bad_shapes():
    d = trial(5)
    ctrl = make(d, True, True)
    out = np.zeros(N_MUSCLES)
    ctrl.step(0, d["q_meas"][0], d["touch_meas"][0], out)
    np.testing.assert_allclose(out, reference(d, True, True)[0], rtol=1e-12)
    with pytest.raises(ValueError, match="W"):
        AffineController(d["W"][:, :24], d["b"], d["q_des"], d["dq_des"], d["ddq_des"], DT,
                         feedback=True, gains=GAINS, tactile=True)
    with pytest.raises(ValueError, match="dq_des"):
        AffineController(d["W"], d["b"], d["q_des"], d["dq_des"][:3], d["ddq_des"], DT,
                         feedback=True, gains=GAINS, tactile=True)
    with pytest.raises(ValueError, match="dt"):
        AffineController(d["W"], d["b"], d["q_des"], d["dq_des"], d["ddq_des"], 0.0,
                         feedback=True, gains=GAINS, tactile=True)
