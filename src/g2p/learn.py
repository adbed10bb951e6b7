"""The G2P learning loop: babble, train, then refine on every attempt, case after case.

One curriculum, one configuration (feedback, tactile, ANN) and one seed. For each case in the
curriculum's order: test the current model (refinement 0, every case but the first), add that
case's babbling to all data so far and retrain (warm start), then attempt the task and refine
``refinements`` times, each attempt's data added and the map retrained. Afterwards the frozen
final model attempts every case's task once more (backward generalization).

Every random draw comes from ``config.rng(seed, purpose...)``: the babbling of a case depends
only on (seed, case), so every configuration, task and curriculum sees the same babbling; the
p2p targets depend on (seed, case) for the forward attempts and on (seed, 'backward', case)
for the backward test; the net's initial weights on (seed, curriculum, task, configuration).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from g2p import body as body_mod
from g2p import inverse_map as im
from g2p.babble import babble_activations, n_steps
from g2p.config import Configuration, rng
from g2p.layout import N_MUSCLES
from g2p.perform import Attempt, DivergedError, attempt, backward, score, task_trajectory
from g2p.sim import SimulationError, Trial, run_open_loop


@dataclass
class Timing:
    sim_s: float = 0.0
    train_s: float = 0.0


class Dataset:
    """All samples gathered so far, as training rows (``inverse_map.sample_rows``).

    Rows are appended in place into a buffer that doubles when full, so each retraining
    reads a view of all data so far instead of re-concatenating it.
    """

    def __init__(self) -> None:
        self._rows = torch.empty((0, im.N_ROW), dtype=torch.float32)
        self.n = 0

    def add(self, trial: Trial) -> None:
        X, Y = samples(trial)
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise ValueError("a trial's samples are not finite")
        new = im.sample_rows(X, Y)
        if self.n + len(new) > len(self._rows):
            grown = torch.empty((max(2 * len(self._rows), self.n + len(new)), im.N_ROW),
                                dtype=torch.float32)
            grown[: self.n] = self._rows[: self.n]
            self._rows = grown
        self._rows[self.n : self.n + len(new)] = new
        self.n += len(new)

    @property
    def rows(self) -> torch.Tensor:
        return self._rows[: self.n]


def samples(trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-map samples of a trial: inputs (q, dq, ddq, previous touch) -> activations.

    The touch input is the previous step's reading (0 at the first step), as in the loop.
    """
    touch_prev = np.vstack([np.zeros((1, trial.touch.shape[1])), trial.touch[:-1]])
    X = np.hstack([trial.q, trial.dq, trial.ddq, touch_prev]).astype(np.float32)
    return X, trial.act.astype(np.float32)


def babble(cfg: dict, case: str, seed: int, *stream: str) -> Trial:
    """60 s (config) of motor babbling in ``case`` from the stream (seed, 'babble', case)."""
    b = body_mod.load_case(cfg, case)
    bc = cfg["babble"]
    acts = babble_activations(n_steps(bc["duration_s"], b.dt), N_MUSCLES, b.dt,
                              bc["switch_rate_hz"], rng(seed, "babble", case, *stream),
                              bc["low"], bc["high"])
    try:
        return run_open_loop(b, acts, what=f"babbling ({case}, seed {seed})")
    except SimulationError as e:
        raise DivergedError(str(e)) from e


def scaling_babble(cfg: dict, curriculum: str, seed: int) -> Trial:
    """The babbling that measures input spreads, once per curriculum and seed."""
    return babble(cfg, cfg["learn"]["scaling_case"], seed, "scaling", curriculum)


def input_scale(trial: Trial) -> np.ndarray:
    return im.input_scale(samples(trial)[0])


def net_spec(cfg: dict, conf: Configuration) -> im.NetSpec:
    a = cfg["ann"]
    return im.NetSpec(ann=conf.ann, tactile=conf.tactile, hidden_single=a["hidden_single"],
                      hidden_multi=a["hidden_multi"])


def train_params(cfg: dict) -> im.TrainParams:
    a = cfg["ann"]
    return im.TrainParams(lr=a["lr"], val_fraction=a["val_fraction"], patience=a["patience"],
                          batch_size=a["batch_size"])


def net_seed(seed: int, curriculum: str, task: str, conf: Configuration) -> int:
    return int(rng(seed, "net", curriculum, task, conf.name).integers(2**31))


def learn_case(cfg: dict, model: im.InverseMap, data: Dataset, conf: Configuration, task: str,
               case: str, stage: int, seed: int, babbling: Trial, timing: Timing) -> list[Attempt]:
    """One case of the curriculum: refinement 0 (if stage > 0), babble + train, refinements."""
    b = body_mod.load_case(cfg, case)
    target = task_trajectory(cfg, task, case, seed, backward=False, dt=b.dt)
    params = train_params(cfg)
    lc = cfg["learn"]
    attempts: list[Attempt] = []

    def run(refinement: int) -> Attempt:
        t0 = time.perf_counter()
        W, bias = im.to_affine(model)
        trial = attempt(cfg, W, bias, conf, case, target,
                        f"{task} attempt, case {case!r} refinement {refinement}")
        timing.sim_s += time.perf_counter() - t0
        a = Attempt(stage, case, refinement, *score(cfg, target, trial), trial, target)
        attempts.append(a)
        return a

    def train(epochs: int, tag: int) -> None:
        t0 = time.perf_counter()
        im.train_rows(model, data.rows, epochs, params,
                      seed=int(rng(seed, "train", case, tag).integers(2**31)))
        timing.train_s += time.perf_counter() - t0

    if stage > 0:
        run(0)
    data.add(babbling)
    train(cfg["ann"]["epochs_babble"], 0)
    for r in range(1, lc["refinements"] + 2):
        a = run(r)
        if r <= lc["refinements"]:
            data.add(a.trial)
            train(cfg["ann"]["epochs_refine"], r)
    return attempts


@dataclass
class CurriculumResult:
    """``reference``: the backward test of the least-squares reference map (``reference_map``)."""

    forward: list[Attempt]
    backward: list[Attempt]
    model: im.InverseMap
    timing: Timing
    reference: list[Attempt]


def reference_map(model: im.InverseMap, data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares affine map with the model's inputs and leg structure on all data so far.

    At the end of a curriculum ``data`` holds exactly the rows of the final training.
    """
    return im.least_squares_affine(data.rows, model.spec)


def new_model(cfg: dict, conf: Configuration, scale: np.ndarray, seed: int, curriculum: str,
              task: str) -> im.InverseMap:
    return im.InverseMap(net_spec(cfg, conf), scale, net_seed(seed, curriculum, task, conf))


def run_curriculum(cfg: dict, curriculum: str, task: str, conf: Configuration, seed: int,
                   babblings: dict[str, Trial] | None = None,
                   scale: np.ndarray | None = None) -> CurriculumResult:
    """The whole curriculum in one process (library use, tests and the benchmark)."""
    timing = Timing()
    cases = list(cfg["curricula"][curriculum])
    t0 = time.perf_counter()
    if scale is None:
        scale = input_scale(scaling_babble(cfg, curriculum, seed))
    babblings = dict(babblings or {})
    for c in cases:
        if c not in babblings:
            babblings[c] = babble(cfg, c, seed)
    timing.sim_s += time.perf_counter() - t0
    model = new_model(cfg, conf, scale, seed, curriculum, task)
    data = Dataset()
    forward: list[Attempt] = []
    for stage, case in enumerate(cases):
        forward += learn_case(cfg, model, data, conf, task, case, stage, seed, babblings[case],
                              timing)
    t0 = time.perf_counter()
    back = backward(cfg, *im.to_affine(model), conf, task, cases, seed)
    ref = backward(cfg, *reference_map(model, data), conf, task, cases, seed,
                   diverged_as_nan=True)
    timing.sim_s += time.perf_counter() - t0
    return CurriculumResult(forward, back, model, timing, ref)
