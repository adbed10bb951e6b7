"""The simulator: trials of a body, open loop (an activation array) or closed loop.

A trial starts from the model's initial state (a fresh ``MjData``). Per step it records the
state before the step (the controlled joints' angles and velocities, and the full generalized
position ``qpos``, root included, to replay the trial), the touch of each limb sensed at that
state, the activations applied during the step, and the joint accelerations that step
produced, ``(dq[t+1] - dq[t]) / dt`` (the integrator's own acceleration), so that every row is
one (kinematics -> activations) sample for the inverse map.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np
from mujoco import rollout

from g2p.body.model import Body
from g2p.body.trial import Trial

__all__ = ["ClosedLoop", "DivergedError", "SimulationError", "Trial", "hold_postures",
           "initial_state", "run_closed_loop", "run_open_loop"]

_STATE = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
             | mujoco.mjtState.mjSTATE_QVEL | mujoco.mjtState.mjSTATE_ACT)


_STATE_CTRL = _STATE | int(mujoco.mjtState.mjSTATE_CTRL)  # ctrl is stored last


class SimulationError(RuntimeError):
    """The simulation diverged (NaN, or a MuJoCo warning such as bad accelerations)."""


class DivergedError(RuntimeError):
    """A trial of the learning loop diverged; the run stops and nothing is recorded."""


def initial_state(body: Body) -> np.ndarray:
    d = mujoco.MjData(body.model)
    s = np.empty(mujoco.mj_stateSize(body.model, _STATE))
    mujoco.mj_getState(body.model, d, s, _STATE)
    return s


def _check(body: Body, time: np.ndarray, values: np.ndarray, what: str) -> None:
    """Raise if a trial diverged: NaN anywhere, or MuJoCo reset the state after a warning."""
    dt = body.dt
    expected = (np.arange(len(time)) + 1) * dt
    bad = ~np.isfinite(values).all(axis=1) | (np.abs(time - expected) > dt / 2)
    if bad.any():
        step = int(np.argmax(bad))
        raise SimulationError(
            f"simulation of case {body.case!r} diverged at step {step} "
            f"(t = {step * dt:.4f} s) during {what}: non-finite state or MuJoCo warning "
            "(bad accelerations; try a smaller time step or check the body parameters)")


def _split(body: Body, s0: np.ndarray, states: np.ndarray, sens: np.ndarray,
           act: np.ndarray) -> Trial:
    """Trial arrays from rollout-style states *after* each step and sensors *at* each step."""
    allst = np.vstack([s0[None], states])  # state before step t is allst[t]
    q = body.leg_angles(allst[:-1])
    qpos = body.qpos(allst[:-1])
    dq_all = body.leg_velocities(allst)
    dq = dq_all[:-1]
    ddq = np.diff(dq_all, axis=0) / body.dt
    torso_z = body.torso_height(allst[:-1])
    n = len(act)
    return Trial(time=np.arange(n) * body.dt, q=q.copy(), dq=dq.copy(), ddq=ddq,
                 touch=sens[:, :body.layout.n_touch].copy(), act=np.asarray(act, float).copy(),
                 torso_z=np.asarray(torso_z).copy(), qpos=qpos.copy(),
                 qpos_joints=body.qpos_joints, layout=body.layout)


def run_open_loop(body: Body, act: np.ndarray, what: str = "open-loop trial") -> Trial:
    """Apply an activation array (T, muscles) from the initial state; the loop runs in C.

    The trial records the activations as given (babbling draws them inside the muscles'
    control range)."""
    act = np.ascontiguousarray(act, dtype=np.float64)
    nu = body.layout.n_muscles
    if act.ndim != 2 or act.shape[1] != nu:
        raise ValueError(f"activations must have shape (T, {nu}), got {act.shape}")
    s0 = initial_state(body)
    d = mujoco.MjData(body.model)
    states, sens = rollout.rollout(body.model, d, s0[None], act[None], control_spec=int(
        mujoco.mjtState.mjSTATE_CTRL), skip_checks=False)
    states, sens = states[0], sens[0]
    _check(body, states[:, 0], states, what)
    return _split(body, s0, states, sens, act)


def hold_postures(body: Body, act: np.ndarray, n_steps: int, threads: int = 1) -> tuple[
        np.ndarray, np.ndarray]:
    """Hold each activation vector (K, muscles) for ``n_steps`` from the initial state.

    Returns the settled joint angles (K, joints) and torso heights (K,) at the last step.
    All K trials run as one batched rollout in C.
    """
    s0 = initial_state(body)
    k = len(act)
    ctrl = np.repeat(np.asarray(act, float)[:, None, :], n_steps, axis=1)
    datas = [mujoco.MjData(body.model) for _ in range(threads)]
    states, _ = rollout.rollout(body.model, datas, np.tile(s0, (k, 1)), ctrl,
                                control_spec=int(mujoco.mjtState.mjSTATE_CTRL))
    last = states[:, -1]
    for i in range(k):
        _check(body, states[i, :, 0], states[i], f"posture hold {i}")
    return body.leg_angles(last), body.torso_height(last)


Controller = Callable[[int, np.ndarray, np.ndarray, np.ndarray], None]


def run_closed_loop(body: Body, controller: Controller, n_steps: int,
                    what: str = "closed-loop trial") -> Trial:
    """Run ``n_steps`` calling ``controller(t, q, touch_prev, ctrl_out)`` once per step.

    ``q`` is a view of the controlled joint angles, ``touch_prev`` the touch sensed at the
    previous step (zeros at the first), ``ctrl_out`` MuJoCo's control vector to write.
    Per step the loop does one controller call, one ``mj_step``, one touch copy and one
    ``mj_getState`` (state and applied controls into a preallocated row).
    """
    loop = ClosedLoop.start(body, n_steps)
    m, d, q, touch, ctrl, states, sens = (loop.model, loop.data, loop.q, loop.touch,
                                          loop.data.ctrl, loop.states, loop.sens)
    step, get_state = mujoco.mj_step, mujoco.mj_getState
    for t in range(n_steps):
        controller(t, q, touch, ctrl)
        step(m, d)
        sens[t] = touch
        get_state(m, d, states[t], _STATE_CTRL)  # state after the step, and the ctrl applied
    return loop.trial(what)


@dataclass
class ClosedLoop:
    """A closed-loop trial's simulator and record buffers, for a loop written elsewhere
    (``run_closed_loop``'s, or the compiled one of ``g2p.learning.closed_loop``) to fill: row t of
    ``states`` the state after step t with the controls applied (``_STATE_CTRL``, from
    ``mj_getState``), row t of ``sens`` the touch MuJoCo computed during step t (at the
    state before it). ``q`` and ``touch`` are views into ``data``."""

    spec: ClassVar[int] = _STATE_CTRL
    body: Body
    model: mujoco.MjModel
    data: mujoco.MjData
    q: np.ndarray
    touch: np.ndarray
    states: np.ndarray
    sens: np.ndarray
    s0: np.ndarray

    @classmethod
    def start(cls, body: Body, n_steps: int) -> ClosedLoop:
        m = body.model
        d = mujoco.MjData(m)
        return cls(body, m, d, d.qpos[body.qpos_legs],
                   d.sensordata[body.touch],  # after mj_step: sensed at the state before it
                   np.empty((n_steps, mujoco.mj_stateSize(m, _STATE_CTRL))),
                   np.empty((n_steps, body.layout.n_touch)), initial_state(body))

    def trial(self, what: str, raw_act: bool = False) -> Trial:
        """The filled record as a trial; raises ``SimulationError`` if it diverged.

        Its activations are what MuJoCo applied (the controls clipped to each muscle's control
        range, [0, 1] on the quadruped, as the actuators are ctrllimited), or with ``raw_act``
        the controls as the controller wrote them (the authors' code trains on those)."""
        nu = self.model.nu
        lo, hi = self.body.ctrl_range
        acts = self.states[:, -nu:].copy() if raw_act else np.clip(self.states[:, -nu:], lo, hi)
        states = self.states[:, :-nu]
        _check(self.body, states[:, 0], states, what)
        return _split(self.body, self.s0, states, self.sens, acts)
