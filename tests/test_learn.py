"""The learning loop: a short curriculum end to end, determinism, and its errors."""

from __future__ import annotations

import copy
import re

import numpy as np
import polars as pl
import pytest

from g2p import settings as settings_mod
from g2p.analysis.tables import attempts_frame
from g2p.body.cases import load_case
from g2p.body.quadruped import build
from g2p.body.trial import frame_qpos
from g2p.config import Configuration
from g2p.io import save_npz
from g2p.learning import curriculum as learn
from g2p.learning import perform
from g2p.learning.controller import load_affine
from g2p.names import QUADRUPED

# the quadruped's layout, as the tests name it
JOINT_NAMES = QUADRUPED.joint_names

SHORT_REFINEMENTS = 1
SHORT_TASK_S = 1.0


def _short(cfg: dict) -> dict:
    c = copy.deepcopy(cfg)
    c["babble"]["duration_s"] = 2.0
    c["task"]["cyclical"]["duration_s"] = SHORT_TASK_S
    c["task"]["p2p"]["duration_s"] = SHORT_TASK_S
    c["learn"]["refinements"] = SHORT_REFINEMENTS
    c["ann"]["epochs_babble"] = 3
    c["ann"]["epochs_refine"] = 2
    c["curricula"] = {"short": ["air", "floor"]}
    return c


@pytest.fixture(scope="module")
def short_cfg(cfg) -> settings_mod.Settings:
    """Tiny durations: 2 s babbling, 1 s tasks, one refinement, a two-case curriculum."""
    return settings_mod.from_config(_short(cfg))


@pytest.fixture(scope="module")
def best_run(short_cfg):
    conf = Configuration(feedback=True, tactile=True, ann="multi")
    return learn.run_curriculum(short_cfg, "short", "cyclical", conf, seed=3)


def test_short_curriculum_records_forward_and_backward(best_run, short_cfg):
    r = best_run
    got = [(a.stage, a.case, a.refinement) for a in r.forward]
    # stage 0: after babbling (1) and after one refinement (2); stage 1 also refinement 0
    assert got == [(0, "air", 1), (0, "air", 2), (1, "floor", 0), (1, "floor", 1),
                   (1, "floor", 2)]
    assert [a.case for a in r.backward] == ["air", "floor"]
    errors = [a.rmse_rad for a in r.forward + r.backward]
    assert all(np.isfinite(e) and e > 0 for e in errors)
    n = int(round(SHORT_TASK_S / 0.0025))
    assert all(len(a.trial) == n for a in r.forward)


def test_rmse_is_recomputable_from_the_trial(best_run, short_cfg):
    a = best_run.forward[-1]
    q_des, q = a.target.q, a.trial.q
    half = len(q) // 2
    assert a.rmse_rad == pytest.approx(np.sqrt(np.mean((q_des[half:] - q[half:]) ** 2)))


def test_same_seed_same_errors_other_seed_differs(best_run, short_cfg):
    conf = Configuration(feedback=True, tactile=True, ann="multi")
    again = learn.run_curriculum(short_cfg, "short", "cyclical", conf, seed=3)
    assert [a.rmse_rad for a in again.forward] == [a.rmse_rad for a in best_run.forward]
    assert [a.rmse_rad for a in again.backward] == [a.rmse_rad for a in best_run.backward]
    other = learn.run_curriculum(short_cfg, "short", "cyclical", conf, seed=4)
    assert [a.rmse_rad for a in other.forward] != [a.rmse_rad for a in best_run.forward]


def test_read_babblings_and_dropped_records_give_the_same_run(best_run, short_cfg):
    """As the pipeline runs it: babblings as readers, each called once, when its stage
    starts; with ``keep_records=False`` every stage still reaches ``on_stage`` with its
    per-step records, and the run keeps only the errors. Same errors as the default run."""
    conf = Configuration(feedback=True, tactile=True, ann="multi")
    babblings = {c: learn.babble(short_cfg, load_case(short_cfg, c), 3) for c in ("air", "floor")}
    reads, handed = [], []

    def reader(case):
        def read():
            reads.append((case, len(handed)))
            return babblings[case]
        return read

    r = learn.run_curriculum(
        short_cfg, "short", "cyclical", conf, seed=3,
        babblings={c: reader(c) for c in babblings}, keep_records=False,
        on_stage=lambda k, case, att, m, ref: handed.append([a.trial for a in att]))
    assert reads == [("air", 0), ("floor", 1)]  # one read per stage, as the stage starts
    assert all(t is not None for stage in handed for t in stage)
    assert all(a.trial is None for a in r.forward)
    assert [a.rmse_rad for a in r.forward] == [a.rmse_rad for a in best_run.forward]
    assert [a.rmse_rad for a in r.backward] == [a.rmse_rad for a in best_run.backward]


def test_babbling_is_shared_by_configurations(short_cfg):
    floor, air = load_case(short_cfg, "floor"), load_case(short_cfg, "air")
    a = learn.babble(short_cfg, floor, 5)
    b = learn.babble(short_cfg, floor, 5)
    np.testing.assert_array_equal(a.act, b.act)
    assert not np.array_equal(a.act, learn.babble(short_cfg, air, 5).act)
    # the scaling babbling is a stream of its own
    assert not np.array_equal(a.act, learn.scaling_babble(short_cfg, "short", 5).act)


def test_samples_use_previous_touch(short_cfg):
    trial = learn.babble(short_cfg, load_case(short_cfg, "floor"), 1)
    X, Y = learn.samples(trial)
    np.testing.assert_array_equal(X[0, 24:], 0.0)
    np.testing.assert_allclose(X[1:, 24:], trial.touch[:-1].astype(np.float32))
    np.testing.assert_allclose(Y, trial.act.astype(np.float32))


def test_p2p_targets_repeat_within_a_case_and_differ_backward(short_cfg):
    p2p = short_cfg.task.p2p
    t1 = perform.task_trajectory(p2p, "floor", 2, backward=False, dt=0.0025, layout=QUADRUPED)
    t2 = perform.task_trajectory(p2p, "floor", 2, backward=False, dt=0.0025, layout=QUADRUPED)
    tb = perform.task_trajectory(p2p, "floor", 2, backward=True, dt=0.0025, layout=QUADRUPED)
    np.testing.assert_array_equal(t1.q, t2.q)
    assert not np.array_equal(t1.q, tb.q)


def test_diverging_attempt_names_case_and_refinement(cfg):
    """A body that blows up: the learning loop's own label (case, refinement) is in the error."""
    c = _short(cfg)
    c["body"]["muscle"]["force"] = 1e9
    c["body"]["muscle"]["gear"] = 1e6
    bad = settings_mod.from_config(c)
    conf = Configuration(feedback=True, tactile=False, ann="multi")
    healthy = settings_mod.from_config(_short(cfg))
    babblings = {c: learn.babble(healthy, load_case(healthy, c), 0) for c in ("air", "floor")}
    with pytest.raises(perform.DivergedError) as err:
        learn.run_curriculum(bad, "short", "cyclical", conf, 0, babblings=babblings,
                             scale=np.ones(28))
    msg = str(err.value)
    # the first attempt the loop makes is after air's babbling: refinement 1
    assert "case 'air'" in msg and "refinement 1" in msg and re.search(r"step \d+", msg), msg
    build.cache_clear()


def test_hybrid_needs_tactile():
    from g2p.config import ConfigError

    with pytest.raises(ConfigError, match="hybrid"):
        Configuration(feedback=True, tactile=False, ann="hybrid")
    with pytest.raises(ConfigError, match="unknown ann"):
        Configuration(feedback=True, tactile=True, ann="deep")


def test_exported_map_of_another_run_is_refused(tmp_path):
    path = tmp_path / "affine.npz"
    import json

    save_npz(path, W=np.zeros((12, 28)), b=np.zeros(12),
             meta=np.array(json.dumps({"ann": "multi", "seed": 1})))
    W, b = load_affine(path, {"ann": "multi", "seed": 1})
    assert W.shape == (12, 28)
    with pytest.raises(ValueError, match="seed"):
        load_affine(path, {"ann": "multi", "seed": 2})
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(ValueError, match="affine.npz"):
        load_affine(path, {})


@pytest.mark.parametrize("case", ["air", "floor"])
def test_open_loop_attempt_equals_the_closed_loop(short_cfg, case):
    """Without feedback and touch an attempt runs open loop: the same trial, bitwise, as
    stepping the same affine controller in the Python loop."""
    from g2p.body.sim import run_closed_loop
    from g2p.learning.controller import AffineController

    W = np.random.default_rng(0).normal(0, 0.05, (12, 28))
    b = np.full(12, 0.4)  # some activations leave [0, 1]: both paths must clamp alike
    b[:3] = [1.3, -0.2, 0.5]
    conf = Configuration(feedback=False, tactile=False, ann="multi")
    target = perform.task_trajectory(short_cfg.task.cyclical, case, 0, backward=False,
                                     dt=0.0025, layout=QUADRUPED)
    body = load_case(short_cfg, case)
    fast = perform.attempt(body, (W, b), conf, short_cfg.feedback, target, "test")
    ctl = AffineController(W, b, target.q, target.dq, target.ddq, body.dt, False,
                           (0.0, 0.0, 0.0), False)
    slow = run_closed_loop(body, ctl.step, len(target))
    for name in ("time", "q", "dq", "ddq", "touch", "act", "torso_z"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.act.max() == 1.0 and fast.act.min() == 0.0


def test_backward_records_hold_each_cases_qpos(best_run, short_cfg):
    """One file holds air (no root) and floor (4 root coordinates): air's root columns are
    null, and each case's full qpos comes back from ``q_*`` and the root's ``qpos_*``."""
    df = attempts_frame(best_run.backward)
    qpos = [c for c in df.columns if c.startswith("qpos_")]
    floor = load_case(short_cfg, "floor")
    root = [n for n in floor.qpos_joints if n not in JOINT_NAMES]
    assert qpos == [f"qpos_{n}" for n in root] and len(root) == floor.model.nq - 8
    air_rows = df.filter(pl.col("case") == "air")
    floor_rows = df.filter(pl.col("case") == "floor")
    assert air_rows.select(qpos).null_count().sum_horizontal().item() == len(air_rows) * 4
    assert floor_rows.select(qpos).null_count().sum_horizontal().item() == 0
    for rows, case in ((air_rows, best_run.backward[0]), (floor_rows, best_run.backward[1])):
        assert case.case == rows["case"][0]
        np.testing.assert_array_equal(frame_qpos(rows, case.trial.qpos_joints, QUADRUPED),
                                      case.trial.qpos.astype(np.float32))


def test_study_steps_count_what_a_run_simulates(best_run, cfg):
    """bench's stated count for a one-run study equals the steps the run really simulated
    (scaling babbling, babbling, every attempt, both backward tests), audit aside."""
    from g2p.analysis.audit import audit_steps
    from g2p.tools.bench import study_steps

    c = _short(cfg)
    c["seeds"] = [3]
    c["study"] = {"curricula": ["short"], "tasks": ["cyclical"],
                  "configurations": [{"feedback": True, "tactile": True, "ann": "multi"}]}
    s = settings_mod.from_config(c)
    audit = audit_steps(s.audit, s.babble, s.body.timestep)
    stated = {k: v - audit for k, v in study_steps(s).items()}
    assert {k: v for k, v in stated.items() if v} == best_run.timing.steps
    assert sum(best_run.timing.steps.values()) > 0


def test_a_repeated_case_is_a_new_stage_with_its_own_streams(cfg):
    """The injury control walks floor, floor: the repeat babbles and aims anew, while the
    first occurrence keeps its streams (a run without the repeat is its prefix, bitwise)."""
    c = _short(cfg)
    c["curricula"] = {"again": ["air", "floor", "floor"]}
    s = settings_mod.from_config(c)
    c["curricula"] = {"again": ["air", "floor"]}  # same name: same net seed, same scaling
    without = settings_mod.from_config(c)
    conf = Configuration(feedback=True, tactile=True, ann="multi")
    stages = []
    r = learn.run_curriculum(s, "again", "p2p", conf, seed=3,
                             on_stage=lambda k, case, att, m, ref: stages.append((k, case, ref)))
    prefix = learn.run_curriculum(without, "again", "p2p", conf, seed=3, backward_test=False)
    n = len(prefix.forward)
    assert [(a.stage, a.case, a.refinement, a.rmse_rad) for a in r.forward[:n]] == [
        (a.stage, a.case, a.refinement, a.rmse_rad) for a in prefix.forward]
    again = [a for a in r.forward if a.stage == 2]
    assert [a.refinement for a in again] == [0, 1, 2] and {a.case for a in again} == {"floor"}
    first = [a for a in r.forward if a.stage == 1]
    assert not np.array_equal(again[0].target.q, first[0].target.q)  # new p2p targets
    body = load_case(s, "floor")
    b0, b1 = learn.babble(s, body, 3), learn.babble(s, body, 3, "repeat", 1)
    assert not np.array_equal(b0.act, b1.act)
    # the backward test covers each case once; every stage reported its reference map
    assert [a.case for a in r.backward] == ["air", "floor"]
    assert [(k, case) for k, case, _ in stages] == [(0, "air"), (1, "floor"), (2, "floor")]
    W, bias = stages[-1][2]
    np.testing.assert_array_equal(W, r.reference_map[0])
    np.testing.assert_array_equal(bias, r.reference_map[1])
