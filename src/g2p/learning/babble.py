"""Motor babbling: piecewise-constant random activations that explore the body's workspace.

As in the published G2P code, each muscle's activation is redrawn uniformly in
[low, high] with probability ``rate * dt`` at every step (about once a second at 1 Hz),
independently of the other muscles; all muscles are drawn at the first step.

The babbling trials live here, not in ``learn``, so the babbling jobs import none of the
learning loop's code (``g2p.pipeline.codehash``: a change to the controller reruns no babbling).
"""

from __future__ import annotations

import numpy as np

from g2p.body.cases import load_case
from g2p.body.model import Body
from g2p.body.sim import DivergedError, SimulationError, Trial, run_open_loop
from g2p.config import rng
from g2p.settings import Settings


def babble_activations(n_steps: int, n_muscles: int, dt: float, switch_rate_hz: float,
                       rng: np.random.Generator, low: float = 0.0,
                       high: float = 1.0) -> np.ndarray:
    """(n_steps, n_muscles) piecewise-constant uniform activations, from ``rng`` only."""
    if n_steps <= 0:
        raise ValueError(f"babbling needs a positive number of steps, got {n_steps}")
    redraw = rng.random((n_steps, n_muscles)) < switch_rate_hz * dt
    redraw[0] = True
    values = rng.uniform(low, high, size=(n_steps, n_muscles))
    # forward-fill: each step takes the value drawn at its latest redraw
    last = np.where(redraw, np.arange(n_steps)[:, None], 0)
    np.maximum.accumulate(last, axis=0, out=last)
    return np.take_along_axis(values, last, axis=0)


def n_steps(duration_s: float, dt: float) -> int:
    """Number of simulation steps in ``duration_s`` seconds."""
    return int(round(duration_s / dt))


def babble(settings: Settings, body: Body, seed: int, *stream: str | int) -> Trial:
    """60 s (config) of motor babbling on ``body`` from the stream (seed, 'babble', case).

    ``stream`` extends the key: the scaling babbling, a repeated stage (``repeat_stream``).
    """
    bc = settings.babble
    acts = babble_activations(n_steps(bc.duration_s, body.dt), body.layout.n_muscles, body.dt,
                              bc.switch_rate_hz, rng(seed, "babble", body.case, *stream),
                              bc.low, bc.high)
    try:
        return run_open_loop(body, acts, what=f"babbling ({body.case}, seed {seed})")
    except SimulationError as e:
        raise DivergedError(str(e)) from e


def scaling_babble(settings: Settings, curriculum: str, seed: int) -> Trial:
    """The babbling that measures input spreads, once per curriculum and seed; with
    ``learn.scaling_babbling: shared`` one babbling (``learn.scaling_seed``) for every run,
    as the authors' code draws it once and every run loads it."""
    body = load_case(settings, settings.learn.scaling_case)
    if settings.learn.scaling_babbling == "shared":
        return babble(settings, body, settings.learn.scaling_seed, "scaling", "shared")
    return babble(settings, body, seed, "scaling", curriculum)
