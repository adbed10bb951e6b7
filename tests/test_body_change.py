"""A case may change the body (``cases.<c>.body``): each change sets exactly the numbers it
names in the compiled model, a misspelled key is one config error naming it, an MJCF body
refuses it, and the injury is one such change with the MJCF text it always had."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from g2p import config, settings
from g2p.body.quadruped import build, case_mjcf
from g2p.config import ConfigError

# What MuJoCo computes from the joint-space inertia at qpos0 (an armature adds to it): its
# diagonal, the invweights and acc0.
INERTIA_IMPLIES = {"dof_M0", "body_invweight0", "dof_invweight0", "tendon_invweight0",
                   "actuator_acc0"}
# What a mass implies besides the segment's own mass: its inertia, the subtree masses, the
# light's offset from the whole body's centre of mass, and the above.
MASS_IMPLIES = {"body_mass", "body_inertia", "body_subtreemass", "light_poscom0",
                *INERTIA_IMPLIES}


def _arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array of a compiled model, by name."""
    out = {}
    for name in dir(model):
        if name.startswith("_"):
            continue
        value = getattr(model, name)
        if isinstance(value, np.ndarray):
            out[name] = value
    return out


def _changed(base: mujoco.MjModel, other: mujoco.MjModel) -> set[str]:
    a, b = _arrays(base), _arrays(other)
    assert a.keys() == b.keys()
    return {k for k in a if a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])}


def _case(s: settings.Settings, name: str, body: dict) -> settings.Case:
    """The config's case ``name`` with ``body`` as its change, parsed as a config entry is
    (the same name: the model's name text stays the base case's)."""
    raw = {"fixed": s.case(name).fixed, "floor": s.case(name).floor,
           "load_density": s.case(name).load_density, "body": body}
    return settings.from_config({"cases": {name: raw}}).case(name)


@pytest.fixture(scope="module")
def s(config_path) -> settings.Settings:
    return settings.load(config_path)


def _compiled(s: settings.Settings, case: settings.Case) -> mujoco.MjModel:
    return build(s.body, case).model


def test_leg_tendon_stiffness_of_the_whole_body(s):
    base = _compiled(s, s.case("air"))
    stiff = _compiled(s, _case(s, "air", {"leg": {"tendon_stiffness": 7000.0}}))
    assert _changed(base, stiff) == {"tendon_stiffness"}
    assert np.all(stiff.tendon_stiffness == 7000.0)
    assert not np.all(base.tendon_stiffness == 7000.0)


def test_one_legs_joint_damping_and_spring(s):
    base = _compiled(s, s.case("floor"))
    case = _case(s, "floor", {"legs": {"rb": {"thigh_damping": 2.0, "shin_stiffness": 3.0}}})
    other = _compiled(s, case)
    assert _changed(base, other) == {"dof_damping", "jnt_stiffness"}
    thigh, shin = other.joint("rb_thigh"), other.joint("rb_shin")
    diff = np.flatnonzero(other.dof_damping != base.dof_damping)
    assert diff.tolist() == [int(thigh.dofadr[0])] and other.dof_damping[diff[0]] == 2.0
    diff = np.flatnonzero(other.jnt_stiffness != base.jnt_stiffness)
    assert diff.tolist() == [shin.id] and other.jnt_stiffness[shin.id] == 3.0
    assert other.body_pos[other.body("torso").id][2] == base.body_pos[base.body("torso").id][2]


@pytest.mark.parametrize(("change", "array", "value", "implies"), [
    ({"armature": 0.05}, "dof_armature", 0.05, INERTIA_IMPLIES),
    # MuJoCo takes a tendon spring's rest length at the joints' spring pose (qpos_spring)
    ({"thigh_springref": -0.3}, "qpos_spring", -0.3, {"tendon_lengthspring"}),
    ({"tendon_stiffness": 80.0}, "tendon_stiffness", 80.0, set()),
])
def test_one_legs_armature_springref_and_tendons(s, change, array, value, implies):
    base = _compiled(s, s.case("air"))
    other = _compiled(s, _case(s, "air", {"legs": {"lb": change}}))
    assert _changed(base, other) == {array, *implies}
    m = other
    rows = {"dof_armature": [int(m.joint(f"lb_{p}").dofadr[0]) for p in ("thigh", "shin")],
            "qpos_spring": [int(m.joint("lb_thigh").qposadr[0])],
            "tendon_stiffness": [m.tendon(f"lb_tendon{k}").id for k in range(3)]}[array]
    diff = np.flatnonzero(getattr(other, array) != getattr(base, array))
    assert diff.tolist() == rows and np.all(getattr(other, array)[rows] == value)


def test_one_muscles_force_and_tendon(s):
    base = _compiled(s, s.case("air"))
    case = _case(s, "air", {"muscles": {"rb_1": {"force_scale": 0.5, "tendon_stiffness": 9.0}}})
    other = _compiled(s, case)
    assert _changed(base, other) == {"actuator_gainprm", "actuator_biasprm",
                                     "tendon_stiffness"}
    act, ten = other.actuator("rb_muscle1").id, other.tendon("rb_tendon1").id
    rows = np.flatnonzero((other.actuator_gainprm != base.actuator_gainprm).any(axis=1))
    assert rows.tolist() == [act]
    # MuJoCo's muscle keeps its peak force F0 in gainprm[2] and biasprm[2]
    for prm in ("actuator_gainprm", "actuator_biasprm"):
        assert getattr(other, prm)[act, 2] == 0.5 * getattr(base, prm)[act, 2]
    assert np.flatnonzero(other.tendon_stiffness != base.tendon_stiffness).tolist() == [ten]
    assert other.tendon_stiffness[ten] == 9.0
    # a healthy body's length ranges: the sweep reads the geometry only
    assert np.array_equal(other.actuator_lengthrange, base.actuator_lengthrange)


def test_one_segments_density_changes_its_mass_only(s):
    base = _compiled(s, s.case("floor"))
    density = 2 * s.body.density
    other = _compiled(s, _case(s, "floor", {"legs": {"lf": {"shin_density": density}}}))
    assert _changed(base, other) <= MASS_IMPLIES and "body_mass" in _changed(base, other)
    shin = other.body("lf_shin").id
    assert np.flatnonzero(other.body_mass != base.body_mass).tolist() == [shin]
    assert other.body_mass[shin] == pytest.approx(2 * base.body_mass[shin], rel=1e-12)
    assert np.array_equal(other.actuator_lengthrange, base.actuator_lengthrange)


def test_a_change_of_shape_sweeps_its_own_length_ranges(s):
    base = _compiled(s, s.case("air"))
    knee = (s.body.leg.knee[0], s.body.leg.knee[1] * 1.2)
    other = _compiled(s, _case(s, "air", {"leg": {"knee": list(knee)}}))
    assert not np.array_equal(other.actuator_lengthrange, base.actuator_lengthrange)


def test_the_injury_is_a_muscle_change_with_its_old_text(s):
    """A weakened or cut muscle written as a ``body.muscles`` change compiles to the injured
    case's MJCF text, which is the committed asset's (tests/test_assets.py)."""
    for name, change in (("weak", {"force_scale": 0.3}),
                         ("cut", {"force_scale": 0.0, "tendon_stiffness": 0.0})):
        injured = s.case(name)
        assert injured.injury is not None and injured.body is None
        same = _case(s, name, {"muscles": {"rb_1": change}})
        assert case_mjcf(s.body, same) == case_mjcf(s.body, injured)


def test_changed_cases_hash_and_cache(s):
    a = _case(s, "air", {"leg": {"tendon_stiffness": 7000.0}, "legs": {"rb": {"armature": 0.1}}})
    b = _case(s, "air", {"leg": {"tendon_stiffness": 7000.0}, "legs": {"rb": {"armature": 0.1}}})
    assert a == b and hash(a) == hash(b)
    assert build(s.body, a) is build(s.body, b)
    assert a != s.case("air")


# --- validation ---------------------------------------------------------------------------------


def _with_case(cfg: dict, spec: dict) -> dict:
    cfg = copy.deepcopy(cfg)
    cfg["cases"]["stiff"] = {"fixed": True, "floor": False, "load_density": None, **spec}
    return cfg


@pytest.mark.parametrize(("body", "key"), [
    ({"leg": {"tendon_stifness": 7000}}, "cases.stiff.body.leg.tendon_stifness"),
    ({"legs": {"rb": {"thigh_dampin": 2.0}}}, "cases.stiff.body.legs.rb.thigh_dampin"),
    ({"legs": {"rx": {"thigh_damping": 2.0}}}, "cases.stiff.body.legs.rx"),
    ({"muscles": {"rb_3": {"force_scale": 0.5}}}, "cases.stiff.body.muscles.rb_3"),
    ({"muscles": {"rb_1": {"force": 10}}}, "cases.stiff.body.muscles.rb_1.force"),
    ({"timestep": 0.01}, "cases.stiff.body.timestep"),
])
def test_a_misspelled_key_is_one_error_naming_it(cfg, body, key):
    with pytest.raises(ConfigError) as err:
        settings.validate(_with_case(cfg, {"body": body}))
    line = config.error_line(err.value)
    assert f"key '{key}': unknown key" in line and "\n" not in line
    assert line.count("unknown key") == 1


def test_a_bad_value_names_its_key(cfg):
    with pytest.raises(ConfigError, match="'cases.stiff.body.muscles.rb_1.force_scale'"):
        settings.validate(_with_case(cfg, {"body": {"muscles": {"rb_1": {
            "force_scale": -1.0}}}}))


def test_an_injured_muscle_is_not_changed_twice(cfg):
    spec = {"injury": {"leg": "rb", "muscle": 1, "fraction": 0.3},
            "body": {"muscles": {"rb_1": {"force_scale": 0.5}}}}
    with pytest.raises(ConfigError, match="'cases.stiff.body.muscles.rb_1'.*injury"):
        settings.validate(_with_case(cfg, spec))


def test_a_task_box_outside_a_cases_joint_range(cfg):
    spec = {"body": {"leg": {"thigh_range": [-0.5, 0.5]}}}
    with pytest.raises(ConfigError, match="cases.stiff.body.leg.thigh_range"):
        settings.validate(_with_case(cfg, spec))


def test_an_mjcf_body_refuses_a_body_change():
    from test_mjcf import fails

    fails({"cases": {"air": {"body": {"legs": {"rb": {"thigh_damping": 2.0}}}}}},
          "'cases.air.body.legs.rb.thigh_damping'", "not supported for an MJCF body")


def test_the_audit_reads_the_cases_own_torso(cfg, monkeypatch, tmp_path):
    """A case that changes the torso's size is audited with its own torso height."""
    from g2p.analysis import audit
    from g2p.pipeline.jobs import audit_case_job

    half = list(cfg["body"]["torso"]["half_size"])
    half[2] *= 2
    raw = _with_case(cfg, {"body": {"torso": {"half_size": half}}})
    seen = []

    def stop(*args, **kwargs):
        seen.append(args[4])
        raise RuntimeError("stop")

    monkeypatch.setattr(audit, "audit_case", stop)
    with pytest.raises(RuntimeError, match="stop"):
        audit_case_job(raw, "stiff", tmp_path / "row.parquet", tmp_path / "postures.parquet")
    assert seen == [half[2]]


def test_the_schema_names_the_layouts_legs(cfg):
    from g2p.config import load_schema
    from g2p.names import LEGS

    case = load_schema()["properties"]["cases"]["patternProperties"]["^[A-Za-z0-9_]+$"]
    assert tuple(case["properties"]["body"]["properties"]["legs"]["properties"]) == LEGS
