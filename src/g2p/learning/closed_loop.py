"""The closed-loop trial in machine code: the controller and MuJoCo's step in one loop.

A closed-loop trial is thousands of steps of "controls from the measured state, then one
``mj_step``". Run from Python (``g2p.body.sim.run_closed_loop``) each step pays the interpreter and
half a dozen small numpy calls, together about half of the bare C step on this study's bodies
(``g2p bench --loop``). Here the loop is compiled once by numba (cached on disk
beside this file) and calls MuJoCo's C functions ``mj_step`` and ``mj_getState`` directly on
the model and data the Python bindings own, so a closed-loop step costs what its physics
costs. The controls come from ``g2p.learning.controller.affine_controls``, the function
``AffineController.step`` calls, so the trial is the one the Python loop gives, bit for bit;
a nonlinear net's from ``g2p.learning.nonlinear.nonlinear_controls``
(``NonlinearController.step``'s),
likewise.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

import llvmlite.binding
import mujoco
from numba import njit, types

from g2p.body.model import Body
from g2p.body.sim import ClosedLoop, Trial
from g2p.learning.controller import AffineController, affine_controls
from g2p.learning.nonlinear import NonlinearController, nonlinear_controls


@cache
def mujoco_library() -> Path:
    """The MuJoCo shared library beside the ``mujoco`` package (the build it loads)."""
    pattern = {"darwin": "libmujoco*.dylib", "win32": "mujoco*.dll"}.get(sys.platform,
                                                                         "libmujoco.so*")
    found = sorted(Path(mujoco.__file__).parent.glob(pattern))
    if not found:
        raise RuntimeError(f"no MuJoCo library ({pattern}) beside {mujoco.__file__}")
    return found[0]


llvmlite.binding.load_library_permanently(str(mujoco_library()))
# MuJoCo's C API (mujoco.h), pointers passed as integers (the bindings' ``_address``).
_mj_step = types.ExternalFunction("mj_step", types.void(types.uintp, types.uintp))
_mj_getState = types.ExternalFunction(
    "mj_getState", types.void(types.uintp, types.uintp, types.uintp, types.intc))


@njit(cache=True, nogil=True)
def affine_trial(model_ptr, data_ptr, q, touch, ctrl, states, sens, spec, feedforward, q_des,
                 mat_even, mat_odd, z, feedback, tactile):  # pragma: no cover - compiled
    """``len(states)`` steps of: controls into ``ctrl``, ``mj_step``, the touch it sensed into
    ``sens[t]``, ``mj_getState`` (``spec``) into ``states[t]``, as in ``run_closed_loop``."""
    row_bytes = states.shape[1] * states.itemsize
    base = states.ctypes.data
    for t in range(states.shape[0]):
        affine_controls(t, t, q, touch, ctrl, feedforward, q_des, mat_even, mat_odd, z,
                        feedback, tactile)
        _mj_step(model_ptr, data_ptr)
        for j in range(touch.shape[0]):
            sens[t, j] = touch[j]
        _mj_getState(model_ptr, data_ptr, base + t * row_bytes, spec)


def run_affine(body: Body, controller: AffineController, n_steps: int,
               what: str = "closed-loop trial", raw_act: bool = False) -> Trial:
    """``run_closed_loop(body, controller.step, n_steps, what)``'s trial, compiled.

    ``controller`` must be fresh (no step taken); afterwards it is as if ``step`` had run
    ``n_steps`` times (its state and ``commanded_velocity``).
    """
    c = controller
    if c.steps_taken != 0:
        raise ValueError("the compiled loop needs a controller that has taken no step, "
                         f"this one has taken {c.steps_taken}")
    if not 0 <= n_steps <= len(c.feedforward):
        raise ValueError(f"{n_steps} steps but the trajectory has {len(c.feedforward)}")
    loop = ClosedLoop.start(body, n_steps)
    affine_trial(loop.model._address, loop.data._address, loop.q, loop.touch, loop.data.ctrl,
                 loop.states, loop.sens, loop.spec, c.feedforward, c.q_des, *c.matrices,
                 c.state, c.feedback, c.tactile)
    c.advance(n_steps)
    return loop.trial(what, raw_act)


@njit(cache=True, nogil=True)
def nonlinear_trial(model_ptr, data_ptr, q, touch, ctrl, states, sens, spec, q_des, dq_des,
                    ddq_des, x, hidden, z, gains, dt, w1, b1, w2, b2, inputs, outputs,
                    inv_scale, act, feedback, tactile):  # pragma: no cover - compiled
    """``affine_trial`` with a nonlinear net's controls (``nonlinear_controls``)."""
    row_bytes = states.shape[1] * states.itemsize
    base = states.ctypes.data
    for t in range(states.shape[0]):
        nonlinear_controls(t, t, q, touch, ctrl, q_des, dq_des, ddq_des, x, hidden, z, gains,
                           dt, w1, b1, w2, b2, inputs, outputs, inv_scale, act, feedback,
                           tactile)
        _mj_step(model_ptr, data_ptr)
        for j in range(touch.shape[0]):
            sens[t, j] = touch[j]
        _mj_getState(model_ptr, data_ptr, base + t * row_bytes, spec)


def run_nonlinear(body: Body, controller: NonlinearController, n_steps: int,
                  what: str = "closed-loop trial", raw_act: bool = False) -> Trial:
    """``run_closed_loop(body, controller.step, n_steps, what)``'s trial, compiled, for a
    nonlinear net (``run_affine``'s twin; the same conditions on ``controller``)."""
    c = controller
    if c.steps_taken != 0:
        raise ValueError("the compiled loop needs a controller that has taken no step, "
                         f"this one has taken {c.steps_taken}")
    if not 0 <= n_steps <= len(c):
        raise ValueError(f"{n_steps} steps but the trajectory has {len(c)}")
    loop = ClosedLoop.start(body, n_steps)
    nonlinear_trial(loop.model._address, loop.data._address, loop.q, loop.touch,
                    loop.data.ctrl, loop.states, loop.sens, loop.spec, *c.arguments())
    c.advance(n_steps)
    return loop.trial(what, raw_act)
