"""The nonlinear inverse map in the control loop: the net itself, compiled.

A net with ``tanh`` or ``logistic`` hidden units has no affine export, so every step runs its
forward pass on the input vector the affine controller feeds (``g2p.learning.controller``): the
desired positions and accelerations, the commanded velocity

    v[t] = v_des[t] + Kp e[t] + Ki I[t] + Kd (e[t] - e[t-1]) / dt,
    e[t] = q_des[t] - q_meas[t],   I[t] = I[t-1] + e[t] dt   (I[-1] = 0, e[-1] = 0),

when position-error feedback is on (else v_des), and with tactile input the touch of the
previous step (zeros at step 0). Per group g of the net (one for ``single``, one per limb
otherwise): h = act(W1[g]^T (x[in_g] / scale) + b1[g]), y[out_g] = W2[g]^T h + b2[g].

``nonlinear_controls`` is that step, compiled by numba in plain IEEE double arithmetic from
the float32 weights (no fast-math: every sum in a fixed order), and the compiled trial loop
(``g2p.learning.closed_loop.nonlinear_trial``) calls it too, so a trial is the same bits from either
loop. ``reference_controls`` is the same arithmetic in numpy, to test against; the torch
net's float64 forward pass (``g2p.learning.net.predict64``) is the third form. This module needs no
torch: ``NetWeights.of`` reads a model's tensors, a backward test only its arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from g2p.learning.controller import check_trajectory

#: The hidden activations' codes in the compiled loop.
ACTIVATION_CODES: dict[str, int] = {"linear": 0, "tanh": 1, "logistic": 2}


@dataclass(frozen=True)
class NetWeights:
    """A net's forward pass as plain float64 arrays: ``w1`` (G, n_in, H), ``b1`` (G, H),
    ``w2`` (G, H, n_out), ``b2`` (G, n_out) (the float32 weights, exactly), each group's
    ``inputs`` (G, n_in) into the input vector and ``outputs`` (G, n_out) into the muscles,
    ``inv_scale`` (inputs,) = 1 / the input scale, and the ``activation``."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    inv_scale: np.ndarray
    activation: str

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATION_CODES:
            raise ValueError(f"unknown activation {self.activation!r}; allowed: "
                             f"{list(ACTIVATION_CODES)}")
        g, n_in, h = self.w1.shape
        n_out = self.w2.shape[2]
        shapes = {"b1": (g, h), "w2": (g, h, n_out), "b2": (g, n_out), "inputs": (g, n_in),
                  "outputs": (g, n_out)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got "
                                 f"{getattr(self, name).shape}")
        if self.inputs.min() < 0 or self.inputs.max() >= len(self.inv_scale):
            raise ValueError("a group's input index is outside the input vector")
        if sorted(self.outputs.ravel()) != list(range(self.outputs.size)):
            raise ValueError("the groups' outputs must cover every muscle once")

    @classmethod
    def of(cls, model) -> NetWeights:  # a g2p.learning.net.InverseMap (no torch import here)
        """The arrays of a trained ``InverseMap``."""
        def arr(t, dtype=np.float64) -> np.ndarray:
            return np.ascontiguousarray(t.detach().numpy(), dtype=dtype)

        return cls(arr(model.w1), arr(model.b1), arr(model.w2), arr(model.b2),
                   arr(model.in_idx, np.int64), arr(model.out_idx, np.int64),
                   np.ascontiguousarray(1.0 / model.scale.numpy()), model.spec.activation)

    @property
    def n_inputs(self) -> int:
        return len(self.inv_scale)

    @property
    def n_muscles(self) -> int:
        return self.outputs.size

    @property
    def n_hidden(self) -> int:
        return self.w1.shape[2]

    def arrays(self) -> tuple:
        """The compiled step's weight arguments, in its order."""
        return (self.w1, self.b1, self.w2, self.b2, self.inputs, self.outputs, self.inv_scale,
                ACTIVATION_CODES[self.activation])


@njit(cache=True, nogil=True)
def net_forward(x, out, hidden, w1, b1, w2, b2, inputs, outputs, inv_scale,
                act):  # pragma: no cover - compiled
    """The net on one raw input vector ``x`` into ``out`` (``hidden``: scratch of H).

    Each hidden unit's sum runs over the group's inputs in order, from 0.0, then adds its
    bias; the loop takes the inputs outside and the hidden units inside (each input scaled
    once, a contiguous row of ``w1`` per input) so the units' independent sums go side by
    side, each still in its own order: the same bits as one unit at a time."""
    n_hidden = w1.shape[2]
    for g in range(w1.shape[0]):
        for h in range(n_hidden):
            hidden[h] = 0.0
        for i in range(w1.shape[1]):
            c = inputs[g, i]
            xs = x[c] * inv_scale[c]
            for h in range(n_hidden):
                hidden[h] += xs * w1[g, i, h]
        for h in range(n_hidden):
            a = hidden[h] + b1[g, h]
            if act == 1:
                a = math.tanh(a)
            elif act == 2:
                a = 1.0 / (1.0 + math.exp(-a))
            hidden[h] = a
        for o in range(w2.shape[2]):
            acc = 0.0
            for h in range(w2.shape[1]):
                acc += hidden[h] * w2[g, h, o]
            out[outputs[g, o]] = acc + b2[g, o]


@njit(cache=True, nogil=True)
def nonlinear_controls(k, t, q, touch, out, q_des, dq_des, ddq_des, x, hidden, z, gains, dt,
                       w1, b1, w2, b2, inputs, outputs, inv_scale, act, feedback,
                       tactile):  # pragma: no cover - compiled
    """The activations of step ``k`` (trajectory row ``t``) into ``out``; updates ``z``.

    ``z`` = [I, e_prev, touch_prev] as ``NonlinearController`` lays it out (the error blocks
    only with feedback, the touch block only with tactile input), ``x`` the input vector it
    builds (kept: its velocity block is the commanded velocity), ``touch`` the reading to
    keep for the next step. ``k`` is unused (the affine step's alternating slots need it);
    it keeps the two steps' signatures alike.
    """
    nj = q_des.shape[1]
    n_kin = 3 * nj
    n_err = 2 * nj if feedback else 0
    for j in range(nj):
        x[j] = q_des[t, j]
        x[2 * nj + j] = ddq_des[t, j]
    if feedback:
        kp, ki, kd = gains[0], gains[1], gains[2]
        for j in range(nj):
            e = q_des[t, j] - q[j]
            z[j] = z[j] + e * dt
            x[nj + j] = dq_des[t, j] + kp * e + ki * z[j] + kd * (e - z[nj + j]) / dt
            z[nj + j] = e
    else:
        for j in range(nj):
            x[nj + j] = dq_des[t, j]
    for j in range(x.shape[0] - n_kin):
        x[n_kin + j] = z[n_err + j] if tactile else 0.0
    net_forward(x, out, hidden, w1, b1, w2, b2, inputs, outputs, inv_scale, act)
    if tactile:
        for j in range(touch.shape[0]):
            z[n_err + j] = touch[j]


@njit(cache=True, nogil=True)
def open_loop_controls(acts, q_des, dq_des, ddq_des, x, hidden, z, gains, dt, w1, b1, w2, b2,
                       inputs, outputs, inv_scale, act):  # pragma: no cover - compiled
    """Every step's activations without feedback and touch into ``acts`` (T, muscles): what
    ``nonlinear_controls`` gives then, step by step, since it reads no measurement."""
    q = np.zeros(q_des.shape[1])
    touch = np.zeros(0)
    for t in range(acts.shape[0]):
        nonlinear_controls(t, t, q, touch, acts[t], q_des, dq_des, ddq_des, x, hidden, z,
                           gains, dt, w1, b1, w2, b2, inputs, outputs, inv_scale, act, False,
                           False)


def _check_trajectory(net: NetWeights, q_des: np.ndarray, dq_des: np.ndarray,
                      ddq_des: np.ndarray, dt: float, gains: tuple[float, float, float]
                      ) -> tuple[np.ndarray, ...]:
    q_des, dq_des, ddq_des = check_trajectory(q_des, dq_des, ddq_des, dt, gains)
    n_joints = q_des.shape[1]
    if net.n_inputs < 3 * n_joints:
        raise ValueError(f"the net has {net.n_inputs} inputs, fewer than q, dq, ddq of "
                         f"{n_joints} joints")
    return q_des, dq_des, ddq_des


class NonlinearController:
    """Per-trial controller of a nonlinear net; ``step`` writes step t's activations into
    ``out``, as ``AffineController.step`` does.

    The state z = [I, e_prev, touch_prev]: the error integral, the previous error (feedback
    only) and the previous touch reading (tactile only). Activations are not clipped; the
    simulator clips them. ``g2p.learning.closed_loop.run_nonlinear`` runs a whole trial of it
    compiled,
    the same bits as ``step`` in ``g2p.body.sim.run_closed_loop``.
    """

    def __init__(self, net: NetWeights, q_des: np.ndarray, dq_des: np.ndarray,
                 ddq_des: np.ndarray, dt: float, feedback: bool,
                 gains: tuple[float, float, float], tactile: bool) -> None:
        self.q_des, self.dq_des, self.ddq_des = _check_trajectory(net, q_des, dq_des, ddq_des,
                                                                  dt, gains)
        self.net = net
        self.dt = float(dt)
        self.feedback = bool(feedback)
        self.tactile = bool(tactile)
        self.gains = np.array([float(g) for g in gains])
        nj = self.q_des.shape[1]
        n_touch = net.n_inputs - 3 * nj
        if self.tactile and n_touch == 0:
            raise ValueError("tactile input needs touch inputs; this net has none")
        self.x = np.zeros(net.n_inputs)
        self.hidden = np.zeros(net.n_hidden)
        self._z = np.zeros((2 * nj if self.feedback else 0) + (n_touch if self.tactile else 0))
        self._k = 0

    def __len__(self) -> int:
        return len(self.q_des)

    @property
    def state(self) -> np.ndarray:
        """The state vector z = [I, e_prev, touch_prev] (updated in place by a step)."""
        return self._z

    @property
    def steps_taken(self) -> int:
        return self._k

    def advance(self, n: int) -> None:
        """Count ``n`` steps taken outside ``step`` (``g2p.learning.closed_loop``'s, on
        ``state``)."""
        self._k += n

    def arguments(self) -> tuple:
        """``nonlinear_controls``' arguments after (k, t, q, touch, out)."""
        return (self.q_des, self.dq_des, self.ddq_des, self.x, self.hidden, self._z,
                self.gains, self.dt, *self.net.arrays(), self.feedback, self.tactile)

    def step(self, t: int, q: np.ndarray, touch: np.ndarray, out: np.ndarray) -> None:
        """Write the activations for trajectory step t into ``out`` (float64, C-contiguous,
        one per muscle); ``q`` and ``touch`` may be views of the simulator's live buffers."""
        nonlinear_controls(self._k, t, q, touch, out, *self.arguments())
        self._k += 1

    def commanded_velocity(self) -> np.ndarray:
        """The velocity (joints,) fed to the net at the last step."""
        if self._k == 0:
            raise RuntimeError("commanded_velocity() needs at least one step()")
        nj = self.q_des.shape[1]
        return self.x[nj : 2 * nj].copy()

    def open_loop(self) -> np.ndarray:
        """Every step's activations (T, muscles) when nothing is measured (feedback and touch
        off): known before the trial, so it can run open loop."""
        if self.feedback or self.tactile:
            raise ValueError("with feedback or touch the activations depend on the trial")
        acts = np.empty((len(self), self.net.n_muscles))
        open_loop_controls(acts, self.q_des, self.dq_des, self.ddq_des, self.x, self.hidden,
                           self._z, self.gains, self.dt, *self.net.arrays())
        return acts


def reference_inputs(n_inputs: int, q_des: np.ndarray, dq_des: np.ndarray,
                     ddq_des: np.ndarray, q_meas: np.ndarray, touch_meas: np.ndarray, dt: float,
                     feedback: bool, gains: tuple[float, float, float], tactile: bool
                     ) -> np.ndarray:
    """The input vectors (T, n_inputs) the net is fed, step by step in the plainest way
    (``g2p.learning.controller.reference_controls``' vectors); q_meas[t] and touch_meas[t] are the
    measurements available when computing step t."""
    kp, ki, kd = gains
    nj = q_des.shape[1]
    n_touch = n_inputs - 3 * nj
    xs = np.empty((len(q_des), n_inputs))
    integral, e_prev, touch_prev = np.zeros(nj), np.zeros(nj), np.zeros(n_touch)
    for t in range(len(q_des)):
        v = dq_des[t]
        if feedback:
            e = q_des[t] - q_meas[t]
            integral = integral + e * dt
            v = dq_des[t] + kp * e + ki * integral + kd * (e - e_prev) / dt
            e_prev = e
        xs[t] = np.concatenate([q_des[t], v, ddq_des[t],
                                touch_prev if tactile else np.zeros(n_touch)])
        touch_prev = np.array(touch_meas[t], dtype=np.float64)
    return xs


def reference_forward(net: NetWeights, xs: np.ndarray) -> np.ndarray:
    """The net on input vectors xs (T, n_inputs) in numpy: activations (T, muscles)."""
    act = {"linear": lambda a: a, "tanh": np.tanh,
           "logistic": lambda a: 1.0 / (1.0 + np.exp(-a))}[net.activation]
    out = np.empty((len(xs), net.n_muscles))
    for g in range(net.w1.shape[0]):
        ins = net.inputs[g]
        h = act((xs[:, ins] * net.inv_scale[ins]) @ net.w1[g] + net.b1[g])
        out[:, net.outputs[g]] = h @ net.w2[g] + net.b2[g]
    return out


def reference_controls(net: NetWeights, q_des: np.ndarray, dq_des: np.ndarray,
                       ddq_des: np.ndarray, q_meas: np.ndarray, touch_meas: np.ndarray,
                       dt: float, feedback: bool, gains: tuple[float, float, float],
                       tactile: bool) -> np.ndarray:
    """The controls (T, muscles) of ``NonlinearController`` computed the plainest way, to
    test against (``g2p.learning.controller.reference_controls``' nonlinear twin)."""
    q_des, dq_des, ddq_des = _check_trajectory(net, q_des, dq_des, ddq_des, dt, gains)
    xs = reference_inputs(net.n_inputs, q_des, dq_des, ddq_des, q_meas, touch_meas, dt,
                          feedback, gains, tactile)
    return reference_forward(net, xs)
