"""The result tables users load, in one place: their columns and how attempts become rows.

``forward``: one row per attempt of the learning loop; ``backward``: one row per case of the
frozen-model backward test, G2P's error beside the least-squares reference's; ``attempts``:
every attempt's per-step record with the desired angles beside the measured ones. README.md's
paths table documents the same columns (the tests check against their own copy of it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import polars as pl

from g2p.body.trial import root_qpos, trial_frame

if TYPE_CHECKING:  # the schemas need no simulator
    from g2p.learning.perform import Attempt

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

#: The backward test of a stage's checkpoint: the backward columns plus the stage it ended
#: (``stage``, from 0, and that stage's case ``stage_case``).
STAGE_BACKWARD_SCHEMA: dict[str, pl.DataType] = {
    **BACKWARD_SCHEMA, "stage": pl.Int64(), "stage_case": pl.String(),
}


def labelled(schema: dict[str, pl.DataType], labels: dict) -> dict[str, pl.DataType]:
    """``schema`` with the map's form (``activation``) and the data policy (``data``) after
    ``ann`` when a run's ``labels`` carry them: a nonlinear map's run, a run of a policy other
    than ``keep_all``. A run of the paper's levels keeps the paper's columns, so such a study
    has the tables it always had (``stats.stack_runs`` fills the columns)."""
    extras = [c for c in ("activation", "data") if c in labels]
    if not extras:
        return schema
    out: dict[str, pl.DataType] = {}
    for k, v in schema.items():
        out[k] = v
        if k == "ann":
            out.update({c: pl.String() for c in extras})
    return out


def configuration_name(df: pl.DataFrame) -> pl.Expr:
    """Each row's configuration name (``Configuration.name``) from its label columns."""
    name = pl.format("fb{}-tac{}-{}", pl.col("feedback").cast(pl.Int8),
                     pl.col("tactile").cast(pl.Int8), pl.col("ann"))
    if "activation" in df.columns:
        name = (pl.when(pl.col("activation") == "linear").then(name)
                .otherwise(pl.format("{}-{}", name, pl.col("activation"))))
    if "data" in df.columns:
        name = (pl.when(pl.col("data") == "keep_all").then(name)
                .otherwise(pl.format("{}-{}", name, pl.col("data"))))
    return name


def forward_frame(attempts: Sequence[Attempt], labels: dict) -> pl.DataFrame:
    """The forward-learning rows of one run (``labels``: the run's RUN_SCHEMA values)."""
    rows = [{**labels, "stage": a.stage, "case": a.case, "refinement": a.refinement,
             "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel} for a in attempts]
    return pl.DataFrame(rows, schema=labelled(FORWARD_SCHEMA, labels))


def backward_frame(attempts: Sequence[Attempt], reference: Sequence[Attempt],
                   labels: dict) -> pl.DataFrame:
    """G2P's backward errors per case, beside the least-squares reference's (``lsq_*``)."""
    if [a.case for a in attempts] != [r.case for r in reference]:
        raise ValueError("the reference's backward test must cover the same cases in order")
    rows = [{**labels, "case": a.case, "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel,
             "lsq_rmse_rad": r.rmse_rad, "lsq_rmse_rel": r.rmse_rel}
            for a, r in zip(attempts, reference, strict=True)]
    return pl.DataFrame(rows, schema=labelled(BACKWARD_SCHEMA, labels))


#: The learnable-ceiling reference's backward test (``g2p.learning.ceiling``): one row per case.
CEILING_SCHEMA: dict[str, pl.DataType] = {
    **RUN_SCHEMA, "case": pl.String(), "rmse_rad": pl.Float64(), "rmse_rel": pl.Float64(),
    "epochs": pl.Int64(),
}


def ceiling_frame(attempts: Sequence[Attempt], labels: dict, epochs: int) -> pl.DataFrame:
    """The ceiling net's backward errors per case; ``epochs``: the epochs it trained."""
    rows = [{**labels, "case": a.case, "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel,
             "epochs": epochs} for a in attempts]
    return pl.DataFrame(rows, schema=labelled(CEILING_SCHEMA, labels))


def kept_records(attempts: Sequence[Attempt], every: bool) -> list[Attempt]:
    """The attempts of one case whose per-step record is kept (``learn.keep_every_attempt``).

    By default the first attempt after babbling (refinement 1) and the last one: what the
    case's learning started from and reached. Every attempt's errors stay in ``forward``.
    """
    if every or not attempts:
        return list(attempts)
    last = max(a.refinement for a in attempts)
    return [a for a in attempts if a.refinement in (1, last)]


def stage_backward_frame(backward: pl.DataFrame, stage: int, case: str) -> pl.DataFrame:
    """Backward rows of a stage's checkpoint, labelled with that stage (and its case)."""
    return backward.with_columns(stage=pl.lit(stage, pl.Int64()),
                                 stage_case=pl.lit(case, pl.String())).select(
        list(labelled(STAGE_BACKWARD_SCHEMA, dict.fromkeys(backward.columns))))


def attempts_frame(attempts: Sequence[Attempt]) -> pl.DataFrame:
    """Per-step records of several attempts, with the desired angles beside the measured.

    Cases without a root (``air``) get null ``qpos_*`` columns where the others have them, so
    that one file holds every case (``g2p.body.trial``). The joint velocities and accelerations
    are left out (a third of a record's bytes): the angles determine them, through the
    integrator's position update (``trial.derived_dq``, ``trial.derived_ddq``); the inverse
    map's training reads them from the babbling files and from the attempts in memory, never
    from these records.
    """
    roots = list(dict.fromkeys(c for a in attempts
                               for _, c in root_qpos(a.trial.qpos_joints, a.trial.layout)))
    frames = []
    for a in attempts:
        lay = a.trial.layout
        df = trial_frame(a.trial, stage=a.stage, case=a.case, refinement=a.refinement)
        des = {f"qdes_{c[2:]}": a.target.q[:, i].astype(np.float32)
               for i, c in enumerate(lay.q_cols)}
        pad = {c: pl.lit(None, dtype=pl.Float32) for c in roots if c not in df.columns}
        frames.append(df.drop(*lay.dq_cols, *lay.ddq_cols).with_columns(**pad, **des))
    return pl.concat(frames)
