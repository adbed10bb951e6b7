"""A trial's per-step record and its dataset format (writer and reader side by side).

Kept free of MuJoCo so that jobs reading or writing records (tables, figures, the backward
test's inputs) do not import the simulator.

The dataset has one row per step: ``time`` (float64, s), then float32 columns ``q_*``,
``dq_*``, ``ddq_*`` (8 leg joints, ``layout.JOINT_NAMES`` order), ``touch_*`` (4 feet),
``act_*`` (12 muscles), then ``qpos_0`` ... ``qpos_{nq-1}``: the full generalized position
``MjData.qpos`` of the case's model before the step (root joints included on the floor), so a
viewer can replay the trial by setting ``qpos`` and calling ``mj_forward``. ``nq`` depends on
the case (8 in ``air``, whose root is fixed; 12 on the floor: ``rootx``, ``rootz``,
``root_pitch``, ``root_roll``, then the 8 leg joints). Which joint each index belongs to is in
the provenance metadata (``g2p.io.read_meta(path)``) under ``qpos_joints``: a mapping case ->
list of joint names, one per qpos index (``name[k]`` for a joint with several coordinates). In a
file holding several cases, the ``qpos_*`` columns a case does not have are null.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io
from g2p.layout import ACT_COLS, DDQ_COLS, DQ_COLS, Q_COLS, TOUCH_COLS, TRIAL_COLS

QPOS_PREFIX = "qpos_"
#: Provenance key: case -> joint name per qpos index.
QPOS_META_KEY = "qpos_joints"


def qpos_cols(nq: int) -> tuple[str, ...]:
    """The full generalized position's columns, ``qpos_0`` ... ``qpos_{nq-1}``."""
    return tuple(f"{QPOS_PREFIX}{i}" for i in range(nq))


@dataclass
class Trial:
    """One trial's per-step record, arrays in the orders of ``g2p.layout``.

    ``qpos`` is MuJoCo's full generalized position before each step and ``qpos_joints`` the
    joint each of its columns belongs to (empty when read from a file: the names live in the
    file's metadata).
    """

    time: np.ndarray  # (T,)
    q: np.ndarray  # (T, 8)
    dq: np.ndarray
    ddq: np.ndarray
    touch: np.ndarray  # (T, 4)
    act: np.ndarray  # (T, 12)
    torso_z: np.ndarray  # (T,) height of the torso centre (0 where the root is fixed)
    qpos: np.ndarray  # (T, nq)
    qpos_joints: tuple[str, ...]

    def matrix(self) -> np.ndarray:
        """(T, len(TRIAL_COLS)) float64, columns as ``layout.TRIAL_COLS``."""
        return np.column_stack([self.time, self.q, self.dq, self.ddq, self.touch, self.act])

    def columns(self) -> dict[str, np.ndarray]:
        m = self.matrix()
        return {c: m[:, i] for i, c in enumerate(TRIAL_COLS)}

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
                 for i, c in enumerate(qpos_cols(trial.qpos.shape[1]))})
    df = pl.DataFrame(cols)
    if labels:
        df = df.with_columns([pl.lit(v).alias(k) for k, v in labels.items()]).select(
            [*labels, *cols])
    return df


def frame_qpos_cols(df: pl.DataFrame) -> list[str]:
    """The ``qpos_*`` columns of a dataset, in index order."""
    return sorted((c for c in df.columns if c.startswith(QPOS_PREFIX)),
                  key=lambda c: int(c[len(QPOS_PREFIX):]))


def trial_from_frame(df: pl.DataFrame) -> Trial:
    """Rebuild a Trial from its dataset (as written by ``trial_frame``, one case)."""

    def arr(cols):
        if not cols:
            return np.zeros((len(df), 0))
        return df.select(cols).to_numpy().astype(np.float64)

    return Trial(time=df["time"].to_numpy(), q=arr(Q_COLS), dq=arr(DQ_COLS), ddq=arr(DDQ_COLS),
                 touch=arr(TOUCH_COLS), act=arr(ACT_COLS), torso_z=np.zeros(len(df)),
                 qpos=arr(frame_qpos_cols(df)), qpos_joints=())


def write_trial(trial: Trial, path: str | Path, meta: dict, case: str) -> None:
    """One trial of ``case`` (babbling) with its provenance and qpos joint names."""
    io.write_parquet(trial_frame(trial), path, {**meta, **qpos_meta([(case, trial)])})


def read_trial(path: str | Path) -> Trial:
    return trial_from_frame(io.read_parquet(path))
