"""Performing the task (G2P step 3): the inverse map drives the body.

The map is a linear net's affine export (W, b) or a nonlinear net's weights
(``g2p.learning.nonlinear.NetWeights``); ``attempt`` dispatches on its form. Kept apart from the
learning
loop so that the frozen-model backward test needs only plain arrays, not the training framework.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from g2p.body.model import Body
from g2p.body.sim import DivergedError, SimulationError, Trial, run_open_loop
from g2p.config import Configuration, rng
from g2p.learning.closed_loop import run_affine, run_nonlinear
from g2p.learning.controller import AffineController
from g2p.learning.metrics import rmse, rmse_rel
from g2p.learning.nonlinear import NetWeights, NonlinearController
from g2p.learning.tasks import Desired, desired
from g2p.names import Layout
from g2p.settings import P2P, Feedback, Settings, Task

#: The map a trial runs: a linear net's affine export (W, b) or a nonlinear net's weights.
Map = tuple[np.ndarray, np.ndarray] | NetWeights


@dataclass
class Attempt:
    """One attempt at the task: where, when in learning, its error and its per-step record.

    ``stage`` and ``refinement`` are -1 for backward tests. ``rmse_rel`` is the same error
    over the desired angles' RMS swing (``metrics.rmse_rel``).
    """

    stage: int
    case: str
    refinement: int
    rmse_rad: float
    rmse_rel: float
    trial: Trial | None
    target: Desired


def task_trajectory(task: Task, case: str, seed: int, backward: bool, dt: float,
                    layout: Layout, stream: tuple[str | int, ...] = ()) -> Desired:
    """The task in ``case`` for a body's ``layout``: p2p targets from (seed, case), or
    (seed, 'backward', case); with ``thigh_targets: per_run`` the thigh's from (seed, 'thigh')
    in every case and backward.

    ``stream`` extends the key (a repeated stage's ``settings.repeat_stream``).
    """
    key = ("p2p", "backward", case) if backward else ("p2p", case)
    per_run = isinstance(task, P2P) and task.thigh_targets == "per_run"
    return desired(task, dt, rng(seed, *key, *stream), layout,
                   rng(seed, "p2p", "thigh") if per_run else None)


def attempt(body: Body, inverse_map: Map, conf: Configuration, feedback: Feedback,
            target: Desired, label: str, raw_act: bool = False) -> Trial:
    """Run the task once on ``body`` with the map: the affine ``act = W x + b`` (``(W, b)``)
    or a nonlinear net (``NetWeights``), each by its own compiled controller.

    Without feedback and touch the map sees only the desired kinematics, so the activations
    are known before the trial: it runs open loop, in MuJoCo's C loop (same physics, same
    record: MuJoCo clamps the controls to their range, [0, 1] on the quadruped, either way).
    ``raw_act`` records the map's unclipped outputs as the trial's activations
    (``learn.targets: raw``); the physics is the same, since MuJoCo clamps them.
    """
    open_loop = not (conf.feedback or conf.tactile)
    try:
        if isinstance(inverse_map, NetWeights):
            net = NonlinearController(inverse_map, target.q, target.dq, target.ddq, body.dt,
                                      conf.feedback, feedback.gains, conf.tactile)
            if open_loop:
                return _open_loop(body, net.open_loop(), label, raw_act)
            return run_nonlinear(body, net, len(target), what=label, raw_act=raw_act)
        W, b = inverse_map
        ctl = AffineController(W, b, target.q, target.dq, target.ddq, body.dt, conf.feedback,
                               feedback.gains, conf.tactile)
        if open_loop:
            return _open_loop(body, ctl.feedforward, label, raw_act)
        return run_affine(body, ctl, len(target), what=label, raw_act=raw_act)
    except SimulationError as e:
        raise DivergedError(str(e)) from e


def _open_loop(body: Body, controls: np.ndarray, label: str, raw_act: bool) -> Trial:
    act = controls if raw_act else np.clip(controls, *body.ctrl_range)
    return run_open_loop(body, act, what=label)


def score(error_window: float, target: Desired, trial: Trial) -> tuple[float, float]:
    """(RMSE in rad, RMSE over the desired swing) over the last ``error_window`` of the trial."""
    return rmse(target.q, trial.q, error_window), rmse_rel(target.q, trial.q, error_window)


def backward(settings: Settings, bodies: Sequence[Body], inverse_map: Map,
             conf: Configuration, task: str, seed: int,
             diverged_as_nan: bool = False) -> list[Attempt]:
    """The frozen map attempts the task once on each of ``bodies``; nothing is learned.

    The targets depend only on (seed, case), so any other map (the least-squares reference)
    run through this function meets exactly the same backward test. With
    ``diverged_as_nan`` a diverging trial scores NaN (its ``trial`` is None) instead of
    stopping the test: a reference map is a diagnostic, not a result that must run.
    """
    out = []
    for body in bodies:
        target = task_trajectory(settings.task[task], body.case, seed, backward=True,
                                 dt=body.dt, layout=body.layout)
        try:
            trial = attempt(body, inverse_map, conf, settings.feedback, target,
                            f"backward test, case {body.case!r}")
        except DivergedError:
            if not diverged_as_nan:
                raise
            out.append(Attempt(-1, body.case, -1, float("nan"), float("nan"), None, target))
            continue
        out.append(Attempt(-1, body.case, -1, *score(settings.learn.error_window, target, trial),
                           trial, target))
    return out
