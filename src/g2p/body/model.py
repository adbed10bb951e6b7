"""A compiled case of a body: the MuJoCo model and where its state lives.

The science never asks which kind of body it runs: the quadruped's parametric builder
(``g2p.body.quadruped``) and a user's MJCF model (``g2p.body.mjcf``) both give a ``Body``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from g2p.names import Layout


@dataclass(frozen=True)
class Body:
    """A compiled case: the MuJoCo model and where its state lives, resolved once.

    The accessors read rows of MuJoCo's state vector (``mjSTATE_TIME | QPOS | QVEL | ACT``,
    the layout of ``sim`` and ``mujoco.rollout``) through slices computed here, so the step
    loop and the trial records never index by hand. ``layout`` names the controlled joints
    (consecutive in ``qpos`` from ``qpos_start``, in layout order), the muscles (the model's
    actuators, in order) and the touch sensors (consecutive in ``sensordata`` from
    ``touch_start``); the quadruped's comes from ``build``, an MJCF body's from ``g2p.body.mjcf``.
    """

    case: str
    model: mujoco.MjModel
    qpos_start: int  # controlled joints occupy qpos[qpos_start : qpos_start + n_joints]
    qvel_start: int
    mass_kg: float
    layout: Layout
    touch_start: int = 0  # touch readings occupy sensordata[touch_start : + n_touch]
    free_root: bool | None = None  # the root is free (None: it is when qpos_start > 0)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def on_floor(self) -> bool:
        """The root is free (the body stands on the floor), not fixed in the air."""
        return self.qpos_start > 0 if self.free_root is None else self.free_root

    @property
    def start_height(self) -> float:
        """Height of the torso centre at the initial state (root slide z = 0)."""
        return float(self.model.body_pos[self.model.body("torso").id][2])

    @cached_property
    def qpos_legs(self) -> slice:
        """The controlled joint angles in ``MjData.qpos``, layout order."""
        return slice(self.qpos_start, self.qpos_start + self.layout.n_joints)

    @cached_property
    def touch(self) -> slice:
        """The touch readings in ``MjData.sensordata``, layout limb order (empty: none)."""
        return slice(self.touch_start, self.touch_start + self.layout.n_touch)

    @cached_property
    def ctrl_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Each muscle's control range (low, high), as MuJoCo clips the controls."""
        r = np.asarray(self.model.actuator_ctrlrange, dtype=np.float64)
        return r[:, 0].copy(), r[:, 1].copy()

    @cached_property
    def _state_q(self) -> slice:
        return slice(1 + self.qpos_start, 1 + self.qpos_start + self.layout.n_joints)

    @cached_property
    def _state_dq(self) -> slice:
        start = 1 + self.model.nq + self.qvel_start
        return slice(start, start + self.layout.n_joints)

    @cached_property
    def _state_z(self) -> int | None:
        return 1 + int(self.model.joint("rootz").qposadr[0]) if self.on_floor else None

    @cached_property
    def qpos_joints(self) -> tuple[str, ...]:
        """The joint each index of ``MjData.qpos`` belongs to (``name[k]`` for a joint with
        several coordinates, e.g. a free joint; here every joint is a hinge or a slide)."""
        m = self.model
        names = [""] * m.nq
        for j in range(m.njnt):
            start = int(m.jnt_qposadr[j])
            end = int(m.jnt_qposadr[j + 1]) if j + 1 < m.njnt else m.nq
            name = m.joint(j).name
            for k in range(start, end):
                names[k] = name if end - start == 1 else f"{name}[{k - start}]"
        return tuple(names)

    def qpos(self, states: np.ndarray) -> np.ndarray:
        """(..., nq) the full generalized position of state rows (root and legs)."""
        return states[..., 1 : 1 + self.model.nq]

    def leg_angles(self, states: np.ndarray) -> np.ndarray:
        """(..., n_joints) controlled joint angles of state rows (..., state size)."""
        return states[..., self._state_q]

    def leg_velocities(self, states: np.ndarray) -> np.ndarray:
        """(..., n_joints) controlled joint velocities of state rows."""
        return states[..., self._state_dq]

    def torso_height(self, states: np.ndarray) -> np.ndarray:
        """(...,) height of the torso centre of state rows (0 where the root is fixed)."""
        if self._state_z is None:
            return np.zeros(states.shape[:-1])
        return self.start_height + states[..., self._state_z]
