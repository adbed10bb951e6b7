"""Per-step records on disk: which attempts are kept, their encoding, every reader, and the
data comparison of two results roots."""

from __future__ import annotations

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow.parquet as pq
import pytest

from g2p import io
from g2p.analysis.tables import attempts_frame, kept_records
from g2p.body.sim import run_open_loop
from g2p.body.trial import derived_ddq, derived_dq, trial_frame
from g2p.learning.babble import babble_activations, n_steps
from g2p.learning.perform import Attempt
from g2p.learning.tasks import desired
from g2p.names import QUADRUPED
from g2p.tools import compare

# the quadruped's layout, as the tests name it
ACT_COLS = QUADRUPED.act_cols
DDQ_COLS = QUADRUPED.ddq_cols
DQ_COLS = QUADRUPED.dq_cols
N_MUSCLES = QUADRUPED.n_muscles


def _attempt(body, refinement: int, seed: int, cyclical) -> Attempt:
    act = babble_activations(n_steps(0.3, body.dt), N_MUSCLES, body.dt, 3.0,
                             np.random.default_rng(seed))
    trial = run_open_loop(body, act)
    target = desired(cyclical, body.dt, None, QUADRUPED)
    n = len(trial)
    target = type(target)(q=target.q[:n], dq=target.dq[:n], ddq=target.ddq[:n])
    return Attempt(0, body.case, refinement, 0.1, 0.5, trial, target)


@pytest.fixture(scope="module")
def attempts(bodies, settings):
    """Four attempts of the floor case (refinements 0-3), then one backward trial in air."""
    cyc = settings.task.cyclical
    return ([_attempt(bodies["floor"], r, r, cyc) for r in range(4)],
            _attempt(bodies["air"], -1, 9, cyc))


def test_default_keeps_first_after_babbling_and_last(attempts):
    forward, _ = attempts
    assert [a.refinement for a in kept_records(forward, every=False)] == [1, 3]
    assert [a.refinement for a in kept_records(forward, every=True)] == [0, 1, 2, 3]
    assert [a.refinement for a in kept_records(forward[1:2], every=False)] == [1]


def test_records_are_byte_stream_split_zstd_and_drop_dq_and_ddq(attempts, tmp_path):
    forward, _ = attempts
    path = tmp_path / "trials.parquet"
    io.write_parquet(attempts_frame(forward), path, {"seed": 0})
    md = pq.ParquetFile(path).metadata
    names = md.schema.names
    assert not (set(DQ_COLS) | set(DDQ_COLS)) & set(names)
    rg = md.row_group(0)
    for i, name in enumerate(names):
        col = rg.column(i)
        assert col.compression == "ZSTD", (name, col.compression)
        if name.startswith(("q_", "qpos_", "act_", "touch_", "qdes_")) or name == "time":
            assert "BYTE_STREAM_SPLIT" in col.encodings, (name, col.encodings)


def _dq_bound(trial, dt: float) -> float:
    """How far a velocity derived from float32 angles may be from the simulator's: the two
    differenced angles are each off by half a float32 ulp at their magnitude, and the result
    is rounded to float32."""
    f32 = np.float32
    return (float(np.spacing(f32(np.abs(trial.q).max()))) / dt
            + float(np.finfo(f32).eps) * np.abs(trial.dq).max())


def test_dq_is_derivable_from_the_record(attempts, bodies):
    """The integrator's position update, inverted: each trial's own first row is its
    initial velocity (at rest: 0), not a difference across two trials of one file."""
    forward, back = attempts
    dt = bodies["floor"].dt
    df = derived_dq(attempts_frame([*forward, back]), dt, QUADRUPED)
    for a in [*forward, back]:
        rows = df.filter((pl.col("refinement") == a.refinement) & (pl.col("case") == a.case))
        got = rows.select(DQ_COLS).to_numpy().astype(np.float64)
        assert (got[0] == 0).all() and (a.trial.dq[0] == 0).all()
        bound = _dq_bound(a.trial, dt)
        np.testing.assert_allclose(got, a.trial.dq, rtol=0, atol=bound)
        assert np.abs(a.trial.dq).max() > 1000 * bound  # the check is not trivial


def test_ddq_is_derivable_from_the_record(attempts, bodies):
    forward, _ = attempts
    df = derived_ddq(attempts_frame(forward), bodies["floor"].dt, QUADRUPED)
    dt = bodies["floor"].dt
    for a in forward:
        rows = df.filter(pl.col("refinement") == a.refinement)
        got = rows.select(DDQ_COLS).to_numpy()
        assert np.isnan(got[-1]).all()  # no velocity after the last step
        # each of the two differenced velocities is off by at most the derived one's bound
        bound = 2 * _dq_bound(a.trial, dt) / dt
        np.testing.assert_allclose(got[:-1], a.trial.ddq[:-1], rtol=0, atol=bound)
        assert np.abs(a.trial.ddq[:-1]).max() > 100 * bound  # the check is not trivial


def test_ddq_from_stored_velocities_is_within_their_rounding(attempts, bodies):
    """Where a file keeps ``dq_*`` (a babbling file), ``derived_ddq`` differences those, and
    each of the two float32 velocities is off by at most half an ulp at its magnitude."""
    forward, _ = attempts
    dt = bodies["floor"].dt
    for a in forward:
        got = (derived_ddq(trial_frame(a.trial).drop(DDQ_COLS), dt, QUADRUPED)
               .select(DDQ_COLS).to_numpy())
        assert np.isnan(got[-1]).all()
        bound = 2 * np.finfo(np.float32).eps * np.abs(a.trial.dq).max() / dt
        np.testing.assert_allclose(got[:-1], a.trial.ddq[:-1], rtol=0, atol=bound)
        assert np.abs(a.trial.ddq[:-1]).max() > 100 * bound


def test_polars_pandas_duckdb_read_the_same_records(attempts, tmp_path):
    forward, back = attempts
    path = tmp_path / "backward_trials.parquet"
    frame = attempts_frame([forward[0], back])
    io.write_parquet(frame, path, {"seed": 0})
    pol = pl.read_parquet(path)
    pan = pd.read_parquet(path)
    con = duckdb.connect()
    duck = pl.from_arrow(con.sql(f"SELECT * FROM read_parquet('{path}')").to_arrow_table())
    assert pol.columns == list(pan.columns) == duck.columns == frame.columns
    np.testing.assert_array_equal(pol["qpos_rootz"].to_numpy(), pan["qpos_rootz"].to_numpy())
    np.testing.assert_array_equal(duck.select(ACT_COLS).to_numpy(),
                                  frame.select(ACT_COLS).to_numpy())
    # air has no root, the floor 4 root coordinates: duckdb sees air's as NULL
    n_null = con.execute(f"SELECT count(*) FROM read_parquet('{path}') "
                         "WHERE qpos_root_roll IS NULL AND \"case\" = 'air'").fetchone()[0]
    assert n_null == len(back.trial)
    meta = con.execute(f"SELECT value FROM parquet_kv_metadata('{path}') WHERE key = 'g2p'"
                       ).fetchone()[0]
    assert b'"seed": 0' in meta


def test_compare_is_bitwise_on_shared_columns_and_kept_attempts(attempts, tmp_path):
    forward, _ = attempts
    ref, new = tmp_path / "ref", tmp_path / "new"
    full = attempts_frame(forward).with_columns(pl.lit(1.0).alias("ddq_x"))
    io.write_parquet(full, ref / "trials.parquet", {"seed": 0})
    io.write_parquet(attempts_frame(kept_records(forward, False)), new / "trials.parquet",
                     {"seed": 1})  # other metadata: not compared
    assert compare.compare_roots(ref, new)[0] == []
    bad = attempts_frame(kept_records(forward, False))
    bad = bad.with_columns(pl.when(pl.int_range(pl.len()) == 7).then(-pl.col("q_rb_thigh"))
                           .otherwise(pl.col("q_rb_thigh")).alias("q_rb_thigh"))
    io.write_parquet(bad, new / "trials.parquet", {"seed": 0})
    diffs, _ = compare.compare_roots(ref, new)
    assert diffs == ["trials.parquet: column q_rb_thigh: values differ"]
    (new / "trials.parquet").unlink()
    assert compare.compare_roots(ref, new)[0] == ["trials.parquet: missing in NEW"]


def test_compare_tells_nan_apart_only_by_bits():
    a = pl.DataFrame({"x": [1.0, float("nan"), 0.0]})
    assert compare.compare_frames(a, a.clone()) == []
    assert compare.compare_frames(a, pl.DataFrame({"x": [1.0, float("nan"), -0.0]})) == [
        "column x: values differ"]
    assert compare.compare_frames(a, pl.DataFrame({"x": [1.0, None, 0.0]})) == [
        "column x: values differ"]


def test_spread_shifts_weigh_a_group_mean_against_the_seeds_spread():
    rng = np.random.default_rng(0)
    ref = pl.DataFrame({"task": ["a"] * 10 + ["b"] * 10, "case": "floor",
                        "seed": list(range(10)) * 2,
                        "rmse_rad": np.r_[rng.normal(1.0, 0.1, 10), rng.normal(2.0, 0.2, 10)]})
    sd_a = float(ref["rmse_rad"][:10].std())
    new = ref.with_columns(pl.when(pl.col("task") == "a").then(pl.col("rmse_rad") + sd_a)
                           .otherwise(pl.col("rmse_rad")).alias("rmse_rad"))
    got = compare.spread_shifts(ref, new).sort("task")
    assert got["metric"].to_list() == ["rmse_rad", "rmse_rad"]
    assert got["d"][0] == pytest.approx(1.0)  # shifted by one sd: same spread after
    assert got["z"][0] == pytest.approx(np.sqrt(10 / 2))
    assert got["d"][1] == 0.0 and got["mean_ref"][1] == got["mean_new"][1]


def test_paired_shifts_see_a_shift_the_spread_hides():
    """Every seed moved by a tenth of the seeds' sd: d is 0.1, but paired by seed the shift is
    certain (p far below 0.001); an unchanged group has no per-seed difference."""
    rng = np.random.default_rng(0)
    ref = pl.DataFrame({"task": ["a"] * 10 + ["b"] * 10, "case": "floor",
                        "seed": list(range(10)) * 2,
                        "rmse_rad": np.r_[rng.normal(1.0, 0.1, 10), rng.normal(2.0, 0.2, 10)]})
    sd_a = float(ref["rmse_rad"][:10].std())
    noise = np.r_[rng.normal(0.0, 0.001 * sd_a, 10), np.zeros(10)]
    new = ref.with_columns(pl.when(pl.col("task") == "a")
                           .then(pl.col("rmse_rad") + 0.1 * sd_a + noise)
                           .otherwise(pl.col("rmse_rad")).alias("rmse_rad"))
    spread = compare.spread_shifts(ref, new).sort("task")
    assert spread["d"][0] == pytest.approx(0.1, abs=0.01)
    got = compare.paired_shifts(ref, new).sort("task")
    assert got["n"].to_list() == [10, 10]
    assert got["mean_diff"][0] == pytest.approx(0.1 * sd_a, rel=0.05)
    assert got["p"][0] < 1e-6
    assert got["mean_diff"][1] == 0.0 and got["sd_diff"][1] == 0.0


def test_spread_report_of_a_root_against_itself_says_nothing_moved(tmp_path):
    """Two equal roots (``g2p compare REF NEW --spread`` before a change moved anything): no
    group has a paired p, and the report says so instead of failing on the empty share."""
    rng = np.random.default_rng(0)
    errors = pl.DataFrame({"task": ["a"] * 10, "case": "floor", "seed": list(range(10)),
                           "rmse_rad": rng.normal(1.0, 0.1, 10)})
    anova = pl.DataFrame({k: ["x"] for k in compare.ANOVA_KEYS}).with_columns(
        p=pl.lit(0.5), stars=pl.lit(""))
    (tmp_path / "tables").mkdir()
    for name, df in (("forward", errors), ("backward", errors), ("anova", anova)):
        io.write_parquet(df, tmp_path / "tables" / f"{name}.parquet", {})
    lines = compare.spread_report(tmp_path, tmp_path)
    paired = [line for line in lines if "paired by seed" in line]
    assert len(paired) == 2 and all("no group has a p" in p for p in paired)
    assert lines[-1] == "anova: 1 rows matched, stars changed in 0"
