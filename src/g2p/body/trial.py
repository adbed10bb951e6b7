"""A trial's per-step record and its dataset format (writer and reader side by side).

Kept free of MuJoCo so that jobs reading or writing records (tables, figures, the backward
test's inputs) do not import the simulator.

The dataset has one row per step: ``time`` (float64, s), then float32 columns ``q_*``,
``dq_*``, ``ddq_*`` (the controlled joints in the body's ``Layout`` order: the quadruped's 8
leg joints), ``touch_*`` (one per limb: the quadruped's 4 feet; none on a body without touch
sensors), ``act_*`` (the muscles: the quadruped's 12), then one ``qpos_<joint>`` column per
coordinate of ``MjData.qpos`` (before the step) that is not a controlled joint: on the floor
``qpos_rootx``, ``qpos_rootz``, ``qpos_root_pitch``, ``qpos_root_roll``; none in ``air``, whose
root is fixed. With ``q_*`` they
are the full generalized position, stored once: ``frame_qpos(df, joints)`` rebuilds it in
MuJoCo's order, so a viewer can replay the trial by setting ``qpos`` and calling
``mj_forward``. Which joint each qpos index belongs to is in the provenance metadata
(``g2p.io.read_meta(path)``) under ``qpos_joints``: a mapping case -> list of joint names, one
per qpos index (``name[k]`` for a joint with several coordinates). In a file holding several
cases, the ``qpos_*`` columns a case does not have are null.

Babbling files (the inverse map's training data) keep every column. Attempt records
(``tables.attempts_frame``: the stages' and the backward tests' per-step records) leave out
the velocities and accelerations, which the angles determine: ``derived_dq`` and
``derived_ddq`` rebuild them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io
from g2p.names import Layout

QPOS_PREFIX = "qpos_"
#: Provenance key: case -> joint name per qpos index.
QPOS_META_KEY = "qpos_joints"


def qpos_column(joint: str, layout: Layout) -> str:
    """The column holding the qpos coordinate named ``joint``: a controlled joint's is its
    ``q_*`` (recorded once), any other (the root's) is ``qpos_<joint>``."""
    return f"q_{joint}" if joint in layout.joint_names else f"{QPOS_PREFIX}{joint}"


def root_qpos(joints: Sequence[str], layout: Layout) -> list[tuple[int, str]]:
    """(qpos index, column) of the coordinates that are not controlled joints, in qpos order."""
    return [(i, qpos_column(n, layout)) for i, n in enumerate(joints)
            if n not in layout.joint_names]


def frame_qpos(df: pl.DataFrame, joints: Sequence[str], layout: Layout) -> np.ndarray:
    """(rows, nq) float64 full generalized position from a record's ``q_*`` and ``qpos_*``
    columns, in the order ``joints`` (the file's ``qpos_joints`` entry of the case).

    Raises KeyError naming the missing columns.
    """
    cols = [qpos_column(n, layout) for n in joints]
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise KeyError(f"no column {', '.join(missing)}")
    return df.select(cols).to_numpy().astype(np.float64)


@dataclass
class Trial:
    """One trial's per-step record, arrays in the orders of the body's ``layout``.

    ``qpos`` is MuJoCo's full generalized position before each step and ``qpos_joints`` the
    joint each of its columns belongs to (empty when read from a file: the names live in the
    file's metadata).
    """

    time: np.ndarray  # (T,)
    q: np.ndarray  # (T, joints): the quadruped's 8
    dq: np.ndarray
    ddq: np.ndarray
    touch: np.ndarray  # (T, limbs with touch): the quadruped's 4, none without sensors
    act: np.ndarray  # (T, muscles): the quadruped's 12
    torso_z: np.ndarray  # (T,) height of the torso centre (0 where the root is fixed)
    qpos: np.ndarray  # (T, nq)
    qpos_joints: tuple[str, ...]
    layout: Layout

    def matrix(self) -> np.ndarray:
        """(T, len(layout.trial_cols)) float64, columns as ``layout.trial_cols``."""
        return np.column_stack([self.time, self.q, self.dq, self.ddq, self.touch, self.act])

    def columns(self) -> dict[str, np.ndarray]:
        m = self.matrix()
        return {c: m[:, i] for i, c in enumerate(self.layout.trial_cols)}

    def __len__(self) -> int:
        return len(self.time)


def qpos_meta(trials: Iterable[tuple[str, Trial]]) -> dict:
    """The metadata entry naming each qpos index's joint, per case: ``{QPOS_META_KEY: ...}``."""
    return {QPOS_META_KEY: {case: list(t.qpos_joints) for case, t in trials}}


def trial_frame(trial: Trial, **labels) -> pl.DataFrame:
    """A trial's per-step record as a table (float32 signals), with constant label columns."""
    cols = {k: v.astype(np.float32) for k, v in trial.columns().items()}
    cols["time"] = trial.time.astype(np.float64)
    cols.update({c: trial.qpos[:, i].astype(np.float32)
                 for i, c in root_qpos(trial.qpos_joints, trial.layout)})
    df = pl.DataFrame(cols)
    if labels:
        df = df.with_columns([pl.lit(v).alias(k) for k, v in labels.items()]).select(
            [*labels, *cols])
    return df


def _per_trial(expr: pl.Expr, keys: list[str]) -> pl.Expr:
    return expr.over(keys) if keys else expr


def derived_dq(df: pl.DataFrame, dt: float, layout: Layout,
               by: Sequence[str] = ("stage", "case", "refinement")) -> pl.DataFrame:
    """``df`` with the ``dq_*`` columns an attempt record leaves out, from its ``q_*``.

    MuJoCo's integrators (Euler and the implicit ones) update a hinge's position with the
    new velocity, ``q[t+1] = q[t] + dt * dq[t+1]``, so ``dq[t] = (q[t] - q[t-1]) / dt``
    within each trial (rows grouped by ``by`` where present); a trial starts at rest (a
    fresh ``MjData``), so the first row's is 0. From the float32 angles this equals the
    simulator's velocity to within one float32 ulp of the angle over ``dt`` (about 2.4e-5
    rad/s for angles below 1 rad at 2.5 ms), not to the velocity's own float32 rounding.
    """
    keys = [k for k in by if k in df.columns]
    exprs = []
    for q, dq in zip(layout.q_cols, layout.dq_cols, strict=True):
        angle = pl.col(q).cast(pl.Float64)
        step = _per_trial(angle - angle.shift(1), keys).truediv(dt).fill_null(0.0)
        exprs.append(step.cast(pl.Float32).alias(dq))
    return df.with_columns(exprs)


def derived_ddq(df: pl.DataFrame, dt: float, layout: Layout,
                by: Sequence[str] = ("stage", "case", "refinement")) -> pl.DataFrame:
    """``df`` with the ``ddq_*`` columns an attempt record leaves out, from its ``dq_*``
    (derived first with ``derived_dq`` where the record has none, as attempt records do).

    The forward difference ``(dq[t+1] - dq[t]) / dt`` within each trial (rows grouped by
    ``by`` where present), as the simulator computes it but from float32 velocities; the
    last step of each trial has no next velocity and gets null.
    """
    if not set(layout.dq_cols) <= set(df.columns):
        df = derived_dq(df, dt, layout, by)
    keys = [k for k in by if k in df.columns]
    exprs = [_per_trial(pl.col(dq).shift(-1) - pl.col(dq), keys).truediv(dt).alias(ddq)
             for dq, ddq in zip(layout.dq_cols, layout.ddq_cols, strict=True)]
    return df.with_columns(exprs)


def trial_from_frame(df: pl.DataFrame, layout: Layout, qpos_joints: Sequence[str] = ()) -> Trial:
    """Rebuild a Trial of a body with ``layout`` from its dataset (as written by
    ``trial_frame``, one case); its generalized position needs the case's ``qpos_joints``
    (empty: no qpos)."""

    def arr(cols):
        if not cols:
            return np.zeros((len(df), 0))
        return df.select(cols).to_numpy().astype(np.float64)

    lay = layout
    qpos = frame_qpos(df, qpos_joints, lay) if qpos_joints else np.zeros((len(df), 0))
    return Trial(time=df["time"].to_numpy(), q=arr(lay.q_cols), dq=arr(lay.dq_cols),
                 ddq=arr(lay.ddq_cols), touch=arr(lay.touch_cols), act=arr(lay.act_cols),
                 torso_z=np.zeros(len(df)), qpos=qpos, qpos_joints=tuple(qpos_joints),
                 layout=lay)


def write_trial(trial: Trial, path: str | Path, meta: dict, case: str) -> None:
    """One trial of ``case`` (babbling) with its provenance and qpos joint names."""
    io.write_parquet(trial_frame(trial), path, {**meta, **qpos_meta([(case, trial)])})


def read_trial(path: str | Path, layout: Layout) -> Trial:
    """A one-case trial file (babbling) of a body with ``layout``, its generalized position
    included."""
    joints = list((io.read_meta(path).get(QPOS_META_KEY) or {}).values())
    return trial_from_frame(io.read_parquet(path), layout,
                            joints[0] if len(joints) == 1 else ())
