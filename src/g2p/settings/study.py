"""The study's settings: tasks, babbling, the inverse map, feedback, learning, the study's grid,
the audit, the injury study and its plan, and the paper's numbers."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, replace

from g2p.config import ConfigError, Configuration, check_activation, check_data_policy
from g2p.settings.body import Case


@dataclass(frozen=True)
class JointBox:
    """One joint's task box (an MJCF body's ``task.<t>.joints.<joint>``): its range, rad or m,
    and for the cyclical task its phase."""

    range: tuple[float, float]
    phase_rad: float = 0.0


@dataclass(frozen=True)
class Cyclical:
    duration_s: float
    frequency_hz: float
    phase_rad: float
    thigh_range: tuple[float, float]
    shin_range: tuple[float, float]
    name: str = "cyclical"
    joints: Mapping[str, JointBox] | None = None  # an MJCF body's boxes, joint by joint


@dataclass(frozen=True)
class P2P:
    duration_s: float
    n_targets: int
    thigh_range: tuple[float, float]
    shin_range: tuple[float, float]
    smoothing_s: float
    smoothing: str = "moving_average"  # or "filtfilt": forward and backward (the authors')
    refilter_second_pair: bool = False  # RF and LB: the first pair's targets smoothed again
    thigh_targets: str = "per_case"  # or "per_run": the same in every case and backward
    name: str = "p2p"
    joints: Mapping[str, JointBox] | None = None  # an MJCF body's boxes, joint by joint


Task = Cyclical | P2P


@dataclass(frozen=True)
class Tasks:
    cyclical: Cyclical
    p2p: P2P

    def __getitem__(self, name: str) -> Task:
        if name not in TASKS:
            raise ConfigError(f"unknown task {name!r}; allowed: {list(TASKS)}")
        return getattr(self, name)


#: The study's tasks, in one place (the config's ``task:`` keys; the schema is checked against it).
TASKS: tuple[str, ...] = ("cyclical", "p2p")


@dataclass(frozen=True)
class Babble:
    duration_s: float
    switch_rate_hz: float
    low: float
    high: float


@dataclass(frozen=True)
class NonlinearAnn:
    """What a tanh or logistic net trains with in place of the linear net's numbers: its hidden
    sizes, minibatch size and epochs (chosen on design seeds, docs/design.md pass 4). A linear
    net's numbers are the paper's, which a nonlinear net need not share: its training takes
    gradient steps on rows, not on moments."""

    hidden_single: int
    hidden_multi: int
    batch_size: int
    epochs_babble: int
    epochs_refine: int


@dataclass(frozen=True)
class Ann:
    hidden_single: int
    hidden_multi: int
    lr: float
    val_fraction: float
    patience: int
    batch_size: int
    batch_block: int  # rows that stay together in every minibatch of a training call
    epochs_babble: int
    epochs_refine: int
    single_row_stride: int = 1  # the single net trains on every n-th row of its split
    keep_start: bool = True  # the starting weights are a candidate for the kept ones
    reset_optimizer: bool = False  # every training call starts Adam afresh
    activation: str = "linear"  # the map's form of a configuration that names none
    nonlinear: NonlinearAnn | None = None  # a nonlinear net's numbers (None: the ones above)

    def __post_init__(self) -> None:
        check_activation(self.activation)

    def of(self, activation: str) -> Ann:
        """The settings a net of ``activation`` trains with: a nonlinear one takes its hidden
        sizes, minibatch size and epochs from ``nonlinear`` (when set)."""
        check_activation(activation)
        if activation == "linear" or self.nonlinear is None:
            return replace(self, activation=activation)
        return replace(self, activation=activation, **dataclasses.asdict(self.nonlinear))


@dataclass(frozen=True)
class Ceiling:
    """The learnable-ceiling reference (``g2p.learning.ceiling``): of the runs of ``seeds``, a
    nonlinear net of ``hidden_units`` trained on the run's final rows until its validation
    loss stops falling, at most ``max_epochs``."""

    seeds: tuple[int, ...]
    activation: str
    hidden_units: int
    max_epochs: int
    batch_size: int


@dataclass(frozen=True)
class Feedback:
    kp: float
    ki: float
    kd: float

    @property
    def gains(self) -> tuple[float, float, float]:
        return (self.kp, self.ki, self.kd)


@dataclass(frozen=True)
class DataPolicy:
    """Which of the rows gathered so far a retraining reads (``learn.data``; a configuration's
    ``data`` picks the policy, these its numbers): ``keep_all`` every row (the paper's),
    ``window`` the newest ``window_rows`` only, ``decay`` every row weighted by
    0.5 ** (age / ``half_life_rows``), the age in rows counted back from the newest. The
    policy of a configuration that names none is ``policy``."""

    policy: str = "keep_all"
    window_rows: int | None = None
    half_life_rows: float | None = None

    def __post_init__(self) -> None:
        check_data_policy(self.policy, self.window_rows, self.half_life_rows)

    def of(self, policy: str) -> DataPolicy:
        """The policy ``policy`` with these numbers (a configuration's own ``data``)."""
        return replace(self, policy=policy)


@dataclass(frozen=True)
class Learn:
    refinements: int
    scaling_case: str
    error_window: float
    keep_every_attempt: bool  # per-step records of every attempt, not only first and last
    scaling_babbling: str = "per_run"  # or "shared": one babbling (scaling_seed) for all runs
    scaling_seed: int = 0
    touch_scale: str = "per_sensor"  # or "mean": the four touch inputs by one spread
    targets: str = "applied"  # or "raw": attempts train on the net's unclipped outputs
    data: DataPolicy = DataPolicy()  # the rows a retraining reads (default: every row)


@dataclass(frozen=True)
class Study:
    curricula: tuple[str, ...]
    tasks: tuple[str, ...]
    configurations: tuple[Configuration, ...]


@dataclass(frozen=True)
class Audit:
    n_postures: int
    hold_s: float
    grid: int
    limit_margin: float
    seed: int


@dataclass(frozen=True)
class InjuryStudy:
    """The injury analysis (``injury:``, config/injury.yaml): which curriculum is injured,
    which is its control, the recovery tolerance and the tests' margin and level, and the
    refinement budget of the stages from the onset on (None: ``learn.refinements``)."""

    curriculum: str
    control: str
    tolerance: float
    margin: float
    alpha: float
    refinements: int | None = None


@dataclass(frozen=True)
class InjuryPlan:
    """The injury study's plan, read off the config: which stages are injured, which not.

    ``baseline_stage`` is the last stage before the first injured one (the healthy floor
    stage): its last attempt is every recovery's reference and its checkpoint is
    backward-tested against the final map. ``healthy_cases`` are the backward test's cases
    without an injury.
    """

    curriculum: str
    control: str
    onset: int
    baseline_stage: int
    baseline_case: str
    stages: tuple[str, ...]  # the injury curriculum's cases, stage by stage
    control_stages: tuple[str, ...]
    healthy_cases: tuple[str, ...]
    tolerance: float
    margin: float
    alpha: float
    refinements: int | None = None  # every post-onset stage's budget (None: learn's)

    @property
    def post_onset(self) -> tuple[int, ...]:
        return tuple(range(self.onset, len(self.stages)))

    def refinements_at(self, curriculum: str, stage: int, default: int) -> int:
        """The refinements of ``stage`` of ``curriculum``: this plan's budget for a stage from
        the onset on of the injury curriculum or its control, when it has one; ``default``
        (``learn.refinements``) for every other stage and curriculum."""
        injured = curriculum in (self.curriculum, self.control) and stage >= self.onset
        return self.refinements if injured and self.refinements is not None else default


def injury_plan(study: InjuryStudy, curricula: Mapping[str, tuple[str, ...]],
           cases: Mapping[str, Case]) -> InjuryPlan:
    """The layout of the injury study named by the config's ``injury`` section.

    Raises ConfigError naming the key when the curricula cannot be compared: no injured stage,
    an injury at the first stage (no healthy reference), a control of another length, or a
    control with an injury.
    """
    for key in ("curriculum", "control"):
        if getattr(study, key) not in curricula:
            raise ConfigError(f"config key 'injury.{key}': {getattr(study, key)!r} is not a "
                              f"curriculum; allowed: {sorted(curricula)}")
    order, control = curricula[study.curriculum], curricula[study.control]
    injured = [i for i, c in enumerate(order) if cases[c].injury is not None]
    if not injured:
        raise ConfigError(f"config key 'injury.curriculum': {study.curriculum!r} has no injured "
                          "case (a case with 'injury')")
    onset = injured[0]
    if onset == 0:
        raise ConfigError(f"config key 'injury.curriculum': {study.curriculum!r} starts injured; "
                          "allowed: a curriculum with a healthy stage before the injury")
    if len(control) != len(order):
        raise ConfigError(f"config key 'injury.control': {study.control!r} has {len(control)} "
                          f"stages, the injury curriculum {len(order)}; allowed: the same number")
    if any(cases[c].injury is not None for c in control):
        raise ConfigError(f"config key 'injury.control': {study.control!r} names an injured "
                          "case; allowed: healthy cases only")
    tested = dict.fromkeys(order)
    return InjuryPlan(curriculum=study.curriculum, control=study.control, onset=onset,
                  baseline_stage=onset - 1, baseline_case=order[onset - 1], stages=tuple(order),
                  control_stages=tuple(control),
                  healthy_cases=tuple(c for c in tested if cases[c].injury is None),
                  tolerance=study.tolerance, margin=study.margin, alpha=study.alpha,
                  refinements=study.refinements)


@dataclass(frozen=True)
class Replication:
    tolerance: float
    resamples: int
    seed: int


@dataclass(frozen=True)
class Paper:
    authors_median_deg: Mapping[str, Mapping[str, float]] | None  # best configuration, E2H
    authors_worst_median_deg: Mapping[str, Mapping[str, float]] | None
    replication: Replication

    @property
    def authors(self) -> dict[str, Mapping[str, Mapping[str, float]] | None]:
        return {"best": self.authors_median_deg, "worst": self.authors_worst_median_deg}


