"""A body read from an MJCF file (g2p.body.mjcf): MyoSuite's finger and elbow, and every bad input
of ``body.mjcf`` failing once, with a ConfigError naming its key."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from g2p import settings
from g2p.body import check, mjcf
from g2p.config import ConfigError, deep_merge
from g2p.settings import MjcfBody, MjcfLimb, MjcfLoad

ROOT = Path(__file__).resolve().parents[1]
FINGER = "myo_sim:models/legacy/finger/myofinger_v0.xml"
ELBOW = "myo_sim:models/legacy/elbow/myoelbow_2dof6muscles.xml"
FINGER_JOINTS = ("IFadb", "IFmcp", "IFpip", "IFdip")
FINGER_MUSCLES = ("extn", "adabR", "adabL", "mflx", "dflx")
FINGER_BOXES = {"IFadb": [-0.4, 0.4], "IFmcp": [-0.4, 1.0], "IFpip": [0.0, 1.0],
                "IFdip": [0.0, 1.0]}


def _boxes(ranges: dict[str, list[float]], phase: bool) -> dict:
    return {j: {"range": r, **({"phase_rad": 0.5 * i} if phase else {})}
            for i, (j, r) in enumerate(ranges.items())}


def _mjcf_override(model: str = FINGER, name: str = "finger",
                   boxes: dict[str, list[float]] = FINGER_BOXES) -> dict:
    """The smallest valid study of an MJCF body: the finger in the air, then with a load."""
    return {
        "body": {"mjcf": {"model": model, "name": name, "load": {"body": "distal"}}},
        "cases": {"air": {"fixed": True, "floor": False, "load_density": None},
                  "light": {"fixed": True, "floor": False, "load_density": None,
                            "load_kg": 0.02}},
        "curricula": {"E2H": ["air", "light"], "H2E": ["light", "air"]},
        "study": {"curricula": ["E2H", "H2E"],
                  "configurations": [{"feedback": False, "tactile": False, "ann": "single"},
                                     {"feedback": True, "tactile": False, "ann": "single"}]},
        "learn": {"scaling_case": "air"},
        "task": {"cyclical": {"joints": _boxes(boxes, phase=True)},
                 "p2p": {"joints": _boxes(boxes, phase=False)}},
        "render": {"videos": {"curriculum": "E2H", "best": "fb1-tac0-single",
                              "worst": "fb0-tac0-single"}},
    }


def _default() -> dict:
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def merged(override: dict, base: dict | None = None) -> dict:
    """config/config.yaml, then ``base`` (default: the finger's study), then ``override``."""
    base = _mjcf_override() if base is None else base
    return deep_merge(deep_merge(_default(), copy.deepcopy(base)), copy.deepcopy(override))


def validate(override: dict, base: dict | None = None) -> dict:
    return check.validate(merged(override, base))


def fails(override: dict, *needles: str, base: dict | None = None) -> str:
    """The validation fails with one ConfigError whose message holds every needle."""
    with pytest.raises(ConfigError) as err:
        validate(override, base)
    msg = str(err.value)
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    return msg


def typed(override: dict, base: dict | None = None) -> settings.Settings:
    return settings.from_config(validate(override, base))


# --- the finger, the elbow ---------------------------------------------------------------------


def test_the_default_quadruped_config_still_validates():
    cfg = _default()
    assert check.validate(cfg) is cfg
    assert settings.from_config(cfg).body.mjcf is None


def test_finger_compiles_through_the_mjcf_path():
    s = typed({})
    body = s.body.mjcf
    assert body == MjcfBody(model=FINGER, name="finger", load=MjcfLoad(body="distal"))
    kw = mjcf.compile_case(body, s.case("air"))
    assert set(kw) == {"case", "model", "qpos_start", "qvel_start", "mass_kg", "layout",
                       "touch_start", "free_root"}
    lay = kw["layout"]
    assert lay.n_limbs == 1 and lay.limbs[0].name == "finger"
    assert lay.joint_names == FINGER_JOINTS
    assert lay.muscle_names == FINGER_MUSCLES
    assert not lay.has_touch and lay.touch_cols == ()
    assert (kw["qpos_start"], kw["qvel_start"], kw["touch_start"]) == (0, 0, 0)
    assert kw["free_root"] is False and kw["case"] == "air"
    assert kw["model"].opt.timestep == pytest.approx(0.002)  # the model's own, not body.timestep
    assert s.task.cyclical.joints["IFmcp"].range == (-0.4, 1.0)
    assert s.task.cyclical.joints["IFmcp"].phase_rad == 0.5
    assert s.task.p2p.joints["IFdip"].phase_rad == 0.0


def test_a_load_case_adds_exactly_load_kg():
    s = typed({})
    air = mjcf.compile_case(s.body.mjcf, s.case("air"))
    light = mjcf.compile_case(s.body.mjcf, s.case("light"))
    assert light["mass_kg"] - air["mass_kg"] == pytest.approx(0.02, abs=1e-12)
    model = light["model"]
    load = model.body(mjcf.LOAD_BODY)
    assert model.body(int(load.parentid[0])).name == "distal"
    geom = model.geom(int(model.body_geomadr[load.id]))
    assert (int(geom.contype[0]), int(geom.conaffinity[0])) == (0, 0)
    assert light["layout"] == air["layout"] and light["qpos_start"] == 0


def test_compiled_cases_are_cached_by_settings():
    s = typed({"body": {"mjcf": {"limbs": {"finger": {"joints": list(FINGER_JOINTS),
                                                      "muscles": list(FINGER_MUSCLES)}}}}})
    assert mjcf.compile_case(s.body.mjcf, s.case("air")) is mjcf.compile_case(
        settings.from_config(merged({"body": {"mjcf": {"limbs": {"finger": {
            "joints": list(FINGER_JOINTS), "muscles": list(FINGER_MUSCLES)}}}}})).body.mjcf,
        s.case("air"))


def test_elbow_compiles():
    boxes = {"r_shoulder_elev": [-1.0, 1.5], "r_elbow_flex": [0.1, 2.0]}
    base = _mjcf_override(ELBOW, "arm", boxes)
    base["body"]["mjcf"]["load"] = {"body": "r_ulna_radius_hand", "pos": [0.0, -0.2, 0.0]}
    s = typed({}, base)
    kw = mjcf.compile_case(s.body.mjcf, s.case("light"))
    lay = kw["layout"]
    assert lay.joint_names == ("r_shoulder_elev", "r_elbow_flex")
    assert lay.muscle_names == ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    assert kw["qpos_start"] == 0
    air = mjcf.compile_case(s.body.mjcf, s.case("air"))
    assert kw["mass_kg"] - air["mass_kg"] == pytest.approx(0.02, abs=1e-9)


# --- a model with two limbs and touch sensors (written here) --------------------------------

TINY = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="a">
      <joint name="j0" type="hinge" axis="0 1 0" range="-1 1"/>
      <geom size=".05" mass="0.1"/>
      <site name="sa" size=".02"/>
      <body name="b" pos="0.2 0 0">
        <joint name="j1" type="hinge" axis="0 1 0" range="-1 1"/>
        <joint name="j2" type="slide" axis="1 0 0" range="-0.1 0.1"/>
        <geom size=".05" mass="0.1"/>
        <site name="sb" size=".02"/>
        <site name="sd" pos="0.05 0 0" size=".02"/>
      </body>
    </body>
    <body name="c" pos="0 1 0">
      <joint name="ball" type="ball"/>
      <geom size=".05" mass="0.1"/>
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
  <sensor>
    <touch name="ta" site="sa"/>
    <touch name="tb" site="sb"/>
    <jointpos name="jp" joint="j0"/>
    <touch name="td" site="sd"/>
  </sensor>
</mujoco>
"""
MUSCLES = """<muscle name="m0" joint="j0"/>
    <muscle name="m1" joint="j1"/>
    <muscle name="m2" joint="j2"/>"""
TINY_BOXES = {"j0": [-0.5, 0.5], "j1": [-0.5, 0.5], "j2": [-0.05, 0.05]}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> dict:
    """A valid two-limb tactile study of the tiny model (a config override base)."""
    folder = tmp_path_factory.mktemp("tiny")
    for name, acts in (("tiny.xml", MUSCLES),
                       ("motor.xml", MUSCLES + '\n    <motor name="mot" joint="j0"/>'),
                       ("motors_only.xml", '<motor name="mot" joint="j0"/>')):
        (folder / name).write_text(TINY.replace("{actuators}", acts))
    base = _mjcf_override(str(folder / "tiny.xml"), "tiny", TINY_BOXES)
    base["body"]["mjcf"] = {
        "model": str(folder / "tiny.xml"), "name": "tiny", "load": {"body": "b"},
        "limbs": {"front": {"joints": ["j0"], "muscles": ["m0"], "touch": "ta"},
                  "back": {"joints": ["j1", "j2"], "muscles": ["m1", "m2"], "touch": "tb"}}}
    base["study"]["configurations"].append({"feedback": True, "tactile": True, "ann": "single"})
    return {"base": base, "folder": folder}


def _limbs(front: dict | None = None, back: dict | None = None) -> dict:
    limbs = {"front": {"joints": ["j0"], "muscles": ["m0"], "touch": "ta"},
             "back": {"joints": ["j1", "j2"], "muscles": ["m1", "m2"], "touch": "tb"}}
    limbs["front"].update(front or {})
    limbs["back"].update(back or {})
    return {"body": {"mjcf": {"limbs": limbs}}}


def test_tiny_two_limb_tactile_body(tiny):
    s = typed({}, tiny["base"])
    assert isinstance(s.body.mjcf.limbs["front"], MjcfLimb)
    kw = mjcf.compile_case(s.body.mjcf, s.case("light"))
    lay = kw["layout"]
    assert [limb.name for limb in lay.limbs] == ["front", "back"]
    assert lay.touch_cols == ("touch_front", "touch_back")
    assert [limb.touch for limb in lay.limbs] == ["ta", "tb"]
    assert lay.joint_names == ("j0", "j1", "j2") and lay.muscle_names == ("m0", "m1", "m2")
    assert (kw["qpos_start"], kw["touch_start"]) == (0, 0)


def test_model_path_forms(tiny):
    path = tiny["folder"] / "tiny.xml"
    assert mjcf.model_path(str(path)) == path
    assert mjcf.model_path(FINGER).name == "myofinger_v0.xml"
    with pytest.raises(ConfigError, match="body.mjcf.model.*not installed"):
        mjcf.model_path("no_such_package_g2p:models/x.xml")


# --- every bad input, one ConfigError naming its key --------------------------------------------


def test_missing_model_file():
    fails({"body": {"mjcf": {"model": "myo_sim:models/legacy/finger/nope.xml"}}},
          "'body.mjcf.model'", "nope.xml")
    fails({"body": {"mjcf": {"model": "/no/such/file.xml"}}}, "'body.mjcf.model'",
          "/no/such/file.xml")


def test_joint_not_in_the_model():
    fails({"body": {"mjcf": {"joints": ["IFadb", "IFnope"]}}}, "'body.mjcf.joints'", "IFnope",
          "IFmcp")


def test_joint_not_in_the_model_in_a_limb(tiny):
    fails(_limbs(back={"joints": ["j1", "jx"]}), "'body.mjcf.limbs.back.joints'", "jx",
          base=tiny["base"])


def test_joint_not_hinge_or_slide(tiny):
    fails(_limbs(back={"joints": ["j1", "ball"]}), "'body.mjcf.limbs.back.joints'", "ball",
          "hinge or slide", base=tiny["base"])


def test_joints_not_consecutive_in_qpos():
    fails({"body": {"mjcf": {"joints": ["IFmcp", "IFadb", "IFpip", "IFdip"]}}},
          "'body.mjcf.joints'", "consecutive")


def test_joints_not_consecutive_across_limbs(tiny):
    fails(_limbs(front={"joints": ["j0"]}, back={"joints": ["j2"]}), "'body.mjcf.limbs'",
          "consecutive", base=tiny["base"])


def test_muscle_not_in_the_model():
    fails({"body": {"mjcf": {"muscles": ["extn", "nope"]}}}, "'body.mjcf.muscles'", "nope",
          "dflx")


def test_model_without_muscles(tiny):
    model = str(tiny["folder"] / "motors_only.xml")
    fails({"body": {"mjcf": {"model": model, "limbs": None}}}, "'body.mjcf.model'",
          "no muscles", base=tiny["base"])


def test_listed_actuator_is_not_a_muscle(tiny):
    base = copy.deepcopy(tiny["base"])
    base["body"]["mjcf"]["model"] = str(tiny["folder"] / "motor.xml")
    fails(_limbs(back={"muscles": ["m1", "m2", "mot"]}), "'body.mjcf.limbs.back.muscles'",
          "'mot' is not a muscle", base=base)
    fails({"body": {"mjcf": {"limbs": None}}}, "'body.mjcf.muscles'", "'mot' is not a muscle",
          base=base)


def test_every_actuator_must_be_a_layout_muscle(tiny):
    fails(_limbs(back={"muscles": ["m1"]}), "'body.mjcf.limbs'", "'m2'", "every actuator",
          base=tiny["base"])
    fails({"body": {"mjcf": {"muscles": ["extn", "adabR"]}}}, "'body.mjcf.muscles'", "'adabL'")


def test_muscles_out_of_actuator_order(tiny):
    fails({"body": {"mjcf": {"muscles": list(reversed(FINGER_MUSCLES))}}},
          "'body.mjcf.muscles'", "actuator order")
    fails(_limbs(front={"muscles": ["m1"]}, back={"muscles": ["m0", "m2"]}),
          "'body.mjcf.limbs'", "actuator order", base=tiny["base"])


def test_muscle_in_two_limbs(tiny):
    fails(_limbs(front={"muscles": ["m0", "m1"]}), "'body.mjcf.limbs'",
          "muscle 'm1' is in limbs 'front' and 'back'", base=tiny["base"])


def test_joint_in_two_limbs(tiny):
    fails(_limbs(front={"joints": ["j0", "j1"]}), "'body.mjcf.limbs'",
          "joint 'j1' is in limbs 'front' and 'back'", base=tiny["base"])


def test_joints_and_muscles_must_match_the_limbs(tiny):
    fails({"body": {"mjcf": {"joints": ["j0", "j2", "j1"]}}}, "'body.mjcf.joints'",
          base=tiny["base"])
    fails({"body": {"mjcf": {"muscles": ["m0"]}}}, "'body.mjcf.muscles'", base=tiny["base"])
    validate({"body": {"mjcf": {"joints": ["j0", "j1", "j2"], "muscles": ["m0", "m1", "m2"]}}},
             tiny["base"])


def test_touch_sensor_not_in_the_model(tiny):
    fails(_limbs(back={"touch": "nope"}), "'body.mjcf.limbs.back.touch'", "nope",
          base=tiny["base"])


def test_touch_sensor_not_of_type_touch(tiny):
    fails(_limbs(back={"touch": "jp"}), "'body.mjcf.limbs.back.touch'", "not a touch sensor",
          base=tiny["base"])


def test_touch_on_some_limbs_only(tiny):
    fails(_limbs(back={"touch": None}), "'body.mjcf.limbs'", "every limb or none",
          base=tiny["base"])


def test_touch_sensors_not_consecutive(tiny):
    fails(_limbs(back={"touch": "td"}), "'body.mjcf.limbs'", "consecutive", base=tiny["base"])
    fails(_limbs(front={"touch": "tb"}, back={"touch": "ta"}), "'body.mjcf.limbs'",
          "consecutive", base=tiny["base"])


def test_tactile_configuration_needs_touch():
    fails({"study": {"configurations": [{"feedback": False, "tactile": True, "ann": "single"}]}},
          "'study.configurations.0'", "no touch sensors")


def test_load_body_not_in_the_model():
    fails({"body": {"mjcf": {"load": {"body": "palm"}}}}, "'body.mjcf.load.body'", "palm",
          "distal")


def test_load_kg_without_a_load():
    fails({"body": {"mjcf": {"load": None}}}, "'cases.light.load_kg'", "body.mjcf.load")


@pytest.mark.parametrize("change", [{"fixed": False}, {"floor": True}, {"load_density": 1000}])
def test_study_case_must_keep_the_models_base(change):
    fails({"cases": {"air": change}}, "'cases.air'", "fixed true, floor false")


def test_unused_cases_may_have_a_floor():
    cfg = merged({})
    assert cfg["cases"]["floor"]["floor"] and cfg["cases"]["weak"]["injury"]  # not run
    check.validate(cfg)


def test_load_kg_on_the_quadruped():
    with pytest.raises(ConfigError, match=r"'cases.light.load_kg'.*only an MJCF body"):
        check.validate(deep_merge(_default(), {"cases": {"light": {"load_kg": 1.0}}}))


def test_task_box_outside_the_joints_range():
    fails({"task": {"p2p": {"joints": {"IFpip": {"range": [-0.1, 0.5]}}}}},
          "'task.p2p.joints.IFpip.range'", "leaves the joint's range")
    fails({"task": {"cyclical": {"joints": {"IFadb": {"range": [-0.4, 0.5]}}}}},
          "'task.cyclical.joints.IFadb.range'")


def test_task_box_lower_below_upper():
    fails({"task": {"p2p": {"joints": {"IFpip": {"range": [0.5, 0.1]}}}}},
          "'task.p2p.joints.IFpip.range'", "below")


def test_task_joint_not_controlled():
    fails({"body": {"mjcf": {"joints": ["IFadb", "IFmcp", "IFpip"],
                             "muscles": list(FINGER_MUSCLES)}}},
          "'task.cyclical.joints.IFdip'", "not a controlled joint")


def test_controlled_joint_without_a_box():
    cfg = merged({})
    del cfg["task"]["p2p"]["joints"]["IFdip"]  # deep_merge cannot remove a key
    with pytest.raises(ConfigError, match=r"'task.p2p.joints'.*'IFdip'"):
        check.validate(cfg)
    fails({"task": {"cyclical": {"joints": None}}}, "'task.cyclical.joints'",
          "task.cyclical.joints and task.p2p.joints")


def test_task_joints_on_the_quadruped():
    cfg = deep_merge(_default(), {"task": {"cyclical": {"joints": {"rb_thigh": {
        "range": [-0.8, -0.3]}}}}})
    with pytest.raises(ConfigError, match=r"'task.cyclical.joints'.*thigh_range"):
        check.validate(cfg)


def test_injury_on_an_mjcf_body():
    fails({"cases": {"air": {"injury": {"leg": "rb", "muscle": 0, "fraction": 0.5}}}},
          "'cases.air.injury'", "not supported for an MJCF body")


def test_schema_rejects_unknown_keys():
    fails({"body": {"mjcf": {"colour": "red"}}}, "'body.mjcf'", "colour")
    fails({"body": {"mjcf": {"load": {"body": "distal", "mass": 1}}}}, "'body.mjcf.load'")
    fails({"cases": {"light": {"load_kg": 0}}}, "'cases.light.load_kg'")
    fails({"task": {"p2p": {"joints": {"IFadb": {"range": [-0.1, 0.1], "phase_rad": 1}}}}},
          "'task.p2p.joints.IFadb'")


def test_validation_does_not_make_every_job_depend_on_mjcf():
    # the workflow's validation (g2p.body.check) imports g2p.body.mjcf; no job imports it, so a
    # table job's code stays free of g2p.body.mjcf and MuJoCo
    from g2p.pipeline import codehash

    h = codehash.script_hash(ROOT / "workflow" / "scripts" / "concat_tables.py",
                             ROOT / "src" / "g2p")
    assert "g2p.body.mjcf" not in dict(h.modules) and "mujoco" not in dict(h.packages)


def test_per_limb_nets_on_unequal_limbs_fail_naming_the_configuration(tiny):
    confs = [*tiny["base"]["study"]["configurations"],
             {"feedback": True, "tactile": True, "ann": "multi"}]
    fails({"study": {"configurations": confs}}, f"'study.configurations.{len(confs) - 1}'",
          "as many joints", "allowed: ann single", base=tiny["base"])


def test_a_joint_without_range_fails_naming_its_key(tiny):
    unlimited = (TINY.replace('name="j1" type="hinge" axis="0 1 0" range="-1 1"',
                              'name="j1" type="hinge" axis="0 1 0" limited="false"')
                 .replace("{actuators}", MUSCLES.replace('joint="j1"',
                                                         'joint="j1" lengthrange="-1 1"')))
    path = tiny["folder"] / "unlimited.xml"
    path.write_text(unlimited)
    base = copy.deepcopy(tiny["base"])
    base["body"]["mjcf"]["model"] = str(path)
    fails({}, "'body.mjcf.limbs.back.joints'", "'j1' has no range", base=base)


def test_a_scaling_case_the_body_cannot_have_names_learn_scaling_case():
    fails({"learn": {"scaling_case": "floor"}}, "'learn.scaling_case'", "'floor'")


def test_g2p_body_prints_an_mjcf_case_with_its_load(capsys):
    from g2p.cli import body_main

    root = Path(__file__).resolve().parents[1]
    configs = [str(root / "config" / "config.yaml"), str(root / "config" / "myofinger.yaml")]
    assert body_main(["--case", "heavy", "--config", *configs]) == 0
    assert 'name="g2p_load"' in capsys.readouterr().out
    assert body_main(["--assets", "unused", "--config", *configs]) == 2
    assert "its own file" in capsys.readouterr().err


def test_a_muscle_spanning_two_limbs_fails_naming_it():
    """The arm split into a shoulder and an elbow limb: the long heads span both joints."""
    limbs = {"shoulder": {"joints": ["r_shoulder_elev"], "muscles": ["TRIlong", "TRIlat",
                                                                    "TRImed"]},
             "elbow": {"joints": ["r_elbow_flex"], "muscles": ["BIClong", "BICshort", "BRA"]}}
    elbow = {"body": {"mjcf": {"model": "myo_sim:models/legacy/elbow/myoelbow_2dof6muscles.xml",
                               "name": "arm", "joints": None, "limbs": limbs,
                               "load": {"body": "r_ulna_radius_hand"}}},
             "task": {t: {"joints": {"r_shoulder_elev": {"range": [-0.5, 0.0]},
                                     "r_elbow_flex": {"range": [0.5, 1.5]}}}
                      for t in ("cyclical", "p2p")}}
    msg = fails(elbow, "'body.mjcf.limbs'", "spans joint")
    assert "TRI" in msg or "BIC" in msg


def test_every_job_that_loads_a_body_hashes_both_builders():
    """A body is loaded by plain imports of both builders (``g2p.body.cases``), so the code
    hash sees what runs: an edit to either builder reruns every job that loads a body (the
    physics), and none that only reads tables."""
    from g2p.pipeline import codehash

    def modules(script: str) -> dict[str, str]:
        h = codehash.script_hash(ROOT / "workflow" / "scripts" / script, ROOT / "src" / "g2p")
        return dict(h.modules)

    for script in ("babble.py", "learn.py", "backward.py", "audit_case.py"):
        got = modules(script)
        assert {"g2p.body.mjcf", "g2p.body.quadruped", "g2p.body.cases"} <= set(got), script
    for script in ("concat_tables.py", "anova.py", "summary.py"):
        assert not {"g2p.body.mjcf", "g2p.body.quadruped"} & set(modules(script)), script


def test_the_model_digest_follows_the_compiled_model(tiny):
    s = typed({}, tiny["base"])
    d = mjcf.model_digest(s.body.mjcf)
    assert d == mjcf.model_digest(s.body.mjcf) and len(d) == 16
    other = tiny["folder"] / "heavier.xml"
    other.write_text(TINY.replace('mass="0.1"', 'mass="0.2"', 1).replace("{actuators}",
                                                                          MUSCLES))
    base = copy.deepcopy(tiny["base"])
    base["body"]["mjcf"]["model"] = str(other)
    assert mjcf.model_digest(typed({}, base).body.mjcf) != d
