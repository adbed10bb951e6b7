"""The pipeline's stages as plain functions over files: what each Snakemake job does.

Each function gets the config sections its rule declares (raw, as Snakemake passes them),
parses them once into typed settings (``g2p.settings``), reads its declared inputs, calls the
science modules and writes its outputs atomically with provenance. Nothing here simulates or
learns by itself: the learning job runs ``learn.run_curriculum``, the same loop the library,
the tests and the benchmark run. Scripts under ``workflow/scripts`` only unpack Snakemake's
object and call one of these, so every stage can also be run and tested without Snakemake.
Heavy modules (MuJoCo, torch) are imported inside the jobs that need them.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

import polars as pl

from g2p import io, settings
from g2p.config import Configuration, config_hash
from g2p.layout import Q_COLS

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


def _meta(cfg: Mapping, seed: int | None, **extra) -> dict:
    return io.provenance(config_hash(dict(cfg)), seed, **extra)


def _labels(curriculum: str, task: str, conf: Configuration, seed: int) -> dict:
    return {"curriculum": curriculum, "task": task, **conf.as_dict(), "seed": seed}


# --- babbling ---------------------------------------------------------------------------------

def babble_job(cfg: Mapping, case: str, seed: int, out: str | Path) -> None:
    from g2p.body import load_case
    from g2p.learn import babble
    from g2p.trial import write_trial

    s = settings.from_config(cfg)
    t0 = time.perf_counter()
    trial = babble(s, load_case(s, case), seed)
    write_trial(trial, out, _meta(cfg, seed, stage="babble", case=case), case)
    log.info("babbling %s seed %d: %d steps in %.2f s", case, seed, len(trial),
             time.perf_counter() - t0)


def scaling_babble_job(cfg: Mapping, curriculum: str, seed: int, out: str | Path) -> None:
    from g2p.learn import scaling_babble
    from g2p.trial import write_trial

    s = settings.from_config(cfg)
    trial = scaling_babble(s, curriculum, seed)
    write_trial(trial, out, _meta(cfg, seed, stage="scaling", curriculum=curriculum,
                                  case=s.learn.scaling_case), s.learn.scaling_case)


# --- learning ---------------------------------------------------------------------------------

def learn_job(cfg: Mapping, curriculum: str, task: str, configuration: str, seed: int,
              scaling: str | Path, babblings: list[str | Path], out_forward: str | Path,
              out_model: str | Path, out_affine: str | Path, out_stages: str | Path) -> None:
    """One run: ``learn.run_curriculum`` on the babblings read from the inputs; each stage's
    checkpoint, trials and forward errors written as the stage ends."""
    import torch

    from g2p import inverse_map as im
    from g2p import learn
    from g2p.controller import save_affine
    from g2p.tables import attempts_frame, forward_frame
    from g2p.trial import qpos_meta, read_trial

    torch.set_num_threads(1)
    s = settings.from_config(cfg)
    conf = Configuration.parse(configuration)
    cases = [c.name for c in s.curriculum(curriculum)]
    if len(babblings) != len(cases):
        raise ValueError(f"expected {len(cases)} babbling files for {curriculum}, got "
                         f"{len(babblings)}")
    labels = _labels(curriculum, task, conf, seed)
    meta = _meta(cfg, seed, curriculum=curriculum, task=task, configuration=configuration)
    scale = learn.input_scale(read_trial(scaling))
    trials = {c: read_trial(p) for c, p in zip(cases, babblings, strict=True)}
    stages = Path(out_stages)

    def write_stage(stage: int, case: str, attempts: list, model: im.InverseMap) -> None:
        sdir = stages / f"stage{stage}-{case}"
        smeta = {**meta, "stage": stage, "case": case}
        im.save_checkpoint(model, sdir / "model.pt", {**labels, "stage": stage, "case": case})
        io.write_parquet(attempts_frame(attempts), sdir / "trials.parquet",
                         {**smeta, **qpos_meta((a.case, a.trial) for a in attempts)})
        io.write_parquet(forward_frame(attempts, labels), sdir / "forward.parquet", smeta)
        log.info("stage %d %s: rmse %s", stage, case, [round(a.rmse_rad, 4) for a in attempts])

    t0 = time.perf_counter()
    r = learn.run_curriculum(s, curriculum, task, conf, seed, babblings=trials, scale=scale,
                             on_stage=write_stage, backward_test=False)
    im.save_checkpoint(r.model, out_model, {**labels, "stage": len(cases) - 1})
    save_affine(out_affine, *im.to_affine(r.model), *r.reference_map, {**meta, **labels})
    io.write_parquet(forward_frame(r.forward, labels), out_forward, meta)
    log.info("run done in %.2f s (sim %.2f s, train %.2f s)", time.perf_counter() - t0,
             r.timing.sim_s, r.timing.train_s)


def backward_job(cfg: Mapping, curriculum: str, task: str, configuration: str, seed: int,
                 affine: str | Path, out_errors: str | Path, out_trials: str | Path) -> None:
    """The frozen final map, and the least-squares reference, on every case's backward test."""
    from g2p.body import load_case
    from g2p.controller import load_affine
    from g2p.perform import backward
    from g2p.tables import attempts_frame, backward_frame
    from g2p.trial import qpos_meta

    s = settings.from_config(cfg)
    conf = Configuration.parse(configuration)
    labels = _labels(curriculum, task, conf, seed)
    bodies = [load_case(s, c.name) for c in s.curriculum(curriculum)]
    attempts = backward(s, bodies, *load_affine(affine, labels), conf, task, seed)
    reference = backward(s, bodies, *load_affine(affine, labels, reference=True), conf, task,
                         seed, diverged_as_nan=True)
    meta = _meta(cfg, seed, curriculum=curriculum, task=task, configuration=configuration)
    io.write_parquet(attempts_frame(attempts), out_trials,
                     {**meta, **qpos_meta((a.case, a.trial) for a in attempts)})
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
    io.write_text(out, text)


# --- the body audit -----------------------------------------------------------------------------

def audit_case_job(cfg: Mapping, case: str, out_row: str | Path, out_postures: str | Path) -> None:
    from g2p import audit
    from g2p.body import load_case

    s = settings.from_config(cfg)
    row, q_hold, q_babble = audit.audit_case(load_case(s, case), s.audit, s.babble,
                                             s.task.cyclical, s.body.torso.half_size[2],
                                             s.audit.seed)
    meta = _meta(cfg, s.audit.seed, stage="audit", case=case)
    io.write_parquet(pl.DataFrame([row.as_dict()]), out_row, meta)
    post = pl.concat([
        pl.DataFrame(q_hold, schema=list(Q_COLS), orient="row").with_columns(
            source=pl.lit("hold")),
        pl.DataFrame(q_babble[::10], schema=list(Q_COLS), orient="row").with_columns(
            source=pl.lit("babble")),
    ]).with_columns(case=pl.lit(case))
    io.write_parquet(post, out_postures, meta)
    log.info("audit %s: %s", case, row.as_dict())


def audit_job(cfg: Mapping, rows: list[str | Path], postures: list[str | Path],
              out_table: str | Path, out_figure: str | Path) -> None:
    from g2p.figures import audit_figure

    s = settings.from_config(cfg)
    table = pl.concat([io.read_parquet(p) for p in rows])
    io.write_parquet(table, out_table, _meta(cfg, s.audit.seed, stage="audit"))
    audit_figure(pl.concat([io.read_parquet(p) for p in postures]), s.task.cyclical,
                 Path(out_figure))
    log.info("audit table:\n%s", table)


# --- videos ---------------------------------------------------------------------------------------

def _stage_trials(s: settings.Settings, stages: str | Path, curriculum: str, case: str) -> Path:
    """A run's trials file of ``case``: ``stages/stage{k}-{case}/trials.parquet``."""
    order = [c.name for c in s.curriculum(curriculum)]
    if case not in order:
        raise ValueError(f"case {case!r} is not in curriculum {curriculum!r} ({order})")
    return Path(stages) / f"stage{order.index(case)}-{case}" / "trials.parquet"


def _attempt_refinement(attempt: str) -> int:
    """``first`` (the first attempt after babbling, refinement 1), ``last`` or ``r{n}``."""
    if attempt == "first":
        return 1
    if attempt == "last":
        return -1
    if attempt.startswith("r") and attempt[1:].isdigit():
        return int(attempt[1:])
    raise ValueError(f"attempt {attempt!r}: expected first, last or r<refinement>")


def video_job(cfg: Mapping, curriculum: str, configuration: str, case: str, attempt: str | None,
              trials: str | Path, out_mp4: str | Path, out_html: str | Path,
              out_png: str | Path, out_info: str | Path) -> None:
    """One trial as MP4, HTML page, filmstrip and its labels: the backward test of ``case``
    (``attempt`` None, ``trials`` the run's backward trials) or an attempt of learning
    (``trials`` the run's stages folder)."""
    from g2p import video

    video.check_gl()
    s = settings.from_config(cfg)
    if attempt is None:
        rec = video.load_recording(trials, case, stage=-1, refinement=-1)
    else:
        order = [c.name for c in s.curriculum(curriculum)]
        rec = video.load_recording(_stage_trials(s, trials, curriculum, case), case,
                                   stage=order.index(case),
                                   refinement=_attempt_refinement(attempt))
    c = video.clip(s, rec, configuration)
    t0 = time.perf_counter()
    n = video.render_clip(s, c, out_mp4, out_html, out_png)
    video.write_info(out_info, c.info())
    log.info("%s: %d frames in %.1f s", c.title, n, time.perf_counter() - t0)


def video_pair_job(cfg: Mapping, what: str, left: Mapping, right: Mapping,
                   out_mp4: str | Path, out_html: str | Path, out_png: str | Path,
                   out_info: str | Path) -> None:
    """Two rendered trials side by side, each with one leg's angles under it.

    ``left`` / ``right``: ``mp4`` (the rendered trial), ``info`` (its labels, as written by
    ``video_job``), ``trials`` (its record: backward trials or the stages folder),
    ``curriculum``, ``case``."""
    from g2p import video

    video.check_gl()
    s = settings.from_config(cfg)
    clips = []
    for side in (left, right):
        info = json.loads(Path(side["info"]).read_text())
        if info["stage"] < 0:
            rec = video.load_recording(side["trials"], info["case"], stage=-1, refinement=-1)
        else:
            path = _stage_trials(s, side["trials"], side["curriculum"], info["case"])
            rec = video.load_recording(path, info["case"], info["stage"], info["refinement"])
        clips.append(video.clip(s, rec, info["configuration"]))
    n = video.render_pair(s, clips[0], clips[1], left["mp4"], right["mp4"], out_mp4, out_html,
                          out_png, what)
    video.write_info(out_info, {"left": clips[0].info(), "right": clips[1].info(),
                                "what": what})
    log.info("pair %s | %s: %d frames", clips[0].title, clips[1].title, n)
