"""The result tables users load, in one place: their columns and how attempts become rows.

``forward``: one row per attempt of the learning loop; ``backward``: one row per case of the
frozen-model backward test, G2P's error beside the least-squares reference's; ``attempts``:
every attempt's per-step record with the desired angles beside the measured ones. The README's
paths table documents the same columns (the tests check against their own copy of it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import polars as pl

from g2p.layout import Q_COLS
from g2p.trial import qpos_cols, trial_frame

if TYPE_CHECKING:  # the schemas need no simulator
    from g2p.perform import Attempt

#: Columns that name one run: curriculum, task, configuration (3 factors), seed.
RUN_SCHEMA: dict[str, pl.DataType] = {
    "curriculum": pl.String(), "task": pl.String(), "feedback": pl.Boolean(),
    "tactile": pl.Boolean(), "ann": pl.String(), "seed": pl.Int64(),
}
FORWARD_SCHEMA: dict[str, pl.DataType] = {
    **RUN_SCHEMA, "stage": pl.Int64(), "case": pl.String(), "refinement": pl.Int64(),
    "rmse_rad": pl.Float64(), "rmse_rel": pl.Float64(),
}
BACKWARD_SCHEMA: dict[str, pl.DataType] = {
    **RUN_SCHEMA, "case": pl.String(), "rmse_rad": pl.Float64(), "rmse_rel": pl.Float64(),
    "lsq_rmse_rad": pl.Float64(), "lsq_rmse_rel": pl.Float64(),
}


def forward_frame(attempts: Sequence[Attempt], labels: dict) -> pl.DataFrame:
    """The forward-learning rows of one run (``labels``: the run's RUN_SCHEMA values)."""
    rows = [{**labels, "stage": a.stage, "case": a.case, "refinement": a.refinement,
             "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel} for a in attempts]
    return pl.DataFrame(rows, schema=FORWARD_SCHEMA)


def backward_frame(attempts: Sequence[Attempt], reference: Sequence[Attempt],
                   labels: dict) -> pl.DataFrame:
    """G2P's backward errors per case, beside the least-squares reference's (``lsq_*``)."""
    if [a.case for a in attempts] != [r.case for r in reference]:
        raise ValueError("the reference's backward test must cover the same cases in order")
    rows = [{**labels, "case": a.case, "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel,
             "lsq_rmse_rad": r.rmse_rad, "lsq_rmse_rel": r.rmse_rel}
            for a, r in zip(attempts, reference, strict=True)]
    return pl.DataFrame(rows, schema=BACKWARD_SCHEMA)


def attempts_frame(attempts: Sequence[Attempt]) -> pl.DataFrame:
    """Per-step records of several attempts, with the desired angles beside the measured.

    Cases with fewer generalized coordinates (``air``) get null ``qpos_*`` columns where
    the others have them, so that one file holds every case (``g2p.trial``).
    """
    nq = max(a.trial.qpos.shape[1] for a in attempts)
    frames = []
    for a in attempts:
        df = trial_frame(a.trial, stage=a.stage, case=a.case, refinement=a.refinement)
        des = {f"qdes_{c[2:]}": a.target.q[:, i].astype(np.float32)
               for i, c in enumerate(Q_COLS)}
        pad = {c: pl.lit(None, dtype=pl.Float32)
               for c in qpos_cols(nq)[a.trial.qpos.shape[1]:]}
        frames.append(df.with_columns(**pad, **des))
    return pl.concat(frames)
