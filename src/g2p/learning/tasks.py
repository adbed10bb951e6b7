"""The two tasks: desired trajectories for every controlled joint (the paper's Methods, Tasks).

``cyclical``: thigh and shin follow sinusoids a quarter cycle apart; diagonal legs (RB with LF,
RF with LB) move in phase and the two diagonal pairs half a cycle apart, like a trot.
``p2p``: a sequence of targets held for equal times, each joint's target drawn uniformly from
its range, shared by all four legs, smoothed by a short moving average.
Desired velocities and accelerations are numerical derivatives of the positions.

A body read from an MJCF file (``g2p.body.mjcf``) has no thighs and shins: its task gives each
joint its own box (``task.<task>.joints``) and, for the cyclical task, its own phase lag; each
joint then draws its own p2p targets, in layout order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2p.learning.babble import n_steps
from g2p.names import Layout
from g2p.settings import P2P, TASKS, Cyclical, Task

__all__ = ["DIAGONAL_PHASE", "TASKS", "Desired", "cyclical", "desired", "joint_boxes", "p2p"]
#: Phase offset of each leg in cycles: the diagonal pairs RB+LF and RF+LB half a cycle apart.
DIAGONAL_PHASE = {"rb": 0.0, "lf": 0.0, "rf": 0.5, "lb": 0.5}


@dataclass(frozen=True)
class Desired:
    """A desired trajectory: (T, joints) angles, velocities and accelerations, layout order."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def __len__(self) -> int:
        return len(self.q)


def _derivatives(q: np.ndarray, dt: float) -> Desired:
    dq = np.gradient(q, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    return Desired(q=q, dq=dq, ddq=ddq)


def _cyclical_joints(task: Cyclical, layout: Layout) -> list[tuple[float, tuple[float, float],
                                                                     float]]:
    """(phase in cycles, box, lag in rad) of each joint in layout order: the quadruped's legs
    by their diagonal pair, the shin lagging by ``phase_rad``; an MJCF body's from
    ``task.cyclical.joints``."""
    if task.joints is not None:
        return [(0.0, task.joints[j].range, task.joints[j].phase_rad)
                for j in layout.joint_names]
    return [(DIAGONAL_PHASE[limb.name], box, lag) for limb in layout.limbs
            for box, lag in ((task.thigh_range, 0.0), (task.shin_range, task.phase_rad))]


def joint_boxes(task: Task, layout: Layout) -> list[tuple[float, float]]:
    """Each joint's task box, layout order: the quadruped's thigh and shin boxes per leg, an
    MJCF body's from ``task.<task>.joints``."""
    if task.joints is not None:
        return [task.joints[j].range for j in layout.joint_names]
    return [box for _ in layout.limbs for box in (task.thigh_range, task.shin_range)]


def cyclical(task: Cyclical, dt: float, layout: Layout) -> Desired:
    """Sinusoids at ``frequency_hz`` over each joint's range; shin lags thigh by ``phase_rad``."""
    t = np.arange(n_steps(task.duration_s, dt)) * dt
    joints = _cyclical_joints(task, layout)
    q = np.empty((len(t), len(joints)))
    for j, (cycles, (lo, hi), lag) in enumerate(joints):
        w = 2 * np.pi * (task.frequency_hz * t - cycles)
        q[:, j] = (lo + hi) / 2 + (hi - lo) / 2 * np.sin(w - lag)
    return _derivatives(q, dt)


def p2p(task: P2P, dt: float, rng: np.random.Generator, layout: Layout,
        thigh_rng: np.random.Generator | None = None) -> Desired:
    """``n_targets`` uniform targets per joint type, shared by all legs, smoothed.

    The thigh's targets come from ``thigh_rng`` when given (``thigh_targets: per_run``: one
    draw for a whole run), else from ``rng`` before the shin's. ``smoothing`` is a centred
    moving average over ``smoothing_s``, or that window run forward and backward
    (``filtfilt``, the authors' code); ``refilter_second_pair`` gives RF and LB the first
    pair's smoothed targets smoothed once more, as their code does. An MJCF body's joints
    (``task.p2p.joints``) each draw their own targets in layout order, the first joint's from
    ``thigh_rng`` when given.
    """
    n = n_steps(task.duration_s, dt)
    k = task.n_targets
    if task.joints is not None:
        boxes = [task.joints[j].range for j in layout.joint_names]
    else:
        boxes = [task.thigh_range, task.shin_range]
    first_rng = rng if thigh_rng is None else thigh_rng
    targets = np.column_stack([first_rng.uniform(*boxes[0], size=k),
                               *(rng.uniform(*box, size=k) for box in boxes[1:])])
    hold = np.minimum((np.arange(n) * k) // n, k - 1)
    w = max(1, int(round(task.smoothing_s / dt)))
    smooth = _filtfilt if task.smoothing == "filtfilt" else _moving_average
    first = smooth(targets[hold], w)  # (n, joint types)
    if task.joints is not None:
        return _derivatives(first, dt)
    second = smooth(first, w) if task.refilter_second_pair else first
    q = np.empty((n, layout.n_joints))
    for i, limb in enumerate(layout.limbs):
        q[:, 2 * i : 2 * i + 2] = second if DIAGONAL_PHASE[limb.name] else first
    return _derivatives(q, dt)


def _moving_average(x: np.ndarray, w: int) -> np.ndarray:
    """Centred moving average of each column over ``w`` steps, edges padded with the first
    and last value (``w`` 1: unchanged)."""
    if w <= 1:
        return x
    pad = np.pad(x, ((w // 2, w - 1 - w // 2), (0, 0)), mode="edge")
    kernel = np.ones(w) / w
    return np.column_stack([np.convolve(pad[:, c], kernel, mode="valid")
                            for c in range(x.shape[1])])


def _filtfilt(x: np.ndarray, w: int) -> np.ndarray:
    """A ``w``-tap moving average run forward and backward over each column (scipy's
    ``filtfilt`` with its default odd padding, as the authors' code calls it)."""
    if w <= 1:
        return x
    from scipy.signal import filtfilt

    return filtfilt(np.ones(w) / w, 1.0, x, axis=0)


def desired(task: Task, dt: float, rng: np.random.Generator | None, layout: Layout,
            thigh_rng: np.random.Generator | None = None) -> Desired:
    """The desired trajectory of ``task`` for a body's ``layout``; ``rng`` draws the p2p
    targets (unused for cyclical), ``thigh_rng`` the thigh's when drawn once per run."""
    if isinstance(task, Cyclical):
        return cyclical(task, dt, layout)
    if isinstance(task, P2P):
        if rng is None:
            raise ValueError("task 'p2p' draws its targets: pass a seeded rng")
        return p2p(task, dt, rng, layout, thigh_rng)
    raise ValueError(f"unknown task {task!r}; allowed: {list(TASKS)}")
