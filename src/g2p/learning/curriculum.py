"""The G2P learning loop: babble, train, then refine on every attempt, case after case.

One curriculum, one configuration (feedback, tactile, ANN) and one seed. For each case in the
curriculum's order: test the current model (refinement 0, every case but the first), add that
case's babbling to all data so far and retrain (warm start), then attempt the task and refine
``refinements`` times, each attempt's data added and the map retrained. An unannounced stage
(``settings.stage_babbles``) skips the test and the babbling: its attempt 1 is the map it
carried over, on the changed body. Afterwards the frozen final model attempts every case's
task once more (backward generalization).

Every random draw comes from ``config.rng(seed, purpose...)``: the babbling of a case depends
only on (seed, case), so every configuration, task and curriculum sees the same babbling; the
p2p targets depend on (seed, case) for the forward attempts and on (seed, 'backward', case)
for the backward test; the net's initial weights on (seed, curriculum, task, configuration).
A case a curriculum repeats gets, at its k-th repeat, streams of its own (key 'repeat', k).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from g2p.body.cases import load_case
from g2p.body.model import Body
from g2p.body.sim import Trial
from g2p.config import Configuration, rng
from g2p.learning import net
from g2p.learning.babble import babble, scaling_babble
from g2p.learning.moments import row_width
from g2p.learning.net import InverseMap, NetSpec, to_affine
from g2p.learning.nonlinear import NetWeights
from g2p.learning.perform import Attempt, Map, attempt, backward, score, task_trajectory
from g2p.learning.reference import least_squares_from_moments, row_moments
from g2p.learning.training import TrainParams, sample_rows, train_rows
from g2p.names import Layout
from g2p.settings import (
    Ann,
    DataPolicy,
    Settings,
    repeat_stream,
    repeats,
    stage_babbles,
    stage_key,
    stage_refinements,
)


@dataclass
class Timing:
    """Where a run's time went, and the MuJoCo steps it simulated per case (the floor's
    count: ``bench`` prices each case's steps at its bare ``mj_step`` time)."""

    sim_s: float = 0.0
    train_s: float = 0.0
    steps: dict[str, int] = field(default_factory=dict)

    def add_steps(self, case: str, trials: Sequence[Trial | None]) -> None:
        self.steps[case] = self.steps.get(case, 0) + sum(len(t) for t in trials if t)


class Dataset:
    """The samples gathered so far, as training rows (``training.sample_rows``), and which of
    them a retraining reads (``policy``, ``learn.data``).

    Rows are appended in place into a buffer that doubles when full, so each retraining
    reads a view of the data instead of re-concatenating it. With ``keep_all`` (the paper's)
    ``rows`` is every row so far and their second moments (``reference.row_moments``) are kept
    up to date as rows arrive, so the least-squares reference costs nothing per sample. With
    ``window`` ``rows`` is the newest ``window_rows``; with ``decay`` every row, each with a
    ``weights`` entry 0.5 ** (age / ``half_life_rows``) (the newest 1). Whatever reads the
    rows (the training and its validation split, the least-squares reference's ``moments``,
    the learnable ceiling) reads these rows and weights.
    """

    def __init__(self, layout: Layout, policy: DataPolicy | None = None) -> None:
        self.width = row_width(layout)
        self.policy = DataPolicy() if policy is None else policy
        self._rows = torch.empty((0, self.width), dtype=torch.float32)
        self.n = 0
        self._moments = np.zeros((self.width, self.width))

    def add(self, trial: Trial) -> None:
        X, Y = samples(trial)
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
            raise ValueError("a trial's samples are not finite")
        self.add_rows(sample_rows(X, Y))

    def add_rows(self, new: torch.Tensor) -> None:
        """Append rows given as ``sample_rows`` (float32, (N, ``width``))."""
        if new.ndim != 2 or new.shape[1] != self.width or new.dtype != torch.float32:
            raise ValueError(f"rows must be float32 of shape (N, {self.width}), got "
                             f"{new.dtype} {tuple(new.shape)}")
        if self.n + len(new) > len(self._rows):
            grown = torch.empty((max(2 * len(self._rows), self.n + len(new)), self.width),
                                dtype=torch.float32)
            grown[: self.n] = self._rows[: self.n]
            self._rows = grown
        self._rows[self.n : self.n + len(new)] = new
        self.n += len(new)
        if self.policy.policy == "keep_all":
            self._moments += row_moments(new)

    @property
    def rows(self) -> torch.Tensor:
        """The rows a retraining reads: every row so far, or the newest ``window_rows``."""
        if self.policy.policy == "window":
            return self._rows[max(0, self.n - int(self.policy.window_rows)) : self.n]
        return self._rows[: self.n]

    @property
    def weights(self) -> np.ndarray | None:
        """Each of ``rows``' weight in the loss (None: 1 each), float64."""
        if self.policy.policy != "decay":
            return None
        age = np.arange(self.n - 1, -1, -1, dtype=np.float64)
        return 0.5 ** (age / float(self.policy.half_life_rows))

    @property
    def moments(self) -> np.ndarray:
        """The (weighted) second moments of ``rows``, the least-squares reference's input."""
        if self.policy.policy == "keep_all":
            return self._moments
        return row_moments(self.rows, self.weights)


def samples(trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-map samples of a trial: inputs (q, dq, ddq, previous touch) -> activations.

    The touch input is the previous step's reading (0 at the first step), as in the loop.
    """
    touch_prev = np.vstack([np.zeros((1, trial.touch.shape[1])), trial.touch[:-1]])
    X = np.hstack([trial.q, trial.dq, trial.ddq, touch_prev]).astype(np.float32)
    return X, trial.act.astype(np.float32)


def input_scale(trial: Trial, touch_scale: str = "per_sensor") -> np.ndarray:
    """The spread of each input over a babbling (``net.input_scale``); with ``touch_scale``
    ``mean`` the touch inputs share one, the mean of their spreads (1 if it is 0), as
    in the authors' code."""
    X = samples(trial)[0]
    scale = net.input_scale(X)
    n_kin = trial.layout.n_kinematic_inputs
    if touch_scale == "mean" and trial.layout.has_touch:
        touch = np.std(X[:, n_kin:].astype(np.float64), axis=0).mean()
        scale[n_kin:] = touch if np.isfinite(touch) and touch > 0 else 1.0
    return scale


def net_spec(ann: Ann, conf: Configuration, layout: Layout) -> NetSpec:
    """The net of a configuration: its structure, and its map's form with that form's sizes."""
    ann = ann.of(conf.activation)
    return NetSpec(ann=conf.ann, tactile=conf.tactile, hidden_single=ann.hidden_single,
                   hidden_multi=ann.hidden_multi, layout=layout, activation=conf.activation)


def controls_map(model: InverseMap) -> Map:
    """What a trial runs of the model: a linear net's affine export, a nonlinear net's
    weights (``perform.attempt`` dispatches on the form)."""
    return to_affine(model) if model.spec.linear else NetWeights.of(model)


def train_params(ann: Ann, conf: Configuration) -> TrainParams:
    """A configuration's training settings; ``batch_block`` is the linear net's only (a
    nonlinear net reshuffles every row, ``training._train_gradient``)."""
    ann = ann.of(conf.activation)
    return TrainParams(lr=ann.lr, val_fraction=ann.val_fraction, patience=ann.patience,
                       batch_size=ann.batch_size,
                       batch_block=ann.batch_block if conf.linear else 1,
                       row_stride=ann.single_row_stride if conf.ann == "single" else 1,
                       keep_start=ann.keep_start, reset_optimizer=ann.reset_optimizer)


def net_seed(seed: int, curriculum: str, task: str, conf: Configuration) -> int:
    return int(rng(seed, "net", curriculum, task, conf.name).integers(2**31))


def learn_case(settings: Settings, body: Body, model: InverseMap, data: Dataset,
               conf: Configuration, task: str, stage: int, seed: int, babbling: Trial | None,
               timing: Timing, repeat: int = 0, refinements: int | None = None) -> list[Attempt]:
    """One case of the curriculum: refinement 0 (if stage > 0), babble + train, refinements.

    ``babbling`` None: an unannounced stage, which neither tests the map first nor babbles;
    its attempt 1 is the map the stage before left, on this body, then the refinements as
    after a babbling (the same numbering: attempt r follows r - 1 refinements on this body).
    ``repeat``: how often this case came before in the curriculum (its own streams).
    ``refinements``: this stage's budget (None: ``learn.refinements``). Each training draws
    its stream by (seed, 'train', case, refinement), so a longer budget only appends attempts.
    """
    case = body.case
    more = repeat_stream(repeat)
    target = task_trajectory(settings.task[task], case, seed, backward=False, dt=body.dt,
                             layout=body.layout, stream=more)
    ann = settings.ann.of(conf.activation)
    n_refine = settings.learn.refinements if refinements is None else refinements
    params = train_params(ann, conf)
    attempts: list[Attempt] = []

    def run(refinement: int) -> Attempt:
        t0 = time.perf_counter()
        trial = attempt(body, controls_map(model), conf, settings.feedback, target,
                        f"{task} attempt, case {case!r} refinement {refinement}",
                        raw_act=settings.learn.targets == "raw")
        timing.sim_s += time.perf_counter() - t0
        timing.add_steps(case, [trial])
        a = Attempt(stage, case, refinement, *score(settings.learn.error_window, target, trial),
                    trial, target)
        attempts.append(a)
        return a

    def train(epochs: int, tag: int) -> None:
        t0 = time.perf_counter()
        train_rows(model, data.rows, epochs, params,
                   seed=int(rng(seed, "train", case, tag, *more).integers(2**31)),
                   weights=data.weights)
        timing.train_s += time.perf_counter() - t0

    if babbling is not None:
        if stage > 0:
            run(0)
        data.add(babbling)
        del babbling  # its rows are in ``data``: a stage holds no more than its own attempts
        train(ann.epochs_babble, 0)
    for r in range(1, n_refine + 2):
        a = run(r)
        if r <= n_refine:
            data.add(a.trial)
            train(ann.epochs_refine, r)
    return attempts


@dataclass
class CurriculumResult:
    """One run. ``reference_map``: the least-squares reference (``reference_map``) at the end;
    ``data``: the rows of the final training, which the learnable ceiling trains on;
    ``backward`` / ``reference``: the backward tests of the final map and of the reference
    (empty when the run was asked not to test)."""

    forward: list[Attempt]
    model: InverseMap
    timing: Timing
    reference_map: tuple[np.ndarray, np.ndarray]
    backward: list[Attempt]
    reference: list[Attempt]
    data: Dataset | None = None  # every row the final map trained on (the references' rows)


def reference_map(model: InverseMap, data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares affine map with the model's inputs and leg structure on the rows (and
    weights) the data policy keeps.

    At the end of a curriculum ``data`` holds exactly the rows of the final training.
    """
    return least_squares_from_moments(data.moments, model.spec)


def new_model(settings: Settings, conf: Configuration, scale: np.ndarray, seed: int,
              curriculum: str, task: str, layout: Layout) -> InverseMap:
    return InverseMap(net_spec(settings.ann, conf, layout), scale,
                      net_seed(seed, curriculum, task, conf))


#: Called after each stage of a curriculum with (stage, case, its attempts, the model, the
#: least-squares reference map on the data so far).
StageCallback = Callable[[int, str, list[Attempt], InverseMap,
                          tuple[np.ndarray, np.ndarray]], None]


#: A stage's babbling, or a function that reads it when its stage starts (an unannounced stage
#: has none).
Babbling = Trial | Callable[[], Trial]


def run_curriculum(settings: Settings, curriculum: str, task: str, conf: Configuration,
                   seed: int, babblings: Mapping[str, Babbling] | None = None,
                   scale: np.ndarray | None = None, on_stage: StageCallback | None = None,
                   backward_test: bool = True, keep_records: bool = True,
                   refinements: Sequence[int] | None = None) -> CurriculumResult:
    """One run: every case of the curriculum in order, then (optionally) the backward test.

    The pipeline passes the babblings of the stages that babble (keyed by
    ``settings.stage_key``; none of an unannounced stage; as readers, so a run
    holds one stage's babbling at a time, not the curriculum's) and the input scale it read
    from its inputs, writes each stage from ``on_stage`` and leaves the backward test to its
    own job; library use, the tests and the benchmark let it babble and test in process. The
    backward test covers ``settings.backward_cases(curriculum)``. ``keep_records=False``:
    once a stage is handed to ``on_stage``, its attempts in ``forward`` keep their errors and
    drop their per-step records (``trial`` None), so a run's memory holds one stage's records.
    ``refinements``: each stage's budget (None: ``settings.stage_refinements``).
    """
    timing = Timing()
    bodies = [load_case(settings, c.name) for c in settings.curriculum(curriculum)]
    reps = repeats([b.case for b in bodies])
    babbles = stage_babbles(settings, curriculum)
    if not babbles[0]:
        raise ValueError(f"curriculum {curriculum!r}: its first stage must babble")
    budget = tuple(stage_refinements(settings, curriculum) if refinements is None
                   else refinements)
    if len(budget) != len(bodies):
        raise ValueError(f"{len(budget)} refinement budgets for {len(bodies)} stages")
    t0 = time.perf_counter()
    if scale is None:
        scaling = scaling_babble(settings, curriculum, seed)
        timing.add_steps(settings.learn.scaling_case, [scaling])
        scale = input_scale(scaling, settings.learn.touch_scale)
    babblings = dict(babblings or {})
    for b, k, new in zip(bodies, reps, babbles, strict=True):
        if new and stage_key(b.case, k) not in babblings:
            babblings[stage_key(b.case, k)] = babble(settings, b, seed, *repeat_stream(k))
            timing.add_steps(b.case, [babblings[stage_key(b.case, k)]])
    timing.sim_s += time.perf_counter() - t0
    layout = bodies[0].layout
    model = new_model(settings, conf, scale, seed, curriculum, task, layout)
    data = Dataset(layout, settings.learn.data.of(conf.data))
    forward: list[Attempt] = []
    ref = None  # the reference on the data so far, fitted once per stage when asked for
    for stage, (body, k, n_refine, new) in enumerate(zip(bodies, reps, budget, babbles,
                                                         strict=True)):
        babbling = babblings.pop(stage_key(body.case, k)) if new else None
        attempts = learn_case(settings, body, model, data, conf, task, stage, seed,
                              babbling() if callable(babbling) else babbling, timing, repeat=k,
                              refinements=n_refine)
        if on_stage is not None:
            ref = reference_map(model, data)
            on_stage(stage, body.case, attempts, model, ref)
            if not keep_records:
                attempts = [replace(a, trial=None) for a in attempts]
        forward += attempts
    if ref is None:  # the last stage's reference is the run's: same rows, same structure
        ref = reference_map(model, data)
    back, ref_back = [], []
    if backward_test:
        t0 = time.perf_counter()
        tested = [load_case(settings, c.name) for c in settings.backward_cases(curriculum)]
        back = backward(settings, tested, controls_map(model), conf, task, seed)
        ref_back = backward(settings, tested, ref, conf, task, seed, diverged_as_nan=True)
        timing.sim_s += time.perf_counter() - t0
        for a in back + ref_back:
            timing.add_steps(a.case, [a.trial])
    return CurriculumResult(forward, model, timing, ref, back, ref_back, data)
