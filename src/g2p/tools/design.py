"""The body's design pass: screen body candidates, then tabulate their design-grid runs.

Two stages, both on design seeds outside the reported ones, so the body cannot be fitted to
the reported runs (``docs/design.md`` holds the protocol and every candidate's figures):

- ``g2p design screen docs/design/candidates/*.yaml``: per candidate (a config file
  merged over ``config/config.yaml``, or over the ``--base`` files: the wide preset's pass runs
  ``screen docs/design/wide/*.yaml --base config/config.yaml config/wide.yaml``), the body
  audit of every case and one curriculum of the
  best configuration (cyclical, E2H, one design seed) with the least-squares reference.
  Minutes for a dozen candidates: it only rules candidates out.
- ``g2p design grid results/design/*``: the criterion's table from the design-grid
  runs of the pipeline (``docs/design/grid.yaml`` plus one candidate file each), read from
  each results root's backward table and audit.
- ``g2p design maps docs/design/maps/*.yaml``: the nonlinear map's settings (pass 4): per
  candidate (``ann`` settings merged over the base files), the best configuration's E2H
  curriculum on every design seed and task, G2P's backward errors beside the least-squares
  reference's and the time the run spent training.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import polars as pl

from g2p import settings
from g2p.body import check
from g2p.config import DEFAULT_CONFIG, Configuration, project_file

if TYPE_CHECKING:
    from g2p.learning.curriculum import CurriculumResult

#: Audit thresholds of the body (docs/quadruped_body.md), unchanged for the paper's task box.
MIN_STATIC_COVERAGE = 0.5
MIN_STAND_HEIGHT_M = 0.25
DEG = 180.0 / math.pi


def _learn_best(paths: tuple[str, ...], task: str, seed: int
                ) -> tuple[settings.Settings, CurriculumResult]:
    """Settings of a candidate's config files, and the best configuration's E2H run on
    ``task`` (its map's form: ``ann.activation``), one torch thread as a study job has."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    from g2p.learning.curriculum import run_curriculum

    torch.set_num_threads(1)
    s = check.load(*paths)
    conf = Configuration(feedback=True, tactile=True, ann="multi", activation=s.ann.activation)
    return s, run_curriculum(s, "E2H", task, conf, seed)


def screen_candidate(paths: tuple[str, ...], seed: int) -> dict:
    """Audit every case and learn one curriculum (best configuration) for one candidate."""
    from g2p.analysis import audit
    from g2p.body.cases import load_case
    from g2p.settings.body import changed_body

    s, r = _learn_best(paths, "cyclical", seed)
    out: dict = {"candidate": Path(paths[-1]).stem, "seed": seed, "audit": {}}
    for case in s.cases:
        half = changed_body(s.body, s.case(case).body).torso.half_size[2]
        row, _, _ = audit.audit_case(load_case(s, case), s.audit, s.babble, s.task.cyclical,
                                     half, s.audit.seed)
        out["audit"][case] = {k: round(v, 3) for k, v in row.as_dict().items() if k != "case"}
    out["g2p_deg"] = {a.case: round(a.rmse_rad * DEG, 2) for a in r.backward}
    out["lsq_deg"] = {a.case: round(a.rmse_rad * DEG, 2) for a in r.reference}
    out["eligible"] = audit_passes(out["audit"])
    return out


def map_run(paths: tuple[str, ...], task: str, seed: int) -> dict:
    """One design run of a map candidate: the best configuration, E2H, ``task``, ``seed``."""
    _, r = _learn_best(paths, task, seed)
    return {"candidate": Path(paths[-1]).stem, "task": task, "seed": seed,
            "g2p_deg": {a.case: round(a.rmse_rad * DEG, 3) for a in r.backward},
            "lsq_deg": {a.case: round(a.rmse_rad * DEG, 3) for a in r.reference},
            "train_s": round(r.timing.train_s, 1), "sim_s": round(r.timing.sim_s, 1)}


def audit_passes(rows: dict[str, dict]) -> bool:
    """Static coverage >= 0.5 in every case, standing height >= 0.25 m where there is a floor."""
    return all(r["static_coverage"] >= MIN_STATIC_COVERAGE for r in rows.values()) and all(
        r["stand_height_m"] >= MIN_STAND_HEIGHT_M for c, r in rows.items() if c != "air")


def grid_row(root: Path) -> dict:
    """One candidate's figures from its design-grid run (``root``: its results root)."""
    bwd = pl.read_parquet(root / "tables" / "backward.parquet")
    aud = pl.read_parquet(root / "audit" / "body.parquet")
    keys = ["task", "curriculum", "case"]

    def mean_deg(fb: bool, tac: bool, ann: str, col: str = "rmse_rad") -> pl.DataFrame:
        sel = bwd.filter((pl.col("feedback") == fb) & (pl.col("tactile") == tac)
                         & (pl.col("ann") == ann))
        return sel.group_by(keys).agg((pl.col(col).mean() * DEG).alias("deg")).sort(keys)

    best, worst = mean_deg(True, True, "multi"), mean_deg(False, False, "single")
    fb_on, fb_off = mean_deg(True, False, "multi"), mean_deg(False, False, "multi")
    lsq = mean_deg(True, True, "multi", "lsq_rmse_rad")
    rows = {r["case"]: r for r in aud.iter_rows(named=True)}
    return {
        "candidate": root.name,
        "cells": best.height,
        "best_max_deg": float(best["deg"].max()),
        "best_mean_deg": float(best["deg"].mean()),
        "best_lsq_mean_deg": float(lsq["deg"].mean()),
        "worst_mean_deg": float(worst["deg"].mean()),
        "best_below_worst": int((best["deg"] < worst["deg"]).sum()),
        "feedback_lowers": int((fb_on["deg"] < fb_off["deg"]).sum()),
        "min_static_coverage": float(aud["static_coverage"].min()),
        "min_stand_height_m": float(aud.filter(pl.col("case") != "air")["stand_height_m"].min()),
        "eligible": audit_passes(rows),
        "per_cell": {f"{r['task']}/{r['curriculum']}/{r['case']}": round(r["deg"], 2)
                     for r in best.iter_rows(named=True)},
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="g2p design", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("screen", help="audit + one best-configuration curriculum per candidate")
    s.add_argument("candidates", nargs="+", help="config files merged over config/config.yaml")
    s.add_argument("--seed", type=int, default=100)
    s.add_argument("--jobs", type=int, default=2)
    s.add_argument("--base", nargs="+", default=[project_file(DEFAULT_CONFIG)],
                   help="config files each candidate is merged over, in order "
                        "(the wide preset's pass: config/config.yaml config/wide.yaml)")
    m = sub.add_parser("maps", help="the best configuration's E2H runs per map candidate")
    m.add_argument("candidates", nargs="+", help="config files (ann settings) merged over --base")
    m.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102])
    m.add_argument("--tasks", nargs="+", default=["cyclical", "p2p"])
    m.add_argument("--jobs", type=int, default=2)
    m.add_argument("--base", nargs="+", default=[project_file(DEFAULT_CONFIG)])
    g = sub.add_parser("grid", help="criterion table from design-grid results roots")
    g.add_argument("roots", nargs="+")
    args = ap.parse_args(argv)
    for c in getattr(args, "candidates", ()):  # every candidate's config, before any run starts
        settings.load(*args.base, c)
    if args.cmd == "screen":
        jobs = [((*args.base, c), args.seed) for c in args.candidates]
        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            for res in pool.starmap(screen_candidate, jobs):
                print(json.dumps(res), flush=True)
    elif args.cmd == "maps":
        jobs = [((*args.base, c), t, seed) for c in args.candidates for t in args.tasks
                for seed in args.seeds]
        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            for res in pool.starmap(map_run, jobs):
                print(json.dumps(res), flush=True)
    else:
        rows = sorted((grid_row(Path(r)) for r in args.roots),
                      key=lambda r: (not r["eligible"], r["best_max_deg"]))
        for r in rows:
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                              for k, v in r.items()}))


if __name__ == "__main__":  # through the command line's edge: a bad config is one line
    from g2p.cli import main as g2p_main

    sys.exit(g2p_main(["design", *sys.argv[1:]]))
