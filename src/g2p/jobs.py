"""The pipeline's stages as plain functions over files: what each Snakemake job does.

Each function reads its declared inputs, calls the science modules and writes its outputs
atomically with provenance. Scripts under ``workflow/scripts`` only unpack Snakemake's object
and call one of these, so every stage can also be run and tested without Snakemake.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io
from g2p.config import Configuration, config_hash
from g2p.layout import ACT_COLS, DDQ_COLS, DQ_COLS, Q_COLS, TOUCH_COLS
from g2p.sim import Trial

log = logging.getLogger("g2p")


@contextlib.contextmanager
def job_log(path: str | Path | None) -> Iterator[None]:
    """Send this job's logging, stdout and stderr to its log file; one CPU thread for torch."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if path is None:
        yield
        return
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
        handler = logging.StreamHandler(f)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        root = logging.getLogger()
        root.addHandler(handler)
        root.setLevel(logging.INFO)
        try:
            yield
        except BaseException:
            logging.exception("job failed")
            raise
        finally:
            root.removeHandler(handler)


def _meta(cfg: dict, seed: int | None, **extra) -> dict:
    return io.provenance(config_hash(cfg), seed, **extra)


def trial_from_frame(df: pl.DataFrame) -> Trial:
    """Rebuild a Trial from its dataset (as written by ``io.trial_frame``)."""

    def arr(cols):
        return df.select(cols).to_numpy().astype(np.float64)

    return Trial(time=df["time"].to_numpy(), q=arr(Q_COLS), dq=arr(DQ_COLS), ddq=arr(DDQ_COLS),
                 touch=arr(TOUCH_COLS), act=arr(ACT_COLS), torso_z=np.zeros(len(df)))


def read_trial(path: str | Path) -> Trial:
    return trial_from_frame(io.read_parquet(path))


# --- babbling ---------------------------------------------------------------------------------

def babble_job(cfg: dict, case: str, seed: int, out: str | Path) -> None:
    from g2p.learn import babble

    t0 = time.perf_counter()
    trial = babble(cfg, case, seed)
    io.write_parquet(io.trial_frame(trial), out, _meta(cfg, seed, stage="babble", case=case))
    log.info("babbling %s seed %d: %d steps in %.2f s", case, seed, len(trial),
             time.perf_counter() - t0)


def scaling_babble_job(cfg: dict, curriculum: str, seed: int, out: str | Path) -> None:
    from g2p.learn import scaling_babble

    trial = scaling_babble(cfg, curriculum, seed)
    io.write_parquet(io.trial_frame(trial), out,
                     _meta(cfg, seed, stage="scaling", curriculum=curriculum,
                           case=cfg["learn"]["scaling_case"]))


# --- learning ---------------------------------------------------------------------------------

def _labels(curriculum: str, task: str, conf: Configuration, seed: int) -> dict:
    return {"curriculum": curriculum, "task": task, **conf.as_dict(), "seed": seed}


def forward_frame(attempts, labels: dict) -> pl.DataFrame:
    rows = [{**labels, "stage": a.stage, "case": a.case, "refinement": a.refinement,
             "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel} for a in attempts]
    return pl.DataFrame(rows, schema={
        "curriculum": pl.String, "task": pl.String, "feedback": pl.Boolean,
        "tactile": pl.Boolean, "ann": pl.String, "seed": pl.Int64, "stage": pl.Int64,
        "case": pl.String, "refinement": pl.Int64, "rmse_rad": pl.Float64,
        "rmse_rel": pl.Float64})


def backward_frame(attempts, reference, labels: dict) -> pl.DataFrame:
    """G2P's backward errors per case, beside the least-squares reference's (``lsq_*``)."""
    if [a.case for a in attempts] != [r.case for r in reference]:
        raise ValueError("the reference's backward test must cover the same cases in order")
    rows = [{**labels, "case": a.case, "rmse_rad": a.rmse_rad, "rmse_rel": a.rmse_rel,
             "lsq_rmse_rad": r.rmse_rad, "lsq_rmse_rel": r.rmse_rel}
            for a, r in zip(attempts, reference, strict=True)]
    return pl.DataFrame(rows, schema={
        "curriculum": pl.String, "task": pl.String, "feedback": pl.Boolean,
        "tactile": pl.Boolean, "ann": pl.String, "seed": pl.Int64, "case": pl.String,
        "rmse_rad": pl.Float64, "rmse_rel": pl.Float64, "lsq_rmse_rad": pl.Float64,
        "lsq_rmse_rel": pl.Float64})


def attempts_frame(attempts) -> pl.DataFrame:
    """Per-step records of several attempts, with the desired angles beside the measured."""
    frames = []
    for a in attempts:
        df = io.trial_frame(a.trial, stage=a.stage, case=a.case, refinement=a.refinement)
        des = {f"qdes_{c[2:]}": a.target.q[:, i].astype(np.float32)
               for i, c in enumerate(Q_COLS)}
        frames.append(df.with_columns(**des))
    return pl.concat(frames)


def learn_job(cfg: dict, curriculum: str, task: str, configuration: str, seed: int,
              scaling: str | Path, babblings: list[str | Path], out_forward: str | Path,
              out_model: str | Path, out_affine: str | Path, out_stages: str | Path) -> None:
    """One run: every case of the curriculum in order; per-stage checkpoint and trials."""
    import torch

    from g2p import inverse_map as im
    from g2p import learn

    torch.set_num_threads(1)
    conf = Configuration.parse(configuration)
    cases = list(cfg["curricula"][curriculum])
    if len(babblings) != len(cases):
        raise ValueError(f"expected {len(cases)} babbling files for {curriculum}, got "
                         f"{len(babblings)}")
    labels = _labels(curriculum, task, conf, seed)
    meta = _meta(cfg, seed, curriculum=curriculum, task=task, configuration=configuration)
    scale = learn.input_scale(read_trial(scaling))
    model = learn.new_model(cfg, conf, scale, seed, curriculum, task)
    data = learn.Dataset()
    timing = learn.Timing()
    forward = []
    stages = Path(out_stages)
    t0 = time.perf_counter()
    for stage, (case, bpath) in enumerate(zip(cases, babblings, strict=True)):
        attempts = learn.learn_case(cfg, model, data, conf, task, case, stage, seed,
                                    read_trial(bpath), timing)
        forward += attempts
        sdir = stages / f"stage{stage}-{case}"
        smeta = {**meta, "stage": stage, "case": case}
        im.save_checkpoint(model, sdir / "model.pt", {**labels, "stage": stage, "case": case})
        io.write_parquet(attempts_frame(attempts), sdir / "trials.parquet", smeta)
        io.write_parquet(forward_frame(attempts, labels), sdir / "forward.parquet", smeta)
        log.info("stage %d %s: rmse %s", stage, case,
                 [round(a.rmse_rad, 4) for a in attempts])
    W, b = im.to_affine(model)
    W_lsq, b_lsq = learn.reference_map(model, data)
    io.remove_stale_tmp(out_model)  # save_checkpoint's temp file, if a killed run left one
    im.save_checkpoint(model, out_model, {**labels, "stage": len(cases) - 1})
    io.save_npz(out_affine, W=W, b=b, W_lsq=W_lsq, b_lsq=b_lsq,
                meta=np.array(json.dumps({**meta, **labels})))
    io.write_parquet(forward_frame(forward, labels), out_forward, meta)
    log.info("run done in %.2f s (sim %.2f s, train %.2f s)", time.perf_counter() - t0,
             timing.sim_s, timing.train_s)


def load_affine(path: str | Path, expect: dict,
                reference: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The exported final map (or, with ``reference``, the least-squares reference map).

    Refuses a file from another run (configuration, seed...).
    """
    z = io.load_npz(path)
    try:
        meta = json.loads(str(z["meta"]))
        W, b = (z["W_lsq"], z["b_lsq"]) if reference else (z["W"], z["b"])
    except (KeyError, ValueError) as e:
        raise ValueError(f"array file {path} is not an exported inverse map: {e}") from e
    for k, v in expect.items():
        if meta.get(k) != v:
            raise ValueError(f"exported map {path} belongs to {k}={meta.get(k)!r}, "
                             f"expected {v!r}")
    return W, b


def backward_job(cfg: dict, curriculum: str, task: str, configuration: str, seed: int,
                 affine: str | Path, out_errors: str | Path, out_trials: str | Path) -> None:
    from g2p.perform import backward

    conf = Configuration.parse(configuration)
    labels = _labels(curriculum, task, conf, seed)
    cases = list(cfg["curricula"][curriculum])
    attempts = backward(cfg, *load_affine(affine, labels), conf, task, cases, seed)
    reference = backward(cfg, *load_affine(affine, labels, reference=True), conf, task, cases,
                         seed, diverged_as_nan=True)
    meta = _meta(cfg, seed, curriculum=curriculum, task=task, configuration=configuration)
    io.write_parquet(attempts_frame(attempts), out_trials, meta)
    io.write_parquet(backward_frame(attempts, reference, labels), out_errors, meta)
    log.info("backward: %s", {a.case: round(a.rmse_rad, 4) for a in attempts})
    log.info("least-squares reference: %s", {a.case: round(a.rmse_rad, 4) for a in reference})


# --- tables, statistics, figures ----------------------------------------------------------------

def concat_job(inputs: list[str | Path], out: str | Path) -> None:
    """Stack per-run tables into one (the user-facing table)."""
    frames = [io.read_parquet(p) for p in inputs]
    df = pl.concat(frames) if frames else pl.DataFrame()
    io.write_parquet(df, out, io.provenance(config_hash([str(p) for p in inputs]), None,
                                            n_runs=len(frames)))


def anova_job(forward: str | Path, backward: str | Path, out: str | Path) -> None:
    from g2p.stats import anova_table

    df = anova_table(io.read_parquet(forward), io.read_parquet(backward))
    io.write_parquet(df, out, io.provenance(io.read_meta(forward)["config_hash"], None))


def figures_job(forward: str | Path, backward: str | Path, anova: str | Path,
                out_dir: str | Path) -> list[Path]:
    from g2p.figures import all_figures

    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return all_figures(io.read_parquet(forward), io.read_parquet(backward),
                       io.read_parquet(anova), Path(out_dir))


def summary_job(forward: str | Path, backward: str | Path, anova: str | Path, out: str | Path,
                meta: dict, authors: dict | None = None) -> None:
    from g2p.summary import summary_markdown

    text = summary_markdown(io.read_parquet(forward), io.read_parquet(backward),
                            io.read_parquet(anova), meta, authors)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)


# --- the body audit -----------------------------------------------------------------------------

def audit_case_job(cfg: dict, case: str, out_row: str | Path, out_postures: str | Path) -> None:
    from g2p import audit, body

    b = body.build(cfg["body"], cfg["cases"], case)
    row, q_hold, q_babble = audit.audit_case(b, cfg["audit"], cfg["babble"],
                                             cfg["task"]["cyclical"],
                                             cfg["body"]["torso"]["half_size"][2],
                                             cfg["audit"]["seed"])
    meta = _meta(cfg, cfg["audit"]["seed"], stage="audit", case=case)
    io.write_parquet(pl.DataFrame([row.as_dict()]), out_row, meta)
    post = pl.concat([
        pl.DataFrame(q_hold, schema=list(Q_COLS), orient="row").with_columns(
            source=pl.lit("hold")),
        pl.DataFrame(q_babble[::10], schema=list(Q_COLS), orient="row").with_columns(
            source=pl.lit("babble")),
    ]).with_columns(case=pl.lit(case))
    io.write_parquet(post, out_postures, meta)
    log.info("audit %s: %s", case, row.as_dict())


def audit_job(cfg: dict, rows: list[str | Path], postures: list[str | Path],
              out_table: str | Path, out_figure: str | Path) -> None:
    from g2p.figures import audit_figure

    table = pl.concat([io.read_parquet(p) for p in rows])
    io.write_parquet(table, out_table, _meta(cfg, cfg["audit"]["seed"], stage="audit"))
    audit_figure(pl.concat([io.read_parquet(p) for p in postures]), cfg["task"]["cyclical"],
                 Path(out_figure))
    log.info("audit table:\n%s", table)
