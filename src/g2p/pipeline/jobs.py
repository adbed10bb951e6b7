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

import atexit
import contextlib
import functools
import gc
import json
import logging
import os
import sys
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

import polars as pl

from g2p import io, settings
from g2p.config import Configuration, config_hash

log = logging.getLogger("g2p")


@functools.cache
def _freeze_at_exit() -> None:
    """A job's process ends with its work: collecting its objects once more on the way out
    is wasted (CPython's last collections took 0.5 s after a learning job, 0.2 s after a
    backward test). Frozen objects are still freed by reference counting."""
    atexit.register(gc.freeze)


@contextlib.contextmanager
def loading() -> Iterator[None]:
    """A job's heavy imports with the cyclic collector paused, then frozen: what an import
    builds lives as long as the process, so collecting over it again and again (torch's
    import triggers dozens of collections) is wasted work in every later collection too.

    The imports' own garbage is collected once before the freeze (frozen, torch's would stay:
    a learning job of 7 seeds peaked at 809 MB against 711 MB), and only when the block
    imported a module: the next seed's run in the same process imports nothing, and freezing
    then would keep the last run's garbage cycles for good."""
    modules = len(sys.modules)
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
        if len(sys.modules) > modules:
            gc.collect()
            gc.freeze()


@contextlib.contextmanager
def job_log(path: str | Path | None) -> Iterator[None]:
    """Send this job's logging, stdout and stderr to its log file; one CPU thread for torch.
    A full disk ends the job with one line (``io.DiskFullError``), not a traceback."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _freeze_at_exit()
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
        except io.DiskFullError as e:  # one line, in the log and on Snakemake's console
            logging.error("job failed: %s", e)
            raise SystemExit(f"error: {e}") from None
        except BaseException:
            logging.exception("job failed")
            raise
        finally:
            root.removeHandler(handler)


def seed_chunks(seeds: list[int], per_job: int) -> list[list[int]]:
    """The seeds each babbling, learning or backward job runs in turn, in one process: seed s
    goes to chunk s // per_job (by value, so adding a seed reruns only its own chunk's jobs);
    chunks in order of their range, seeds in the config's order within one."""
    if per_job < 1:
        raise ValueError(f"jobs.seeds_per_job must be at least 1, got {per_job}")
    chunks: dict[int, list[int]] = {}
    for seed in seeds:
        chunks.setdefault(seed // per_job, []).append(seed)
    return [chunks[k] for k in sorted(chunks)]


def chunk_rule(stage: str, seed: int, per_job: int) -> str:
    """The name of the rule whose job runs ``stage`` (babble, babble_repeat, scaling_babble,
    learn, backward, stage_backward) for ``seed``: ``learn_seed3`` one seed a job,
    ``learn_seeds0to6`` (the range it covers)."""
    if per_job == 1:
        return f"{stage}_seed{seed}"
    lo = seed // per_job * per_job
    return f"{stage}_seeds{lo}to{lo + per_job - 1}"


def job_meta(cfg: Mapping, seed: int | None, code: str | None, **extra) -> dict:
    return io.provenance(config_hash(dict(cfg)), seed, code, **extra)


def log_steps(steps: Mapping[str, int]) -> None:
    """Log the MuJoCo steps a job simulated per case, in one line tests and users can sum
    (``bench`` states the study's count and its floor from the config)."""
    log.info("mujoco steps %s", json.dumps(dict(steps), sort_keys=True))


def _labels(curriculum: str, task: str, conf: Configuration, seed: int) -> dict:
    return {"curriculum": curriculum, "task": task, **conf.as_dict(), "seed": seed}


# --- babbling ---------------------------------------------------------------------------------

def babble_job(cfg: Mapping, case: str, seed: int, out: str | Path, repeat: int = 0,
               code: str | None = None) -> None:
    """A case's babbling; ``repeat`` > 0: that of its repeat-th repetition in a curriculum."""
    from g2p.body.cases import load_case
    from g2p.body.trial import write_trial
    from g2p.learning.babble import babble

    s = settings.from_config(cfg)
    t0 = time.perf_counter()
    trial = babble(s, load_case(s, case), seed, *settings.repeat_stream(repeat))
    extra = {"repeat": repeat} if repeat else {}
    write_trial(trial, out, job_meta(cfg, seed, code, stage="babble", case=case, **extra), case)
    log.info("babbling %s seed %d: %d steps in %.2f s", settings.stage_key(case, repeat), seed,
             len(trial), time.perf_counter() - t0)
    log_steps({case: len(trial)})


def scaling_babble_job(cfg: Mapping, curriculum: str, seed: int, out: str | Path,
                       code: str | None = None) -> None:
    from g2p.body.trial import write_trial
    from g2p.learning.babble import scaling_babble

    s = settings.from_config(cfg)
    trial = scaling_babble(s, curriculum, seed)
    shared = ({"scaling_babbling": "shared", "scaling_seed": s.learn.scaling_seed}
              if s.learn.scaling_babbling == "shared" else {})  # the same babbling in every file
    write_trial(trial, out, job_meta(cfg, seed, code, stage="scaling", curriculum=curriculum,
                                  case=s.learn.scaling_case, **shared), s.learn.scaling_case)
    log_steps({s.learn.scaling_case: len(trial)})


# --- learning ---------------------------------------------------------------------------------

def learn_job(cfg: Mapping, curriculum: str, task: str, configuration: str, seed: int,
              scaling: str | Path, babblings: list[str | Path], out_forward: str | Path,
              out_model: str | Path, out_affine: str | Path, out_stages: str | Path,
              code: str | None = None, out_ceiling: str | Path | None = None) -> None:
    """One run: ``learn.run_curriculum`` on the babblings read from the inputs (one per
    stage that babbles, in order: an unannounced stage has none); each stage's checkpoint,
    exported map (with the least-squares reference on the data so far: the stage's own
    backward test needs no torch), trials and forward errors written as the stage ends. Each
    stage's refinements: ``cfg["stage_refinements"]`` where the workflow gave it (the injury
    study's budget, ``settings.stage_refinements``), else ``learn.refinements`` in every
    stage. ``out_ceiling``: where the run's learnable-ceiling net goes
    (``g2p.learning.ceiling``; ``cfg["ceiling"]`` where the workflow gave it: the runs of
    ``ceiling.seeds``)."""
    with loading():
        import torch

        from g2p.analysis.tables import attempts_frame, forward_frame, kept_records
        from g2p.body.cases import body_layout
        from g2p.body.trial import qpos_meta, read_trial
        from g2p.learning import curriculum as learn
        from g2p.learning.checkpoint import save_checkpoint
        from g2p.learning.controller import save_affine
        from g2p.learning.net import InverseMap, to_affine

    torch.set_num_threads(1)
    s = settings.from_config(cfg)
    conf = Configuration.parse(configuration)
    cases = [c.name for c in s.curriculum(curriculum)]
    babbles = settings.stage_babbles(s, curriculum)
    if len(babblings) != sum(babbles):
        raise ValueError(f"expected {sum(babbles)} babbling files for {curriculum}, got "
                         f"{len(babblings)}")
    labels = _labels(curriculum, task, conf, seed)
    meta = job_meta(cfg, seed, code, curriculum=curriculum, task=task, configuration=configuration)
    layout = body_layout(s.body)
    scale = learn.input_scale(read_trial(scaling, layout), s.learn.touch_scale)
    keys = [settings.stage_key(c, k) for c, k, new in zip(cases, settings.repeats(cases),
                                                           babbles, strict=True) if new]
    for p in babblings:  # every input readable before the run starts; each read at its stage
        io.read_meta(p)
    trials = {k: functools.partial(read_trial, p, layout)
              for k, p in zip(keys, babblings, strict=True)}
    stages = Path(out_stages)

    def export(model: InverseMap) -> tuple:
        """A linear net's affine map; a nonlinear one has none (``save_affine``)."""
        return to_affine(model) if model.spec.linear else (None, None)

    # A nonlinear net's exported file holds the reference alone and names its activation.
    form = {} if conf.linear else {"activation": conf.activation}

    def write_stage(stage: int, case: str, attempts: list, model: InverseMap,
                    reference: tuple) -> None:
        sdir = stages / stage_dir(stage, case)
        smeta = {**meta, "stage": stage, "case": case}
        save_checkpoint(model, sdir / "model.pt", {**labels, "stage": stage, "case": case})
        save_affine(sdir / "affine.npz", *export(model), *reference,
                    {**meta, **labels, "stage": stage, "case": case, **form})
        kept = kept_records(attempts, s.learn.keep_every_attempt)
        io.write_parquet(attempts_frame(kept), sdir / "trials.parquet",
                         {**smeta, **qpos_meta((a.case, a.trial) for a in kept)})
        io.write_parquet(forward_frame(attempts, labels), sdir / "forward.parquet", smeta)
        log.info("stage %d %s: rmse %s", stage, case, [round(a.rmse_rad, 4) for a in attempts])

    budget = tuple(cfg["stage_refinements"] if "stage_refinements" in cfg
                   else (s.learn.refinements,) * len(cases))
    t0 = time.perf_counter()
    r = learn.run_curriculum(s, curriculum, task, conf, seed, babblings=trials, scale=scale,
                             on_stage=write_stage, backward_test=False, keep_records=False,
                             refinements=budget)
    save_checkpoint(r.model, out_model, {**labels, "stage": len(cases) - 1})
    save_affine(out_affine, *export(r.model), *r.reference_map, {**meta, **labels, **form})
    io.write_parquet(forward_frame(r.forward, labels), out_forward, meta)
    log.info("run done in %.2f s (sim %.2f s, train %.2f s)", time.perf_counter() - t0,
             r.timing.sim_s, r.timing.train_s)
    log_steps(r.timing.steps)
    if out_ceiling is not None:
        from g2p.learning.ceiling import learnable_ceiling

        t0 = time.perf_counter()
        net, fit = learnable_ceiling(r.data.rows, r.model.spec, r.model.scale, s.ceiling,
                                     s.ann, seed, curriculum, task, conf,
                                     weights=r.data.weights)
        save_checkpoint(net, out_ceiling, {**labels, "reference": "ceiling",
                                           "epochs": fit.epochs_run})
        log.info("learnable ceiling: %d epochs (best %d, validation loss %.4g) in %.2f s",
                 fit.epochs_run, fit.best_epoch, fit.best_val_loss, time.perf_counter() - t0)


def stage_dir(stage: int, case: str) -> str:
    """Folder of one stage's outputs under a run's ``stages/``."""
    return f"stage{stage}-{case}"


def backward_job(cfg: Mapping, curriculum: str, task: str, configuration: str, seed: int,
                 affine: str | Path, out_errors: str | Path, out_trials: str | Path,
                 stage: int | None = None, code: str | None = None,
                 model: str | Path | None = None) -> None:
    """A frozen map, and its least-squares reference, on the backward test of every case of
    the curriculum (``Settings.backward_cases``).

    ``affine`` is the run's final map, or with ``stage`` the map exported at the end of that
    stage (its rows then carry ``stage`` and the stage's ``stage_case``). A nonlinear net has
    no affine map: ``model`` is then its checkpoint (the same run's or stage's), and
    ``affine`` gives the reference only.
    """
    with loading():
        from g2p.analysis.tables import attempts_frame, backward_frame, stage_backward_frame
        from g2p.body.cases import load_case
        from g2p.body.trial import qpos_meta
        from g2p.learning.controller import load_affine
        from g2p.learning.perform import backward

    s = settings.from_config(cfg)
    conf = Configuration.parse(configuration)
    labels = _labels(curriculum, task, conf, seed)
    expect = labels if stage is None else {**labels, "stage": stage}
    bodies = [load_case(s, c.name) for c in s.backward_cases(curriculum)]
    if model is None:
        final = load_affine(affine, expect)
    else:  # a nonlinear net: its weights from its checkpoint
        with loading():
            import torch

            from g2p.learning.checkpoint import load_checkpoint
            from g2p.learning.nonlinear import NetWeights

        torch.set_num_threads(1)
        net, _ = load_checkpoint(model, expect)
        if net.spec.linear:
            raise ValueError(f"{model}: a linear net runs as its exported affine map")
        final = NetWeights.of(net)
    attempts = backward(s, bodies, final, conf, task, seed)
    reference = backward(s, bodies, load_affine(affine, expect, reference=True), conf, task,
                         seed, diverged_as_nan=True)
    meta = job_meta(cfg, seed, code, curriculum=curriculum, task=task, configuration=configuration,
                 **({} if stage is None else {"stage": stage}))
    errors = backward_frame(attempts, reference, labels)
    if stage is not None:
        errors = stage_backward_frame(errors, stage, s.curricula[curriculum][stage])
    io.write_parquet(attempts_frame(attempts), out_trials,
                     {**meta, **qpos_meta((a.case, a.trial) for a in attempts)})
    io.write_parquet(errors, out_errors, meta)
    log.info("backward%s: %s", "" if stage is None else f" of stage {stage}",
             {a.case: round(a.rmse_rad, 4) for a in attempts})
    log.info("least-squares reference: %s", {a.case: round(a.rmse_rad, 4) for a in reference})
    steps: dict[str, int] = {}
    for a in attempts + reference:
        steps[a.case] = steps.get(a.case, 0) + (len(a.trial) if a.trial else 0)
    log_steps(steps)


def ceiling_backward_job(cfg: Mapping, curriculum: str, task: str, configuration: str,
                         seed: int, model: str | Path, out_errors: str | Path,
                         code: str | None = None) -> None:
    """The learnable-ceiling net of a run (``g2p.learning.ceiling``) on the run's backward test: the
    same cases and targets as its map's; a diverged trial counts as NaN, as the least-squares
    reference's."""
    with loading():
        import torch

        from g2p.analysis.tables import ceiling_frame
        from g2p.body.cases import load_case
        from g2p.learning.checkpoint import load_checkpoint
        from g2p.learning.nonlinear import NetWeights
        from g2p.learning.perform import backward

    torch.set_num_threads(1)
    s = settings.from_config(cfg)
    conf = Configuration.parse(configuration)
    labels = _labels(curriculum, task, conf, seed)
    net, meta_in = load_checkpoint(model, {**labels, "reference": "ceiling"})
    bodies = [load_case(s, c.name) for c in s.backward_cases(curriculum)]
    attempts = backward(s, bodies, NetWeights.of(net), conf, task, seed, diverged_as_nan=True)
    meta = job_meta(cfg, seed, code, curriculum=curriculum, task=task,
                    configuration=configuration, reference="ceiling")
    io.write_parquet(ceiling_frame(attempts, labels, int(meta_in["epochs"])), out_errors, meta)
    log.info("learnable ceiling, backward: %s", {a.case: round(a.rmse_rad, 4) for a in attempts})
    log_steps({a.case: len(a.trial) if a.trial else 0 for a in attempts})


def stage_backward_job(cfg: Mapping, curriculum: str, task: str, configuration: str, seed: int,
                       stage: int, stages: str | Path, out_errors: str | Path,
                       out_trials: str | Path, code: str | None = None) -> None:
    """The backward test of the map a run had at the end of ``stage`` (same targets as the
    final map's test: they depend only on seed and case); a nonlinear net's from the stage's
    checkpoint, as its exported file says."""
    from g2p.learning.controller import exported_activation

    s = settings.from_config(cfg)
    order = s.curricula[curriculum]
    if not 0 <= stage < len(order):
        raise ValueError(f"curriculum {curriculum!r} has stages 0..{len(order) - 1}, not "
                         f"{stage}")
    sdir = Path(stages) / stage_dir(stage, order[stage])
    affine = sdir / "affine.npz"
    model = None if exported_activation(affine) == "linear" else sdir / "model.pt"
    backward_job(cfg, curriculum, task, configuration, seed, affine, out_errors, out_trials,
                 stage=stage, code=code, model=model)


# --- the body audit -----------------------------------------------------------------------------

def audit_case_job(cfg: Mapping, case: str, out_row: str | Path, out_postures: str | Path,
                   code: str | None = None) -> None:
    from g2p.analysis import audit
    from g2p.body.cases import load_case
    from g2p.learning.babble import n_steps
    from g2p.settings.body import changed_body

    s = settings.from_config(cfg)
    body = load_case(s, case)
    q_cols = list(body.layout.q_cols)
    own = changed_body(s.body, s.case(case).body)  # the torso of the case's own body
    row, q_hold, q_babble = audit.audit_case(body, s.audit, s.babble,
                                             s.task.cyclical, own.torso.half_size[2],
                                             s.audit.seed, s.case(case).injury)
    meta = job_meta(cfg, s.audit.seed, code, stage="audit", case=case)
    io.write_parquet(pl.DataFrame([row.as_dict()], schema=audit.AUDIT_SCHEMA), out_row, meta)
    post = pl.concat([
        pl.DataFrame(q_hold, schema=q_cols, orient="row").with_columns(
            source=pl.lit("hold")),
        pl.DataFrame(q_babble[::10], schema=q_cols, orient="row").with_columns(
            source=pl.lit("babble")),
    ]).with_columns(case=pl.lit(case))
    io.write_parquet(post, out_postures, meta)
    log.info("audit %s: %s", case, row.as_dict())
    hold = n_steps(s.audit.hold_s, body.dt)
    log_steps({case: len(q_hold) * hold + len(q_babble)})


def audit_job(cfg: Mapping, rows: list[str | Path], postures: list[str | Path],
              out_table: str | Path, out_figure: str | Path, code: str | None = None) -> None:
    with loading():
        from g2p.analysis.figures import audit_figure

    s = settings.from_config(cfg)
    table = pl.concat([io.read_parquet(p) for p in rows])
    io.write_parquet(table, out_table, job_meta(cfg, s.audit.seed, code, stage="audit"))
    audit_figure(pl.concat([io.read_parquet(p) for p in postures]), s.task.cyclical,
                 Path(out_figure))
    log.info("audit table:\n%s", table)


