"""Task boxes for a body from an MJCF file, from its own babbling on design seeds.

A body the study was not designed for has no published task box. Its box is what its muscles
reach: each case is babbled (``audit.audit_case``, the study's babbling settings) on design
seeds kept apart from the study's seeds, and each joint's box is the central ``--coverage``
of the angles reached, pooled over the cases and seeds, rounded inwards to ``--step`` rad
(under gravity a babbling may reach only part of a joint's range; a finger may pass its soft
limits: the box stays ``audit.limit_margin`` inside the joint's range too). Run once, before any
study run; the preset fixes the printed boxes.

    g2p boxes config/config.yaml config/myofinger.yaml --seeds 100 101 102
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence

import numpy as np

from g2p import settings as settings_mod
from g2p.analysis.audit import audit_case, leg_coverage
from g2p.body.cases import load_case
from g2p.settings import Cyclical, JointBox, Settings


def design_boxes(s: Settings, seeds: Sequence[int], coverage: float = 0.9,
                 step: float = 0.05) -> dict[str, tuple[float, float]]:
    """Each controlled joint's box: the central ``coverage`` of its babbled angles over the
    study's cases and ``seeds``, at least ``audit.limit_margin`` inside the joint's range,
    rounded inwards to ``step``."""
    cases = list(dict.fromkeys(c for cur in s.study.curricula for c in s.curricula[cur]))
    qs = []
    for case in cases:
        body = load_case(s, case)
        for seed in seeds:
            _, _, q = audit_case(body, s.audit, s.babble, s.task.cyclical, 0.0, seed)
            qs.append(q)
    q = np.vstack(qs)
    lo_q, hi_q = np.quantile(q, [(1 - coverage) / 2, (1 + coverage) / 2], axis=0)
    m = body.model
    out = {}
    for j, name in enumerate(body.layout.joint_names):
        jlo, jhi = m.jnt_range[m.joint(name).id]
        margin = s.audit.limit_margin  # the joint stops must not do the tracking
        lo = math.ceil(max(lo_q[j], jlo + margin) / step - 1e-9) * step
        hi = math.floor(min(hi_q[j], jhi - margin) / step + 1e-9) * step
        out[name] = (round(float(lo), 6), round(float(hi), 6))
    return out


def box_coverage(s: Settings, boxes: dict[str, tuple[float, float]], seeds: Sequence[int]
                 ) -> dict[str, float]:
    """The audit's babbling coverage of ``boxes`` per case, mean over ``seeds``."""
    task = dataclasses.replace(s.task.cyclical, joints={
        k: JointBox(v) for k, v in boxes.items()})
    cases = list(dict.fromkeys(c for cur in s.study.curricula for c in s.curricula[cur]))
    out = {}
    for case in cases:
        body = load_case(s, case)
        cov = [float(leg_coverage(audit_case(body, s.audit, s.babble, task, 0.0, seed)[2],
                                  [boxes[j] for j in body.layout.joint_names], body.layout,
                                  s.audit.grid).mean()) for seed in seeds]
        out[case] = float(np.mean(cov))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="g2p boxes", description=__doc__.split("\n\n")[0])
    ap.add_argument("config", nargs="+", help="config files, merged in order")
    ap.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102],
                    help="design seeds, outside the study's (default 100 101 102)")
    ap.add_argument("--coverage", type=float, default=0.9,
                    help="central fraction of the babbled angles a box spans (default 0.9)")
    ap.add_argument("--step", type=float, default=0.05, help="rounding of the bounds, rad")
    args = ap.parse_args(argv)
    s = settings_mod.load(*args.config)
    if not isinstance(s.task.cyclical, Cyclical) or s.body.mjcf is None:
        ap.error("g2p boxes is for a body from an MJCF file (body.mjcf)")
    boxes = design_boxes(s, args.seeds, args.coverage, args.step)
    print("task boxes (rad), for task.cyclical.joints and task.p2p.joints:")
    for name, (lo, hi) in boxes.items():
        print(f"  {name}: {{range: [{lo:.2f}, {hi:.2f}]}}")
    print("babbling coverage of these boxes (audit grid, mean over the seeds):")
    for case, c in box_coverage(s, boxes, args.seeds).items():
        print(f"  {case}: {c:.2f}")
    return 0


if __name__ == "__main__":  # through the command line's edge: a bad config is one line
    from g2p.cli import main as g2p_main

    sys.exit(g2p_main(["boxes", *sys.argv[1:]]))
