"""Config validation (schema + cross-references), configuration names, seeded streams, hashes."""

from __future__ import annotations

import copy
import hashlib
import json

import numpy as np
import pytest
import yaml

from g2p.config import (
    ANNS,
    ConfigError,
    Configuration,
    config_hash,
    configurations,
    deep_merge,
    load,
    load_schema,
    rng,
    validate,
)


def test_default_config_validates(cfg):
    assert validate(copy.deepcopy(cfg)) == cfg


def _raises(cfg: dict, *needles: str) -> str:
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    msg = str(err.value)
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    return msg


def test_mistyped_key(fresh_cfg):
    fresh_cfg["babble"]["durations_s"] = fresh_cfg["babble"].pop("duration_s")
    _raises(fresh_cfg, "babble", "durations_s", "duration_s")


def test_unknown_top_level_key(fresh_cfg):
    fresh_cfg["bable"] = {}
    _raises(fresh_cfg, "bable", "babble")


def test_missing_key(fresh_cfg):
    del fresh_cfg["ann"]["lr"]
    _raises(fresh_cfg, "'ann'", "lr")


def test_missing_section(fresh_cfg):
    del fresh_cfg["audit"]
    _raises(fresh_cfg, "audit")


def test_negative_duration(fresh_cfg):
    fresh_cfg["babble"]["duration_s"] = -1.0
    _raises(fresh_cfg, "babble.duration_s")


def test_batch_block_must_divide_batch_size(fresh_cfg):
    fresh_cfg["ann"]["batch_block"] = 48  # 4096 = 2**12
    _raises(fresh_cfg, "ann.batch_block", "48", "4096")


def test_zero_timestep(fresh_cfg):
    fresh_cfg["body"]["timestep"] = 0
    _raises(fresh_cfg, "body.timestep")


def test_unknown_case_in_curriculum(fresh_cfg):
    fresh_cfg["curricula"]["E2H"] = ["air", "moon"]
    msg = _raises(fresh_cfg, "curricula.E2H", "moon")
    for c in ("air", "floor", "light", "heavy"):
        assert c in msg


def test_curriculum_names_undefined_case(fresh_cfg):
    del fresh_cfg["cases"]["heavy"]
    _raises(fresh_cfg, "curricula.E2H", "heavy", "air", "floor", "light")


def test_a_new_case_is_a_config_entry(fresh_cfg):
    fresh_cfg["cases"]["moon"] = {"fixed": True, "floor": False, "load_density": None}
    fresh_cfg["curricula"]["E2M"] = ["air", "moon"]
    validate(fresh_cfg)
    fresh_cfg["cases"]["moon"]["gravity"] = 1.6  # what a case cannot set
    _raises(fresh_cfg, "cases.moon", "gravity", "fixed", "floor", "load_density")
    del fresh_cfg["cases"]["moon"]["gravity"]
    fresh_cfg["cases"]["the moon"] = fresh_cfg["cases"].pop("moon")
    _raises(fresh_cfg, "cases", "the moon")


def test_unknown_task(fresh_cfg):
    fresh_cfg["study"]["tasks"] = ["cyclical", "walk"]
    _raises(fresh_cfg, "study.tasks", "walk", "cyclical", "p2p")


def test_unknown_study_curriculum(fresh_cfg):
    fresh_cfg["study"]["curricula"] = ["E2H", "X2Y"]
    _raises(fresh_cfg, "study.curricula", "X2Y", "E2H", "H2E")


def test_scaling_case_must_exist(fresh_cfg):
    del fresh_cfg["cases"]["floor"]
    fresh_cfg["curricula"] = {"E2H": ["air"], "H2E": ["air"]}
    _raises(fresh_cfg, "learn.scaling_case", "floor")


def test_hybrid_needs_tactile(fresh_cfg):
    fresh_cfg["study"]["configurations"].append(
        {"feedback": True, "tactile": False, "ann": "hybrid"})
    i = len(fresh_cfg["study"]["configurations"]) - 1
    _raises(fresh_cfg, f"study.configurations.{i}", "hybrid", "tactile")


def test_unknown_ann(fresh_cfg):
    fresh_cfg["study"]["configurations"][0]["ann"] = "deep"
    _raises(fresh_cfg, "study.configurations.0.ann", "deep", "single", "multi", "hybrid")


@pytest.mark.parametrize("path, value", [
    (("ann", "hidden_single"), "24"),
    (("ann", "hidden_single"), 2.5),
    (("body", "timestep"), True),
    (("cases", "air", "fixed"), "yes"),
    (("babble", "high"), 1.5),
    (("task", "p2p", "n_targets"), 0),
    (("learn", "error_window"), 0),
])
def test_wrong_type_or_value(fresh_cfg, path, value):
    d = fresh_cfg
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    _raises(fresh_cfg, ".".join(path))


@pytest.mark.parametrize("key", ["body.leg.thigh_range", "task.cyclical.shin_range",
                                 "task.p2p.thigh_range"])
def test_empty_range(fresh_cfg, key):
    d = fresh_cfg
    *head, last = key.split(".")
    for k in head:
        d = d[k]
    d[last] = [0.5, -0.5]
    _raises(fresh_cfg, key)


def test_babble_low_above_high(fresh_cfg):
    fresh_cfg["babble"]["low"] = 0.8
    fresh_cfg["babble"]["high"] = 0.2
    _raises(fresh_cfg, "babble")


def test_duplicate_seeds(fresh_cfg):
    fresh_cfg["seeds"] = [0, 1, 0]
    _raises(fresh_cfg, "seeds")


def test_load_merges_overrides(tmp_path, cfg, config_path):
    extra = tmp_path / "extra.yaml"
    extra.write_text(yaml.safe_dump({"babble": {"duration_s": 5.0}, "seeds": [7]}))
    merged = load(config_path, extra)
    assert merged["babble"]["duration_s"] == 5.0
    assert merged["babble"]["switch_rate_hz"] == cfg["babble"]["switch_rate_hz"]  # kept
    assert merged["seeds"] == [7]
    assert cfg["babble"]["duration_s"] == 60.0  # the base is untouched


def test_load_validates_overrides(tmp_path, config_path):
    extra = tmp_path / "bad.yaml"
    extra.write_text(yaml.safe_dump({"babble": {"duration_s": -5.0}}))
    with pytest.raises(ConfigError, match="babble.duration_s"):
        load(config_path, extra)


def test_load_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load(tmp_path / "nope.yaml")


def test_deep_merge_does_not_mutate():
    base = {"a": {"b": 1, "c": 2}, "d": 3}
    out = deep_merge(base, {"a": {"b": 5}})
    assert out == {"a": {"b": 5, "c": 2}, "d": 3}
    assert base == {"a": {"b": 1, "c": 2}, "d": 3}


# ----------------------------------------------------------------------------- Configuration


def test_configuration_names_round_trip():
    for fb in (False, True):
        for tac in (False, True):
            for ann in ANNS:
                if ann == "hybrid" and not tac:
                    continue
                c = Configuration(fb, tac, ann)
                assert Configuration.parse(c.name) == c
    c = Configuration.parse("fb1-tac1-multi")
    assert c == Configuration(feedback=True, tactile=True, ann="multi")
    assert c.name == "fb1-tac1-multi"
    assert Configuration.parse("fb0-tac0-single").as_dict() == {
        "feedback": False, "tactile": False, "ann": "single"}


@pytest.mark.parametrize("name", ["fb2-tac1-multi", "fb1-tac1", "fb1-tac1-multi-x", "",
                                  "fb1_tac1_multi", "fb1-tac1-deep", "fb1-tac0-hybrid",
                                  "tac1-fb1-multi"])
def test_bad_configuration_names(name):
    with pytest.raises(ConfigError):
        Configuration.parse(name)


def test_configuration_errors():
    with pytest.raises(ConfigError, match="single"):
        Configuration(True, True, "deep")
    with pytest.raises(ConfigError, match="tactile"):
        Configuration(True, False, "hybrid")


def test_configurations_from_config(cfg):
    confs = configurations(cfg)
    assert len(confs) == len(cfg["study"]["configurations"])
    names = [c.name for c in confs]
    assert len(set(names)) == len(names)
    assert "fb1-tac1-multi" in names and "fb0-tac0-single" in names


# ----------------------------------------------------------------------------- rng, hash


def test_rng_reproducible():
    a = rng(3, "babble", "air").random(10)
    np.testing.assert_array_equal(a, rng(3, "babble", "air").random(10))


def test_rng_independent_by_name_and_seed():
    base = rng(3, "babble", "air").random(10)
    for other in (rng(3, "babble", "floor"), rng(4, "babble", "air"), rng(3, "babble"),
                  rng(3, "air", "babble"), rng(3, "babbleair"), rng(3)):
        assert not np.allclose(base, other.random(10))


def test_rng_streams_do_not_shift_each_other():
    a1 = rng(0, "p2p", "air").random(5)
    _ = rng(0, "nets", "air").random(1000)  # using another stream changes nothing
    np.testing.assert_array_equal(a1, rng(0, "p2p", "air").random(5))
    # int and str parts name the same stream
    np.testing.assert_array_equal(rng(0, "rep", 2).random(3), rng(0, "rep", "2").random(3))


def test_config_hash_stable_and_sensitive(cfg):
    h = config_hash(cfg["body"])
    assert len(h) == 16 and int(h, 16) >= 0
    assert h == config_hash(copy.deepcopy(cfg["body"]))
    blob = json.dumps(cfg["body"], sort_keys=True, separators=(",", ":"), default=str)
    assert h == hashlib.sha256(blob.encode()).hexdigest()[:16]
    assert config_hash({"a": 1, "b": 2}) == config_hash({"b": 2, "a": 1})  # key order
    changed = copy.deepcopy(cfg["body"])
    changed["muscle"]["gear"] = 2.0
    assert config_hash(changed) != h
    assert config_hash({"a": 1}) != config_hash({"a": 1.5})
    assert config_hash([1, 2]) != config_hash([2, 1])


@pytest.mark.parametrize(("task", "joint", "box"), [
    ("cyclical", "thigh_range", "below"),
    ("cyclical", "shin_range", "above"),
    ("p2p", "thigh_range", "above"),
    ("p2p", "shin_range", "below"),
])
def test_task_box_outside_joint_range(fresh_cfg, task, joint, box):
    jlo, jhi = fresh_cfg["body"]["leg"][joint]
    fresh_cfg["task"][task][joint] = [jlo - 0.01, jhi - 0.1] if box == "below" else [
        jlo + 0.1, jhi + 0.01]
    msg = _raises(fresh_cfg, f"task.{task}.{joint}", f"body.leg.{joint}")
    assert str(jlo) in msg and str(jhi) in msg, msg


def test_task_box_equal_to_joint_range_allowed(fresh_cfg):
    for task in ("cyclical", "p2p"):
        for joint in ("thigh_range", "shin_range"):
            fresh_cfg["task"][task][joint] = list(fresh_cfg["body"]["leg"][joint])
    validate(fresh_cfg)


@pytest.mark.parametrize("box", [[-0.3, -0.3], [-0.3, -0.8]], ids=["empty", "reversed"])
def test_task_box_empty(fresh_cfg, box):
    fresh_cfg["task"]["p2p"]["thigh_range"] = box
    _raises(fresh_cfg, "task.p2p.thigh_range")


@pytest.mark.parametrize("root", ["", "results/", "my results", "a/../b b"])
def test_bad_results_root(fresh_cfg, root):
    fresh_cfg["results_root"] = root
    _raises(fresh_cfg, "results_root")


def test_presets_validate_under_their_own_results_roots(config_path):
    presets = ["quick", "tiny", "wide", "authors", "myofinger", "myoelbow"]
    roots = {"default": load(config_path)["results_root"]}
    for name in presets:
        roots[name] = load(config_path, config_path.with_name(f"{name}.yaml"))["results_root"]
    assert len(set(roots.values())) == len(roots), f"presets share a results root: {roots}"
    wide = load(config_path, config_path.with_name("wide.yaml"))
    default = load(config_path)
    # the wide preset changes the task box and the leg's springs (design pass 3), nothing else
    assert wide["learn"] == default["learn"] and wide["task"] != default["task"]
    springs = {"thigh_stiffness", "shin_stiffness", "thigh_springref", "shin_springref"}
    leg, wide_leg = default["body"]["leg"], wide["body"]["leg"]
    changed = {k for k in leg if wide_leg[k] != leg[k]}
    assert changed == springs, changed
    assert {k: v for k, v in wide["body"].items() if k != "leg"} == \
        {k: v for k, v in default["body"].items() if k != "leg"}
    chosen = load(config_path, config_path.with_name("wide.yaml"),
                  config_path.parents[1] / "docs" / "design" / "wide" / "k80-o-g10-d6-4.yaml")
    assert chosen["body"] == wide["body"], "config/wide.yaml is not pass 3's chosen candidate"


def test_design_files_validate(config_path):
    design = config_path.parents[1] / "docs" / "design"
    files = sorted(design.rglob("*.yaml"))
    assert files, "no design candidate files"
    for f in files:
        load(config_path, f)


@pytest.mark.parametrize(("path", "value"), [
    (("body", "torso", "start_height"), 0),
    (("body", "torso", "start_height"), "high"),
    (("body", "load", "pos"), [0.0, 0.0]),
    (("body", "load", "pos"), [0.0, "up", 0.1]),
    (("body", "contact", "collide_visual"), "yes"),
    (("body", "contact", "collide_wrap"), 1),
    (("body", "leg", "thigh_limb"), {"pos": [0.0, -0.1], "pitch": 0.5, "half_length": -0.1}),
    (("body", "leg", "shin_limb"), {"pos": [0.0, -0.1], "pitch": 0.5}),
    (("body", "leg", "shin_limb"), {"pos": [0.0], "pitch": 0.5, "half_length": 0.1}),
    (("body", "leg", "touch_site"), {"pos": [0.1, -0.2], "pitch": "down"}),
    (("body", "leg", "touch_site"), {"pos": [0.1, -0.2], "pitch": 0.0, "size": 1}),
    (("body", "muscle", "lengthrange"), "auto"),
], ids=["start-zero", "start-text", "load-pair", "load-text", "visual-text", "wrap-int",
        "limb-negative", "limb-missing", "limb-short", "touch-text", "touch-extra", "lr-enum"])
def test_bad_body_pose_settings_name_their_key(fresh_cfg, path, value):
    d = fresh_cfg
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    _raises(fresh_cfg, ".".join(path))


@pytest.mark.parametrize("key", ["start_height", "pos", "thigh_limb", "touch_site",
                                 "lengthrange", "collide_wrap"])
def test_body_pose_settings_are_required(fresh_cfg, key):
    section = {"start_height": "torso", "pos": "load", "thigh_limb": "leg",
               "touch_site": "leg", "lengthrange": "muscle", "collide_wrap": "contact"}[key]
    del fresh_cfg["body"][section][key]
    _raises(fresh_cfg, f"body.{section}", key)


@pytest.mark.parametrize(("path", "value", "needles"), [
    (("feedback", "kp"), float("nan"), ["feedback.kp", "NaN", "finite"]),
    (("ann", "lr"), float("inf"), ["ann.lr", "infinite", "finite"]),
    (("body", "integrator"), "Verlet", ["body.integrator", "'Verlet'", "RK4", "implicitfast"]),
    (("babble", "duration_s"), -1, ["babble.duration_s", "-1", "> 0"]),
    (("learn", "refinements"), 2.5, ["learn.refinements", "2.5", "integer"]),
    (("body", "torso", "half_size"), [0.5, 0.25], ["body.torso.half_size", "at least 3"]),
    (("study", "tasks"), ["walk"], ["study.tasks.0", "'walk'", "cyclical", "p2p"]),
    (("babble", "duraton_s"), 5, ["babble", "duraton_s", "duration_s", "switch_rate_hz"]),
], ids=["nan", "inf", "enum", "bound", "type", "length", "task", "typo"])
def test_bad_config_message_names_key_value_and_allowed(fresh_cfg, path, value, needles):
    d = fresh_cfg
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    msg = _raises(fresh_cfg, *needles)
    assert len(msg.splitlines()) <= 3 and len(msg) < 400, msg


def test_schema_vocabularies_match_the_code():
    from g2p.settings import TASKS

    schema = load_schema()
    study = schema["properties"]["study"]["properties"]
    assert tuple(study["tasks"]["items"]["enum"]) == TASKS
    ann = study["configurations"]["items"]["properties"]["ann"]["enum"]
    assert tuple(ann) == ANNS
    assert tuple(schema["properties"]["task"]["required"]) == TASKS


def test_render_section_is_checked(fresh_cfg):
    bad = copy.deepcopy(fresh_cfg)
    bad["render"]["videos"]["curriculum"] = "E2X"
    _raises(bad, "render.videos.curriculum", "E2X", "E2H")
    bad = copy.deepcopy(fresh_cfg)
    bad["render"]["width"] = 641  # H.264 (yuv420p) needs even sizes
    _raises(bad, "render.width", "641")
    bad = copy.deepcopy(fresh_cfg)
    bad["render"]["videos"]["best"] = "fb2-tac1-multi"
    _raises(bad, "render.videos.best", "fb2-tac1-multi")
    bad = copy.deepcopy(fresh_cfg)
    bad["render"]["preset"] = "fastest"  # not an x264 preset
    _raises(bad, "render.preset", "fastest")


@pytest.mark.parametrize(("written", "fixed"), [
    ("1e-3", "1.0e-3"), ("2.5E4", "2.5e+4"), ("3e+2", "3.0e+2"), ("1.e-3", None)])
def test_a_number_yaml_reads_as_a_string_says_how_to_write_it(tmp_path, config_path, written,
                                                               fixed):
    """YAML 1.1 reads ``1e-3`` as a string; the error says to write ``1.0e-3`` (or, for what
    YAML does read as a number, that is what it becomes)."""
    extra = tmp_path / "extra.yaml"
    extra.write_text(f"ann:\n  lr: {written}\n")
    if fixed is None:
        assert load(config_path, extra)["ann"]["lr"] == float(written)
        return
    with pytest.raises(ConfigError, match="ann.lr") as err:
        load(config_path, extra)
    assert f"write {fixed}" in str(err.value) and "\n" not in str(err.value)
    fixed_file = tmp_path / "fixed.yaml"
    fixed_file.write_text(f"ann:\n  lr: {fixed}\n")
    assert load(config_path, fixed_file)["ann"]["lr"] == float(written)
