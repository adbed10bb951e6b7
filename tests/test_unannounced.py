"""An unannounced stage (a curriculum entry ``{case: floor, babble: false}``): no babbling on its
case, its first row is attempt 1 of the map carried over, and its config errors."""

from __future__ import annotations

import copy
import re

import pytest
import yaml

from g2p import settings as settings_mod
from g2p.config import ConfigError, Configuration, validate
from g2p.learning import curriculum as learn

CONF = Configuration(feedback=True, tactile=True, ann="multi")
UNANNOUNCED = {"case": "floor", "babble": False}


def _short(cfg: dict, order: list) -> dict:
    """test_learn's tiny run (2 s babbling, 1 s task, one refinement) of curriculum ``order``,
    always named ``short``: the net seed and the scaling babbling do not depend on the order."""
    c = copy.deepcopy(cfg)
    c["babble"]["duration_s"] = 2.0
    c["task"]["cyclical"]["duration_s"] = 1.0
    c["learn"]["refinements"] = 1
    c["ann"]["epochs_babble"] = 3
    c["ann"]["epochs_refine"] = 2
    c["curricula"] = {"short": order}
    c["study"]["curricula"] = ["short"]
    c["render"]["videos"]["curriculum"] = "short"
    c.pop("injury", None)
    return validate(c)


def _counting_babble(monkeypatch) -> list[tuple[str, int]]:
    """The cases ``run_curriculum`` babbles on, in order, with each babbling's steps (the
    scaling babbling aside)."""
    calls: list[tuple[str, int]] = []
    real = learn.babble

    def counted(settings, body, seed, *stream):
        trial = real(settings, body, seed, *stream)
        calls.append((body.case, len(trial)))
        return trial

    monkeypatch.setattr(learn, "babble", counted)
    return calls


@pytest.fixture(scope="module")
def announced(cfg):
    """The same run with the floor announced (the paper's: it babbles there first)."""
    s = settings_mod.from_config(_short(cfg, ["air", "floor"]))
    return learn.run_curriculum(s, "short", "cyclical", CONF, seed=3, backward_test=False)


def test_plain_names_parse_as_today_every_stage_babbles(cfg):
    s = settings_mod.from_config(cfg)
    assert s.curricula["E2H"] == ("air", "floor", "light", "heavy")
    assert settings_mod.stage_babbles(s, "E2H") == (True,) * 4


def test_a_mapping_entry_parses_to_its_case_and_no_babbling(cfg):
    s = settings_mod.from_config(_short(cfg, ["air", UNANNOUNCED,
                                               {"case": "light", "babble": True}]))
    assert s.curricula["short"] == ("air", "floor", "light")
    assert settings_mod.stage_babbles(s, "short") == (True, False, True)


def test_an_unannounced_stage_babbles_nowhere_and_starts_at_attempt_1(cfg, monkeypatch):
    s = settings_mod.from_config(_short(cfg, ["air", UNANNOUNCED]))
    calls = _counting_babble(monkeypatch)
    stages = []
    r = learn.run_curriculum(s, "short", "cyclical", CONF, seed=3, backward_test=False,
                             on_stage=lambda stage, case, attempts, model, ref:
                             stages.append((stage, case, [a.refinement for a in attempts])))
    assert [c for c, _ in calls] == ["air"]  # the floor is never babbled on
    assert [(a.stage, a.case, a.refinement) for a in r.forward] == [
        (0, "air", 1), (0, "air", 2), (1, "floor", 1), (1, "floor", 2)]
    assert stages == [(0, "air", [1, 2]), (1, "floor", [1, 2])]
    # the rows trained on: the air's babbling and its first attempt, then the floor's first
    # attempt (no babbling rows of the floor)
    assert r.data.n == calls[0][1] + 2 * len(r.forward[0].trial)


def test_attempt_1_runs_the_map_the_previous_stage_left(cfg, announced):
    s = settings_mod.from_config(_short(cfg, ["air", UNANNOUNCED]))
    r = learn.run_curriculum(s, "short", "cyclical", CONF, seed=3, backward_test=False)
    before = {(a.stage, a.refinement): a.rmse_rad for a in announced.forward}
    after = {(a.stage, a.refinement): a.rmse_rad for a in r.forward}
    # the air stage is the same run; the floor's attempt 1 is the announced run's refinement 0
    # (the air's final map on the floor, before that stage's babbling), bit for bit
    assert after[(0, 1)] == before[(0, 1)] and after[(0, 2)] == before[(0, 2)]
    assert after[(1, 1)] == before[(1, 0)]
    assert (1, 0) not in after


def test_a_stage_that_babbles_still_gets_its_babbling_after_an_unannounced_one(cfg,
                                                                                monkeypatch):
    s = settings_mod.from_config(_short(cfg, ["air", UNANNOUNCED, "floor"]))
    calls = _counting_babble(monkeypatch)
    r = learn.run_curriculum(s, "short", "cyclical", CONF, seed=3, backward_test=False)
    assert [c for c, _ in calls] == ["air", "floor"]  # the third stage's (its repeat stream)
    assert [(a.stage, a.refinement) for a in r.forward][2:] == [(1, 1), (1, 2), (2, 0), (2, 1),
                                                                (2, 2)]


@pytest.mark.parametrize(("entry", "key"), [
    ({"case": "light", "babble": "no"}, "curricula.E2H.2.babble"),
    ({"case": "light", "babble": False, "when": 3}, "curricula.E2H.2.when"),
    ({"case": "light"}, "curricula.E2H.2"),
    ({"case": "moon", "babble": False}, "curricula.E2H"),
])
def test_a_malformed_entry_is_one_error_naming_its_key(fresh_cfg, entry, key):
    fresh_cfg["curricula"]["E2H"][2] = entry
    with pytest.raises(ConfigError, match=re.escape(f"'{key}'")):
        validate(fresh_cfg)


def test_the_first_stage_cannot_be_unannounced(fresh_cfg):
    fresh_cfg["curricula"]["H2E"][0] = {"case": "heavy", "babble": False}
    with pytest.raises(ConfigError, match=re.escape("'curricula.H2E.0.babble'")):
        validate(fresh_cfg)
    fresh_cfg["curricula"]["H2E"][0] = {"case": "heavy", "babble": True}  # the same as a name
    validate(fresh_cfg)


def test_a_dry_run_plans_no_babbling_of_the_unannounced_case(tmp_path):
    from test_pipeline import TINY, copy_workflow, smk

    work = copy_workflow(tmp_path)
    (work / "config" / "unannounced.yaml").write_text(yaml.safe_dump(
        {"curricula": {"tiny": ["air", UNANNOUNCED]}}))
    proc = smk(work, "-n", "--cores", "1", *TINY, "config/unannounced.yaml")
    out = proc.stdout + proc.stderr
    babbled = set(re.findall(r"results/tiny/babble/(\w+)/", out))
    assert babbled == {"air"}, babbled
    learn_inputs = [line for line in out.splitlines()
                    if line.strip().startswith("input:") and "/scaling/" in line]
    assert learn_inputs and all("babble/floor" not in line for line in learn_inputs)
    assert all("babble/air/seed" in line for line in learn_inputs)


def test_the_benchmark_counts_neither_babbling_nor_refinement_0_of_an_unannounced_stage(cfg):
    from g2p.body.cases import load_case
    from g2p.learning.babble import n_steps
    from g2p.tools.bench import study_steps

    plain = settings_mod.from_config(_short(cfg, ["air", "floor"]))
    quiet = settings_mod.from_config(_short(cfg, ["air", UNANNOUNCED]))
    dt = load_case(plain, "floor").dt
    runs = len(plain.study.configurations) * len(plain.seeds)
    saved = len(plain.seeds) * n_steps(plain.babble.duration_s, dt) + runs * sum(
        n_steps(plain.task[t].duration_s, dt) for t in plain.study.tasks)
    a, b = study_steps(plain), study_steps(quiet)
    assert a["floor"] - b["floor"] == saved
    assert {k: v for k, v in a.items() if k != "floor"} == {
        k: v for k, v in b.items() if k != "floor"}


def test_the_tiny_preset_with_an_unannounced_floor_learns_without_its_babbling(tmp_path):
    import polars as pl
    from test_pipeline import CORES, TINY, TINY_TIMEOUT, copy_workflow, smk

    work = copy_workflow(tmp_path)
    (work / "config" / "unannounced.yaml").write_text(yaml.safe_dump(
        {"curricula": {"tiny": ["air", UNANNOUNCED]}}))
    smk(work, "results/tiny/tables/forward.parquet", *CORES, *TINY, "config/unannounced.yaml",
        timeout=TINY_TIMEOUT)
    root = work / "results" / "tiny"
    assert not (root / "babble" / "floor").exists()
    forward = pl.read_parquet(root / "tables" / "forward.parquet")
    per_stage = forward.group_by("feedback", "tactile", "ann", "task", "seed", "stage",
                                 "case").agg(pl.col("refinement").sort())
    assert len(per_stage) == 2 * 2 * 2  # 2 configurations x 2 seeds x 2 stages
    assert set(map(tuple, per_stage["refinement"].to_list())) == {(1, 2)}
    assert sorted(set(zip(per_stage["stage"], per_stage["case"], strict=True))) == [
        (0, "air"), (1, "floor")]
