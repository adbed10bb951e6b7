"""g2p.tools.bench's closed-loop breakdown and the nonlinear map's step (their figures are
printed, not asserted: no timed tests)."""

from __future__ import annotations

import math

import pytest

from g2p import settings as settings_mod
from g2p.tools import bench


def test_loop_breakdown_times_the_same_work(settings):
    res = bench.bench_loop(settings, "floor", n_steps=300, repeats=2)
    keys = ("bare_us", "replay_us", "closed_us", "python_closed_us", "controller_us")
    assert all(res[k] > 0 and res["min_us"][k] > 0 for k in keys)
    assert res["min_us"]["closed_us"] <= res["closed_us"]
    assert (res["case"], res["n_steps"], res["repeats"]) == ("floor", 300, 2)


def test_replay_writes_the_recorded_rows():
    import numpy as np

    act = np.arange(24.0).reshape(2, 12)
    out = np.empty(12)
    replay = bench._replayer(act)
    replay(1, np.zeros(8), np.zeros(4), out)
    assert np.array_equal(out, act[1])


def test_loop_on_an_unknown_case_names_it(config_path, capsys):
    with pytest.raises(SystemExit):
        bench.main(["--config", str(config_path), "--loop", "moon"])
    assert "no case 'moon'" in capsys.readouterr().err


def test_loop_and_learn_are_one_bench_or_the_other(capsys):
    with pytest.raises(SystemExit):
        bench.main(["--learn", "--loop", "floor"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_learn_bench_replays_exactly_the_curriculum_steps(config_path):
    tiny = settings_mod.load(config_path, config_path.parent / "tiny.yaml")
    res = bench.bench_learn(tiny)
    assert res["learn_replay_floor_s"] > 0  # its step count checked against the run's inside
    assert res["learn_sim_over_replay"] == pytest.approx(
        res["learn_sim_s"] / res["learn_replay_floor_s"])
    assert res["learn_steps"] == sum(res["learn_steps_by_case"].values())


def test_map_bench_times_both_loops_on_the_same_steps(settings):
    res = bench.bench_map(settings, "floor", n_steps=200, repeats=3)
    a = settings.ann.of("tanh")
    assert (res["case"], res["activation"], res["structure"]) == ("floor", "tanh", "multi")
    assert (res["hidden_single"], res["hidden_multi"]) == (a.hidden_single, a.hidden_multi)
    assert (res["n_steps"], res["repeats"], len(res["ratios"])) == (200, 3, 3)
    assert res["steps"] == {"affine": 200, "nonlinear": 200} and res["single"]["steps"] == 200
    for x in (res["ratio"], res["single"]["ratio"], *res["ratios"]):
        assert math.isfinite(x) and x > 0
    assert min(res["ratios"]) <= res["ratio"] <= max(res["ratios"])
    assert all(res[k] > 0 for k in ("affine_step_us", "nonlinear_step_us", "mj_step_us",
                                    "mj_step_nonlinear_us"))
    assert set(res["min_us"]) == {"affine", "nonlinear", "single"}
    assert res["ratio_of_minima"] == res["min_us"]["nonlinear"] / res["min_us"]["affine"] > 0
    assert res["ratio_over_floor"] == pytest.approx(
        res["nonlinear_over_floor"] / res["affine_over_floor"])
    assert res["target_ratio"] == bench.MAP_TARGET_RATIO
    assert res["meets_target"] == (res["ratio"] <= res["target_ratio"])
    assert bench.map_line(res).startswith("floor, tanh multi")


def test_map_options_need_the_map_bench(config_path, capsys):
    with pytest.raises(SystemExit):
        bench.main(["--config", str(config_path), "--activation", "tanh"])
    assert "only with --map" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bench.main(["--config", str(config_path), "--map", "moon"])
    assert "--map: no case 'moon'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bench.main(["--map", "--learn"])
    assert "not allowed with argument" in capsys.readouterr().err
