"""A trial's per-step record and its dataset format (writer and reader side by side).

Kept free of MuJoCo so that jobs reading or writing records (tables, figures, the backward
test's inputs) do not import the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io
from g2p.layout import ACT_COLS, DDQ_COLS, DQ_COLS, Q_COLS, TOUCH_COLS, TRIAL_COLS


@dataclass
class Trial:
    """One trial's per-step record, arrays in the orders of ``g2p.layout``."""

    time: np.ndarray  # (T,)
    q: np.ndarray  # (T, 8)
    dq: np.ndarray
    ddq: np.ndarray
    touch: np.ndarray  # (T, 4)
    act: np.ndarray  # (T, 12)
    torso_z: np.ndarray  # (T,) height of the torso centre (0 where the root is fixed)

    def matrix(self) -> np.ndarray:
        """(T, len(TRIAL_COLS)) float64, columns as ``layout.TRIAL_COLS``."""
        return np.column_stack([self.time, self.q, self.dq, self.ddq, self.touch, self.act])

    def columns(self) -> dict[str, np.ndarray]:
        m = self.matrix()
        return {c: m[:, i] for i, c in enumerate(TRIAL_COLS)}

    def __len__(self) -> int:
        return len(self.time)


def trial_frame(trial: Trial, **labels) -> pl.DataFrame:
    """A trial's per-step record as a table (float32 signals), with constant label columns."""
    cols = {k: v.astype(np.float32) for k, v in trial.columns().items()}
    cols["time"] = trial.time.astype(np.float64)
    df = pl.DataFrame(cols)
    if labels:
        df = df.with_columns([pl.lit(v).alias(k) for k, v in labels.items()]).select(
            [*labels, *cols])
    return df


def trial_from_frame(df: pl.DataFrame) -> Trial:
    """Rebuild a Trial from its dataset (as written by ``trial_frame``)."""

    def arr(cols):
        return df.select(cols).to_numpy().astype(np.float64)

    return Trial(time=df["time"].to_numpy(), q=arr(Q_COLS), dq=arr(DQ_COLS), ddq=arr(DDQ_COLS),
                 touch=arr(TOUCH_COLS), act=arr(ACT_COLS), torso_z=np.zeros(len(df)))


def write_trial(trial: Trial, path: str | Path, meta: dict) -> None:
    io.write_parquet(trial_frame(trial), path, meta)


def read_trial(path: str | Path) -> Trial:
    return trial_from_frame(io.read_parquet(path))
