"""Closed-loop controller for the simulation loop: the affine inverse map plus feedback.

The inverse map is affine (``g2p.learning.net.to_affine``): act = W @ x + b over the input
vector x = [q, dq, ddq, touch] in the body's ``Layout.input_cols`` order; the sizes (joints,
touch readings, muscles) are read off W and the desired trajectory. The net is fed the desired
positions and accelerations, and a velocity that, with position-error feedback on, is

    v[t] = v_des[t] + Kp e[t] + Ki I[t] + Kd (e[t] - e[t-1]) / dt,
    e[t] = q_des[t] - q_meas[t],   I[t] = I[t-1] + e[t] dt   (rectangle rule, I[-1] = 0),

with e[-1] = 0: at step 0 the derivative term is Kd e[0] / dt and I[0] = e[0] dt. With
tactile input on, the touch fed to the net at step t is the reading of step t-1 (zeros at
step 0), since the current step's contacts are not known before its controls are applied.

Because the map is affine, the whole desired-trajectory part is precomputed for the trial
(ff[t] = W @ [q_des, v_des, ddq_des, 0] + b) and each step adds a fixed matrix times a small
state vector: ``affine_controls``, compiled by numba, which the compiled trial loop
(``g2p.learning.closed_loop``) calls too, so a trial is the same bits from either loop. Each
activation
is its dot product summed in input order in plain IEEE double arithmetic (no fused
multiply-add, no reassociation): the same bits on every machine, where numpy's ``dot`` went to
the BLAS library, whose summation order depends on the processor.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from numba import njit

from g2p import io


def _as_matrix(name: str, a: np.ndarray, shape: tuple[int | None, int]) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, a.shape, strict=True)
    ):
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def check_trajectory(q_des: np.ndarray, dq_des: np.ndarray, ddq_des: np.ndarray, dt: float,
                     gains: tuple[float, float, float]) -> tuple[np.ndarray, ...]:
    """The desired trajectory (T, joints) x 3, the step and the feedback gains every
    controller takes (this one's and ``g2p.learning.nonlinear``'s), checked; the arrays as
    float64."""
    q_des = _as_matrix("q_des", q_des, (None, None))
    n_joints = q_des.shape[1]
    dq_des = _as_matrix("dq_des", dq_des, (q_des.shape[0], n_joints))
    ddq_des = _as_matrix("ddq_des", ddq_des, (q_des.shape[0], n_joints))
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    if len(gains) != 3 or not all(np.isfinite(g) for g in gains):
        raise ValueError(f"gains must be three finite numbers (kp, ki, kd), got {gains!r}")
    return q_des, dq_des, ddq_des


def _check_inputs(
    W: np.ndarray,
    b: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    ddq_des: np.ndarray,
    dt: float,
    gains: tuple[float, float, float],
) -> tuple[np.ndarray, ...]:
    q_des, dq_des, ddq_des = check_trajectory(q_des, dq_des, ddq_des, dt, gains)
    n_joints = q_des.shape[1]
    W = _as_matrix("W", W, (None, None))
    if W.shape[1] < 3 * n_joints:
        raise ValueError(f"W must have at least 3 x {n_joints} input columns (q, dq, ddq of "
                         f"{n_joints} joints), got {W.shape}")
    b = _as_matrix("b", b, (W.shape[0],))
    return W, b, q_des, dq_des, ddq_des


@njit(cache=True, nogil=True)
def affine_controls(k, t, q, touch, out, feedforward, q_des, mat_even, mat_odd, z,
                    feedback, tactile):  # pragma: no cover - compiled
    """The activations of step ``k`` (trajectory row ``t``) into ``out``; updates ``z``.

    ``z`` = [S, e_a, e_b, touch_prev] as ``AffineController`` lays it out (the error blocks
    only with feedback, the touch block only with tactile input), ``mat_even``/``mat_odd``
    its matrices for even and odd steps, ``touch`` the reading to keep for the next step.
    """
    nj = q_des.shape[1]
    n_err = 3 * nj if feedback else 0
    if feedback:
        cur = nj + nj * (k & 1)
        for j in range(nj):
            e = q_des[t, j] - q[j]
            z[cur + j] = e
            z[j] = z[j] + e
    if feedback or tactile:
        mat = mat_even if (k & 1) == 0 else mat_odd
        for i in range(out.shape[0]):
            acc = 0.0
            for j in range(z.shape[0]):
                acc += mat[i, j] * z[j]
            out[i] = acc + feedforward[t, i]
    else:
        for i in range(out.shape[0]):
            out[i] = feedforward[t, i]
    if tactile:
        for j in range(touch.shape[0]):
            z[n_err + j] = touch[j]


class AffineController:
    """Per-trial controller; ``step`` writes the activations for step t into ``out``.

    Internally the state vector is z = [S, e_a, e_b, touch_prev] where S = I / dt is the
    running sum of errors (dt is folded into the matrix) and the error slots e_a, e_b
    alternate between "current" and "previous" error on even and odd steps, with one
    precomputed matrix per parity. So per step, with feedback and tactile on, there is no
    copying of the error at all: subtract, add, one matrix-vector product, add, keep the
    touch reading. Feedback off leaves only the touch block (or nothing: act = ff[t]).
    Activations are not clipped; the simulator clips them to [0, 1].
    ``g2p.learning.closed_loop.run_affine`` runs a whole trial of it compiled, the same bits as
    ``step`` in ``g2p.body.sim.run_closed_loop``.
    """

    def __init__(
        self,
        W: np.ndarray,
        b: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        dt: float,
        feedback: bool,
        gains: tuple[float, float, float],
        tactile: bool,
    ) -> None:
        W, b, q_des, dq_des, ddq_des = _check_inputs(W, b, q_des, dq_des, ddq_des, dt, gains)
        self.dt = float(dt)
        self.feedback = bool(feedback)
        self.tactile = bool(tactile)
        self.gains = tuple(float(g) for g in gains)
        kp, ki, kd = self.gains
        self._dq_des = dq_des
        self.q_des = q_des
        nj = q_des.shape[1]
        n_kin, n_touch = 3 * nj, W.shape[1] - 3 * nj
        if self.tactile and n_touch == 0:
            raise ValueError("tactile input needs touch columns in W; this body has none")
        # Feed-forward for the whole trial in one matmul; touch enters only through z.
        self.feedforward = np.ascontiguousarray(
            np.hstack([q_des, dq_des, ddq_des]) @ W[:, :n_kin].T + b)

        wv, wt = W[:, nj : 2 * nj], W[:, n_kin : n_kin + n_touch]
        n_err = 3 * nj if self.feedback else 0
        self._z = np.zeros(n_err + (n_touch if self.tactile else 0))
        if self.feedback:
            self._sum_e = self._z[:nj]
            self._e_slots = (self._z[nj : 2 * nj], self._z[2 * nj : n_err])
            w_int, w_now, w_prev = wv * (ki * self.dt), wv * (kp + kd / self.dt), -wv * kd / self.dt
            blocks = [(w_int, w_now, w_prev), (w_int, w_prev, w_now)]  # current in e_a, e_b
            tail = [wt] if self.tactile else []
            self._mats = tuple(np.ascontiguousarray(np.hstack([*bl, *tail])) for bl in blocks)
        else:
            self._mats = (np.ascontiguousarray(wt),) * 2
        self._t = -1
        self._k = 0  # steps taken

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """The state matrices of even and odd steps (muscles, len(state))."""
        return self._mats

    @property
    def state(self) -> np.ndarray:
        """The state vector z = [S, e_a, e_b, touch_prev] (updated in place by a step)."""
        return self._z

    @property
    def steps_taken(self) -> int:
        return self._k

    def advance(self, n: int) -> None:
        """Count ``n`` steps taken outside ``step`` (``g2p.learning.closed_loop``'s, on
        ``state``)."""
        self._t = self._k + n - 1
        self._k += n

    def step(self, t: int, q: np.ndarray, touch: np.ndarray, out: np.ndarray) -> None:
        """Write the activations for trajectory step t into ``out`` (float64, C-contiguous,
        one per muscle).

        ``q`` (the joint angles, layout order) and ``touch`` (the readings) may be views of the
        simulator's live buffers; what is needed later is copied before returning. The
        arithmetic is ``affine_controls``, the compiled loop's own.
        """
        affine_controls(self._k, t, q, touch, out, self.feedforward, self.q_des, self._mats[0],
                        self._mats[1], self._z, self.feedback, self.tactile)
        self._t = t
        self._k += 1

    def commanded_velocity(self) -> np.ndarray:
        """The velocity (joints,) fed to the net at the last step; computed only when asked."""
        if self._k == 0:
            raise RuntimeError("commanded_velocity() needs at least one step()")
        v = self._dq_des[self._t].copy()
        if self.feedback:
            kp, ki, kd = self.gains
            cur = (self._k - 1) & 1
            e, e_prev = self._e_slots[cur], self._e_slots[1 - cur]
            v += kp * e + ki * (self._sum_e * self.dt) + kd * (e - e_prev) / self.dt
        return v


def reference_controls(
    W: np.ndarray,
    b: np.ndarray,
    q_des: np.ndarray,
    dq_des: np.ndarray,
    ddq_des: np.ndarray,
    q_meas: np.ndarray,
    touch_meas: np.ndarray,
    dt: float,
    feedback: bool,
    gains: tuple[float, float, float],
    tactile: bool,
) -> np.ndarray:
    """The same controls (T, muscles) computed step by step in the plainest way, to test
    against.

    q_meas[t] and touch_meas[t] are the measurements available when computing step t.
    """
    W, b, q_des, dq_des, ddq_des = _check_inputs(W, b, q_des, dq_des, ddq_des, dt, gains)
    kp, ki, kd = gains
    n_steps = q_des.shape[0]
    nj, n_touch = q_des.shape[1], W.shape[1] - 3 * q_des.shape[1]
    acts = np.empty((n_steps, W.shape[0]))
    integral = np.zeros(nj)
    e_prev = np.zeros(nj)
    touch_prev = np.zeros(n_touch)
    for t in range(n_steps):
        v = dq_des[t]
        if feedback:
            e = q_des[t] - q_meas[t]
            integral = integral + e * dt
            v = dq_des[t] + kp * e + ki * integral + kd * (e - e_prev) / dt
            e_prev = e
        touch_in = touch_prev if tactile else np.zeros(n_touch)
        x = np.concatenate([q_des[t], v, ddq_des[t], touch_in])
        acts[t] = W @ x + b
        touch_prev = np.array(touch_meas[t], dtype=np.float64)
    return acts


# --- the exported map's file format (``affine.npz``), writer and reader side by side ---------

def save_affine(path: str | Path, W: np.ndarray | None, b: np.ndarray | None,
                W_lsq: np.ndarray, b_lsq: np.ndarray, meta: dict) -> None:
    """The final map and the least-squares reference map of a run, with its labels.

    A nonlinear net has no affine export (W, b None): the file then holds the reference
    alone, and its labels say ``activation`` (the net is in the run's checkpoint)."""
    if (W is None) != (b is None):
        raise ValueError("W and b are both the affine export or both None")
    if W is None:
        io.save_npz(path, W_lsq=W_lsq, b_lsq=b_lsq, meta=np.array(json.dumps(meta)))
        return
    io.save_npz(path, W=W, b=b, W_lsq=W_lsq, b_lsq=b_lsq, meta=np.array(json.dumps(meta)))


def load_affine(path: str | Path, expect: dict,
                reference: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The exported final map (or, with ``reference``, the least-squares reference map).

    Refuses a file from another run: every key of ``expect`` (configuration, seed...) must
    match the labels stored with it.
    """
    z = io.load_npz(path)
    try:
        meta = json.loads(str(z["meta"]))
    except (KeyError, ValueError) as e:
        raise ValueError(f"array file {path} is not an exported inverse map: {e}") from e
    keys = ("W_lsq", "b_lsq") if reference else ("W", "b")
    if keys[0] not in z and meta.get("activation", "linear") != "linear":
        raise ValueError(f"exported map {path} holds no affine map: its net's activations are "
                         f"{meta['activation']!r} (the net is in the run's checkpoint)")
    if any(k not in z for k in keys):
        raise ValueError(f"array file {path} is not an exported inverse map: no {keys}")
    W, b = z[keys[0]], z[keys[1]]
    for k, v in expect.items():
        if meta.get(k) != v:
            raise ValueError(f"exported map {path} belongs to {k}={meta.get(k)!r}, "
                             f"expected {v!r}")
    return W, b


def exported_activation(path: str | Path) -> str:
    """The activation of the net whose map ``path`` holds: ``linear`` for an affine export
    (files written before the setting carry no label), else the map is in the checkpoint."""
    try:
        return json.loads(str(io.load_npz(path)["meta"])).get("activation", "linear")
    except (KeyError, ValueError) as e:
        raise ValueError(f"array file {path} is not an exported inverse map: {e}") from e
