"""The body audit: can each case hold itself up on its muscles and explore the task's workspace?

Measures, per case, what the body's design pass needs (docs/quadruped_body.md): static and babbling
coverage of an n x n grid over the cyclical task's joint box (per pair of joints of a limb:
the quadruped's thigh and shin; averaged over a limb's pairs and over the limbs), the fraction
of settled postures held by the muscles rather than the joint stops, and the standing height;
for an injured case also the injured leg's own coverage.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import polars as pl

from g2p.body.model import Body
from g2p.body.sim import hold_postures, run_open_loop
from g2p.learning.babble import babble_activations, n_steps
from g2p.learning.tasks import joint_boxes
from g2p.names import Layout
from g2p.settings import Audit, Babble, Cyclical, Injury, Settings


@dataclass(frozen=True)
class AuditRow:
    case: str
    total_mass_kg: float
    static_coverage: float
    babble_coverage: float
    free_posture_fraction: float
    stand_height_m: float
    # An injured case: its injured leg and that leg's own coverages (None for a healthy case);
    # the averages above over four legs would hide one leg that can no longer reach its box.
    injured_leg: str | None = None
    injured_leg_static_coverage: float | None = None
    injured_leg_babble_coverage: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


#: The audit table's columns (healthy and injured cases' rows stack into one table).
AUDIT_SCHEMA: dict[str, pl.DataType] = {
    "case": pl.String(), "total_mass_kg": pl.Float64(), "static_coverage": pl.Float64(),
    "babble_coverage": pl.Float64(), "free_posture_fraction": pl.Float64(),
    "stand_height_m": pl.Float64(), "injured_leg": pl.String(),
    "injured_leg_static_coverage": pl.Float64(), "injured_leg_babble_coverage": pl.Float64(),
}


def _cell(x: np.ndarray, box: tuple[float, float], n_grid: int) -> np.ndarray:
    return np.floor((x - box[0]) / (box[1] - box[0]) * n_grid)


def pair_coverage(a: np.ndarray, b: np.ndarray, box_a: tuple[float, float],
                  box_b: tuple[float, float], n_grid: int) -> float:
    """Fraction of the n x n grid cells over two joints' boxes that the postures reach
    (postures outside the box reach no cell)."""
    i, j = _cell(a, box_a, n_grid), _cell(b, box_b, n_grid)
    ok = (i >= 0) & (i < n_grid) & (j >= 0) & (j < n_grid)
    cells = set(zip(i[ok].astype(int), j[ok].astype(int), strict=True))
    return len(cells) / n_grid**2


def leg_coverage(q: np.ndarray, boxes: list[tuple[float, float]], layout: Layout,
                 n_grid: int) -> np.ndarray:
    """Per limb (layout order), the mean over its pairs of joints of ``pair_coverage``: the
    quadruped's (thigh, shin) grid per leg. A limb of one joint covers an n-cell line.

    ``q`` is (N, joints) angles, ``boxes`` each joint's task box (``tasks.joint_boxes``).
    """
    cover = []
    for limb in range(layout.n_limbs):
        js = layout.limb_joints(limb)
        if len(js) == 1:
            i = _cell(q[:, js[0]], boxes[js[0]], n_grid)
            cover.append(len(set(i[(i >= 0) & (i < n_grid)].astype(int))) / n_grid)
            continue
        pairs = [(a, b) for k, a in enumerate(js) for b in js[k + 1:]]
        cover.append(float(np.mean([pair_coverage(q[:, a], q[:, b], boxes[a], boxes[b],
                                                  n_grid) for a, b in pairs])))
    return np.array(cover)


def grid_coverage(q: np.ndarray, boxes: list[tuple[float, float]], layout: Layout,
                  n_grid: int) -> float:
    """``leg_coverage`` averaged over the limbs."""
    return float(np.mean(leg_coverage(q, boxes, layout, n_grid)))


def free_postures(q: np.ndarray, body: Body, margin: float) -> np.ndarray:
    """Mask of postures with every controlled joint more than ``margin`` rad from its limits."""
    m = body.model
    joints = [m.joint(name).id for name in body.layout.joint_names]
    lo, hi = m.jnt_range[joints, 0], m.jnt_range[joints, 1]
    return ((q > lo + margin) & (q < hi - margin)).all(axis=1)


def audited_cases(settings: Settings) -> list[str]:
    """The cases the body audit covers, in the config's order: every case of the quadruped's
    config (its injured bodies too), an MJCF body's study cases and its scaling case (the
    quadruped's cases of config/config.yaml stay in a merged preset and cannot run on it)."""
    s = settings
    if s.body.mjcf is None:
        return list(s.cases)
    study = {c.name for cur in s.study.curricula for c in s.curriculum(cur)}
    return [c for c in s.cases if c in study | {s.learn.scaling_case}]


def audit_steps(settings: Audit, babbling: Babble, dt: float) -> int:
    """MuJoCo steps ``audit_case`` simulates: each posture held, then one babbling."""
    return (settings.n_postures * n_steps(settings.hold_s, dt)
            + n_steps(babbling.duration_s, dt))


def audit_case(body: Body, settings: Audit, babbling: Babble, task_box: Cyclical,
               torso_half_z: float, seed: int, injury: Injury | None = None
               ) -> tuple[AuditRow, np.ndarray, np.ndarray]:
    """Audit one case. Returns the row, the settled postures and the babbling postures.

    ``injury`` (the case's) adds the injured leg's own coverages to the row.
    """
    rng = np.random.default_rng(seed)
    dt = body.dt
    lay = body.layout
    acts = rng.uniform(0.0, 1.0, size=(settings.n_postures, lay.n_muscles))
    q_hold, z = hold_postures(body, acts, n_steps(settings.hold_s, dt))
    babble = babble_activations(n_steps(babbling.duration_s, dt), lay.n_muscles, dt,
                                babbling.switch_rate_hz, rng)
    trial = run_open_loop(body, babble, what="audit babbling")
    boxes = joint_boxes(task_box, lay)
    n = settings.grid
    free = free_postures(q_hold, body, settings.limit_margin)
    on_floor = body.on_floor
    height = float((z[free] - torso_half_z).max()) if on_floor and free.any() else 0.0
    static, babbled = leg_coverage(q_hold, boxes, lay, n), leg_coverage(trial.q, boxes, lay, n)
    injured = {}
    if injury is not None:
        i = [limb.name for limb in lay.limbs].index(injury.leg)
        injured = dict(injured_leg=injury.leg, injured_leg_static_coverage=float(static[i]),
                       injured_leg_babble_coverage=float(babbled[i]))
    row = AuditRow(case=body.case, total_mass_kg=body.mass_kg,
                   static_coverage=float(static.mean()), babble_coverage=float(babbled.mean()),
                   free_posture_fraction=float(free.mean()),
                   stand_height_m=max(height, 0.0), **injured)
    return row, q_hold, trial.q
