"""The pipeline's analysis stages over files: the result tables, the ANOVA, the figures, the
summary, the replication against the authors' medians and the injury study. None of them
simulates or learns; each reads its tables and writes its outputs atomically."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from g2p import io, settings
from g2p.config import config_hash
from g2p.pipeline.jobs import loading, log

# --- tables, statistics, figures ----------------------------------------------------------------

def concat_job(inputs: list[str | Path], out: str | Path, code: str | None = None) -> None:
    """Stack per-run tables into one (the user-facing table)."""
    from g2p.analysis.stats import stack_runs

    frames = [io.read_parquet(p) for p in inputs]
    df = stack_runs(frames)
    io.write_parquet(df, out, io.provenance(config_hash([str(p) for p in inputs]), None, code,
                                            n_runs=len(frames)))


def _comparisons(body: Mapping | None) -> tuple:
    """(comparisons, untested) of a study given as ``{"limbs": n, "touch": bool}`` (the
    rule's ``body`` param: ``stats.body_comparisons``), and with ``"maps"`` the map forms of
    its configurations when they are more than the linear one (``stats.map_comparisons``),
    with ``"policies"`` their data policies when more than one (``stats.policy_comparisons``);
    None: the quadruped's."""
    from g2p.analysis.stats import (
        COMPARISONS,
        body_comparisons,
        map_comparisons,
        policy_comparisons,
    )

    if body is None:
        return COMPARISONS, {}
    comparisons, untested = body_comparisons(body["limbs"], body["touch"])
    comparisons = map_comparisons(comparisons, body.get("maps", ["linear"]))
    return policy_comparisons(comparisons, body.get("policies", ["keep_all"])), untested


def anova_job(forward: str | Path, backward: str | Path, out: str | Path,
              code: str | None = None, body: Mapping | None = None) -> None:
    from g2p.analysis.stats import anova_table

    df = anova_table(io.read_parquet(forward), io.read_parquet(backward),
                     _comparisons(body)[0])
    io.write_parquet(df, out, io.provenance(io.read_meta(forward)["config_hash"], None, code))


def forward_figures_job(forward: str | Path, out_dir: str | Path,
                        body: Mapping | None = None) -> list[Path]:
    with loading():
        from g2p.analysis.figures import forward_figures

    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return forward_figures(io.read_parquet(forward), Path(out_dir), _comparisons(body)[0])


def backward_figures_job(backward: str | Path, anova: str | Path, out_dir: str | Path,
                         body: Mapping | None = None) -> list[Path]:
    with loading():
        from g2p.analysis.figures import backward_figures

    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return backward_figures(io.read_parquet(backward), io.read_parquet(anova), Path(out_dir),
                            _comparisons(body)[0])


def summary_job(forward: str | Path, backward: str | Path, anova: str | Path, out: str | Path,
                meta: dict, authors: dict | None = None, body: Mapping | None = None) -> None:
    from g2p.analysis.summary import summary_markdown

    comparisons, untested = _comparisons(body)
    text = summary_markdown(io.read_parquet(forward), io.read_parquet(backward),
                            io.read_parquet(anova), meta, authors, comparisons, untested)
    io.write_text(out, text)


def limits_job(backward: str | Path, ceiling: str | Path, out_table: str | Path,
               out_md: str | Path, best: list[str], meta: dict,
               code: str | None = None) -> None:
    """Which limit binds each cell (``g2p.learning.ceiling.limits_table``) and its page."""
    from g2p.analysis.limits import limits_markdown, limits_table

    bwd, ceil = io.read_parquet(backward), io.read_parquet(ceiling)
    table = limits_table(bwd, ceil)
    io.write_parquet(table, out_table, io.provenance(io.read_meta(backward)["config_hash"], None,
                                                     code))
    seeds = sorted(set(ceil["seed"]))
    io.write_text(out_md, limits_markdown(bwd, table, best, {**meta, "ceiling_seeds": seeds}))
    log.info("limits: %s", dict(table.group_by("binds").len().iter_rows()))


# --- the injury study ----------------------------------------------------------------------------

def _injury_plan(cfg: Mapping) -> settings.InjuryPlan:
    s = settings.from_config(cfg)
    return settings.injury_plan(s.injury, s.curricula, s.cases)


def injury_tables_job(cfg: Mapping, forward: str | Path, backward: str | Path,
                      stage_backward: str | Path, out_recovery: str | Path,
                      out_recovery_summary: str | Path, out_equivalence: str | Path,
                      out_healthy: str | Path, code: str | None = None) -> None:
    """Recovery per run and its median, the equivalence tests, the healthy-body comparison."""
    from g2p.analysis import injury

    d = _injury_plan(cfg)
    fwd = io.read_parquet(forward)
    meta = io.provenance(config_hash(dict(cfg)), None, code,
                         source=io.read_meta(forward)["config_hash"])
    rec = injury.recovery(fwd, d)
    io.write_parquet(rec, out_recovery, meta)
    io.write_parquet(injury.recovery_summary(rec), out_recovery_summary, meta)
    io.write_parquet(injury.equivalence(fwd, d), out_equivalence, meta)
    io.write_parquet(injury.healthy_body(io.read_parquet(stage_backward),
                                         io.read_parquet(backward), d), out_healthy, meta)
    log.info("injury tables: %d runs x stages", rec.height)


def injury_survival_job(cfg: Mapping, recovery: str | Path, out: str | Path,
                        code: str | None = None) -> None:
    """The attempts to recover as survival curves: Kaplan-Meier per configuration and
    post-onset stage, the median and its Brookmeyer-Crowley 1 - alpha interval."""
    from g2p.analysis import injury

    d = _injury_plan(cfg)
    surv = injury.survival(io.read_parquet(recovery), d.alpha)
    io.write_parquet(surv, out, io.provenance(config_hash(dict(cfg)), None, code,
                                              source=io.read_meta(recovery)["config_hash"]))
    log.info("injury survival: %d groups", injury.survival_medians(surv).height)


def injury_survival_figures_job(survival: str | Path, tasks: list[str],
                                out_stems: list[str | Path]) -> None:
    with loading():
        from g2p.analysis.figures import injury_survival_figure

    surv = io.read_parquet(survival)
    for task, stem in zip(tasks, out_stems, strict=True):
        injury_survival_figure(surv, task, stem)


def injury_figures_job(cfg: Mapping, forward: str | Path, tasks: list[str],
                       out_stems: list[str | Path]) -> None:
    from g2p.analysis.figures import injury_forward_figure

    d = _injury_plan(cfg)
    fwd = io.read_parquet(forward)
    for task, stem in zip(tasks, out_stems, strict=True):
        injury_forward_figure(fwd, task, (d.curriculum, d.control), d.onset, stem)


def injury_summary_job(cfg: Mapping, recovery_summary: str | Path, equivalence: str | Path,
                       healthy: str | Path, survival: str | Path, out: str | Path,
                       meta: dict) -> None:
    from g2p.analysis.injury import summary_markdown

    d = _injury_plan(cfg)
    io.write_text(out, summary_markdown(io.read_parquet(recovery_summary),
                                        io.read_parquet(equivalence), io.read_parquet(healthy),
                                        io.read_parquet(survival), d, meta))




# --- the replication against the authors' medians ----------------------------------------------

def replication_job(cfg: Mapping, backward: str | Path, out_table: str | Path,
                    out_md: str | Path, meta: dict, code: str | None = None) -> None:
    """Our median per cell with its bootstrap interval beside the authors' (``paper``)."""
    from g2p.analysis.replication import replication_markdown, replication_table

    paper = settings.from_config(cfg).paper
    r = paper.replication
    table = replication_table(io.read_parquet(backward), paper.authors, r.tolerance,
                              r.resamples, r.seed)
    io.write_parquet(table, out_table, io.provenance(config_hash(cfg), None, code,
                                                     source=io.read_meta(backward)[
                                                         "config_hash"]))
    io.write_text(out_md, replication_markdown(table, r.tolerance, meta))
