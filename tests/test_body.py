"""The compiled body per case: structure, parameters from the config, masses, muscles."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from g2p import settings as settings_mod
from g2p.body.cases import load_case
from g2p.body.model import Body
from g2p.body.quadruped import build
from g2p.learning.babble import babble_activations, n_steps
from g2p.names import LEGS, MUSCLES_PER_LEG, QUADRUPED

# the quadruped's layout, as the tests name it
JOINT_NAMES = QUADRUPED.joint_names
N_JOINTS = QUADRUPED.n_joints
N_MUSCLES = QUADRUPED.n_muscles

VISUAL = ("neck", "head", "tail")


def _geom_volume(m: mujoco.MjModel, g: int) -> float:
    s = m.geom_size[g]
    t = m.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return 8 * s[0] * s[1] * s[2]
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return math.pi * s[0] ** 2 * 2 * s[1] + 4 / 3 * math.pi * s[0] ** 3
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return math.pi * s[0] ** 2 * 2 * s[1]
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return 4 / 3 * math.pi * s[0] * s[1] * s[2]
    raise AssertionError(f"unexpected geom type {t}")


def _geoms(m: mujoco.MjModel, body_name: str) -> list[int]:
    bid = m.body(body_name).id
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == bid]


def test_structure(case_body, cfg):
    case, b = case_body
    m = b.model
    assert isinstance(b, Body) and b.case == case
    assert m.nu == N_MUSCLES == 12
    assert m.ntendon == 12
    assert m.nsensor == 4
    assert b.dt == m.opt.timestep == cfg["body"]["timestep"]
    assert m.opt.gravity[2] == pytest.approx(-cfg["body"]["gravity"])
    # all actuators are muscles on tendons, in leg order, 3 per leg
    assert (m.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE).all()
    assert (m.actuator_gaintype == mujoco.mjtGain.mjGAIN_MUSCLE).all()
    assert (m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON).all()
    names = [m.actuator(i).name for i in range(m.nu)]
    assert names == [f"{leg}_muscle{k}" for leg in LEGS for k in range(MUSCLES_PER_LEG)]
    tendon_names = [m.tendon(int(m.actuator_trnid[i, 0])).name for i in range(m.nu)]
    assert tendon_names == [f"{leg}_tendon{k}" for leg in LEGS for k in range(3)]
    # touch sensors at each foot, layout leg order
    assert (m.sensor_type == mujoco.mjtSensor.mjSENS_TOUCH).all()
    sites = [m.site(int(m.sensor_objid[i])).name for i in range(m.nsensor)]
    assert sites == [f"{leg}_foot" for leg in LEGS]
    for i, leg in enumerate(LEGS):
        assert m.site_bodyid[m.sensor_objid[i]] == m.body(f"{leg}_shin").id


def test_muscle_parameters_from_config(case_body, cfg):
    _, b = case_body
    m = b.model
    mus = cfg["body"]["muscle"]
    np.testing.assert_allclose(m.actuator_gear[:, 0], mus["gear"])
    np.testing.assert_allclose(m.actuator_gainprm[:, 2], mus["force"])  # peak force
    np.testing.assert_allclose(m.actuator_gainprm[:, :2], np.tile(mus["operating_range"], (12, 1)))
    np.testing.assert_allclose(m.actuator_dynprm[:, :2], np.tile(mus["timeconst"], (12, 1)))
    assert (m.actuator_ctrllimited == 1).all()
    np.testing.assert_allclose(m.actuator_ctrlrange, np.tile([0.0, 1.0], (12, 1)))


def test_leg_joints_in_layout_order(case_body, cfg):
    _, b = case_body
    m = b.model
    leg = cfg["body"]["leg"]
    qs = b.qpos_start
    leg_joints = list(range(m.njnt - N_JOINTS, m.njnt))
    assert [m.joint(j).name for j in leg_joints] == list(JOINT_NAMES)
    assert (m.jnt_type[leg_joints] == mujoco.mjtJoint.mjJNT_HINGE).all()
    assert list(m.jnt_qposadr[leg_joints]) == list(range(qs, qs + N_JOINTS))
    assert list(m.jnt_dofadr[leg_joints]) == list(range(b.qvel_start, b.qvel_start + N_JOINTS))
    for j in leg_joints:
        np.testing.assert_allclose(m.jnt_axis[j], [0, 1, 0])  # pitch about the lateral axis
        kind = "thigh" if m.joint(j).name.endswith("thigh") else "shin"
        np.testing.assert_allclose(m.jnt_range[j], leg[f"{kind}_range"])
        assert m.jnt_limited[j]
        assert m.dof_damping[m.jnt_dofadr[j]] == pytest.approx(leg[f"{kind}_damping"])
        assert m.jnt_stiffness[j] == pytest.approx(leg[f"{kind}_stiffness"])
        assert m.qpos_spring[m.jnt_qposadr[j]] == pytest.approx(leg[f"{kind}_springref"])


def test_air_root_is_fixed(bodies, cfg):
    b = bodies["air"]
    assert b.model.nq == 8 and b.model.nv == 8 and b.model.njnt == 8
    assert b.qpos_start == 0 and b.qvel_start == 0
    assert b.start_height == pytest.approx(cfg["body"]["torso"]["height"])
    assert b.model.ngeom == sum(1 for g in range(b.model.ngeom)
                                if b.model.geom(g).name != "floor")  # no floor


@pytest.mark.parametrize("case", ["floor", "light", "heavy"])
def test_floor_root_dofs(bodies, case):
    b = bodies[case]
    m = b.model
    assert m.nq == 12 and m.nv == 12
    assert b.qpos_start == 4 and b.qvel_start == 4
    T = mujoco.mjtJoint
    expected = [("rootx", T.mjJNT_SLIDE, [1, 0, 0]), ("rootz", T.mjJNT_SLIDE, [0, 0, 1]),
                ("root_pitch", T.mjJNT_HINGE, [0, 1, 0]), ("root_roll", T.mjJNT_HINGE, [1, 0, 0])]
    for j, (name, typ, axis) in enumerate(expected):
        assert m.joint(j).name == name
        assert m.jnt_type[j] == typ
        np.testing.assert_allclose(m.jnt_axis[j], axis)
        assert m.jnt_bodyid[j] == m.body("torso").id
        assert not m.jnt_limited[j]
    assert m.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE


@pytest.mark.parametrize("case", ["floor", "light", "heavy"])
def test_floor_start_just_above_ground(bodies, cfg, case):
    """The feet start start_clearance above the floor: nothing touches at t = 0."""
    b = bodies[case]
    m = b.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    feet = [d.site_xpos[m.site(f"{leg}_foot").id][2] for leg in LEGS]
    lowest = min(feet) - cfg["body"]["leg"]["limb_radius"]
    assert lowest == pytest.approx(cfg["body"]["torso"]["start_clearance"], abs=1e-5)
    assert b.start_height < cfg["body"]["torso"]["height"]


def test_torso_mass_from_density(case_body, cfg):
    _, b = case_body
    m = b.model
    dens = cfg["body"]["density"]
    hx, hy, hz = cfg["body"]["torso"]["half_size"]
    torso_box = dens * 8 * hx * hy * hz
    visual = sum(cfg["body"]["visual_density"] * _geom_volume(m, m.geom(n).id) for n in VISUAL)
    load = 0.0
    if cfg["cases"][b.case]["load_density"]:
        lx, ly, lz = cfg["body"]["load"]["half_size"]
        load = cfg["cases"][b.case]["load_density"] * 8 * lx * ly * lz
    assert m.body_mass[m.body("torso").id] == pytest.approx(torso_box + visual + load, rel=1e-9)


def test_total_mass_is_density_times_volume(case_body, cfg):
    """Every geom: density 1000, except head/neck/tail (10) and the load (its own density)."""
    case, b = case_body
    m = b.model
    expected = 0.0
    for g in range(m.ngeom):
        name = m.geom(g).name
        if name == "floor":
            continue
        if name in VISUAL:
            dens = cfg["body"]["visual_density"]
        elif name == "load":
            dens = cfg["cases"][case]["load_density"]
        else:
            dens = cfg["body"]["density"]
        expected += dens * _geom_volume(m, g)
    assert b.mass_kg == pytest.approx(expected, rel=1e-9)
    assert b.mass_kg == pytest.approx(float(m.body_subtreemass[m.body("torso").id]))
    legs = [m.body_mass[m.body(f"{leg}_{p}").id] for leg in LEGS for p in ("thigh", "shin")]
    np.testing.assert_allclose(legs[0::2], legs[0])  # identical legs
    np.testing.assert_allclose(legs[1::2], legs[1])


def test_load_masses(bodies, cfg):
    base = bodies["air"].mass_kg
    assert bodies["floor"].mass_kg == pytest.approx(base, abs=1e-9)
    light = bodies["light"].mass_kg - bodies["floor"].mass_kg
    heavy = bodies["heavy"].mass_kg - bodies["floor"].mass_kg
    lx, ly, lz = cfg["body"]["load"]["half_size"]
    assert light == pytest.approx(1000 * 8 * lx * ly * lz, rel=1e-9)
    assert light > 0
    assert abs(heavy - 2 * light) < 1e-6


def test_muscle_lengthranges(case_body):
    """Set from the tendon-length sweep: nonzero, lo < hi, and they bracket the real lengths."""
    _, b = case_body
    m = b.model
    lr = m.actuator_lengthrange
    assert (lr[:, 0] > 0).all()
    assert (lr[:, 1] > lr[:, 0]).all()
    span = lr[:, 1] - lr[:, 0]
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    qs = b.qpos_start
    lo, hi = m.jnt_range[-N_JOINTS:, 0], m.jnt_range[-N_JOINTS:, 1]
    for _ in range(50):
        d.qpos[qs:qs + N_JOINTS] = rng.uniform(lo, hi)
        mujoco.mj_forward(m, d)
        L = d.actuator_length
        # the sweep is on a grid, so allow a small fraction of the span
        assert (L >= lr[:, 0] - 0.03 * span).all() and (L <= lr[:, 1] + 0.03 * span).all()
    # the extremes of the grid are reached at the range corners of each leg
    for q in (lo, hi):
        d.qpos[qs:qs + N_JOINTS] = q
        mujoco.mj_forward(m, d)
        # MJCF numbers are written with 6 significant digits
        assert (d.actuator_length >= lr[:, 0] - 1e-5).all()
        assert (d.actuator_length <= lr[:, 1] + 1e-5).all()


def test_lengthrange_scales_with_gear(fresh_cfg, bodies):
    fresh_cfg["body"]["muscle"]["gear"] = 2.0
    fresh_cfg["body"]["muscle"]["force"] = 60.0
    s = settings_mod.from_config(fresh_cfg)
    b2 = build(s.body, s.case("air"))
    np.testing.assert_allclose(b2.model.actuator_gear[:, 0], 2.0)
    np.testing.assert_allclose(b2.model.actuator_gainprm[:, 2], 60.0)
    gear0 = bodies["air"].model.actuator_gear[0, 0]
    np.testing.assert_allclose(b2.model.actuator_lengthrange,
                               2.0 / gear0 * bodies["air"].model.actuator_lengthrange, rtol=1e-5)


def test_simulates_without_warnings(case_body):
    _, b = case_body
    m = b.model
    d = mujoco.MjData(m)
    dt = b.dt
    act = babble_activations(n_steps(2.0, dt), N_MUSCLES, dt, 2.0, np.random.default_rng(1))
    for row in act:
        d.ctrl[:] = row
        mujoco.mj_step(m, d)
    assert [int(w.number) for w in d.warning] == [0] * len(d.warning)
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert d.time == pytest.approx(len(act) * dt)


def test_load_case_is_cached(settings, bodies):
    assert load_case(settings, "floor") is bodies["floor"]


def test_unknown_case_raises(settings):
    with pytest.raises(ValueError) as err:
        load_case(settings, "moon")
    msg = str(err.value)
    assert "moon" in msg
    for c in settings.cases:
        assert c in msg


def test_state_accessors_read_the_named_joints(bodies):
    # the accessors' slices, against MuJoCo's own name lookup of every joint
    for b in bodies.values():
        m = b.model
        d = mujoco.MjData(m)
        d.qpos[:] = np.arange(m.nq) * 0.01 + 0.1
        d.qvel[:] = -np.arange(m.nv) * 0.02
        state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_PHYSICS))
        mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_PHYSICS)
        row = np.concatenate([[0.0], state])  # time first, as in the trial records
        by_name = [d.joint(n).qpos[0] for n in JOINT_NAMES]
        np.testing.assert_array_equal(b.leg_angles(row), by_name)
        np.testing.assert_array_equal(d.qpos[b.qpos_legs], by_name)
        np.testing.assert_array_equal(b.leg_velocities(row), [d.joint(n).qvel[0]
                                                             for n in JOINT_NAMES])
        z = b.torso_height(row[None])
        expect = b.start_height + d.joint("rootz").qpos[0] if b.on_floor else 0.0
        assert z.shape == (1,) and z[0] == pytest.approx(expect)
        sensors = [m.sensor(f"{leg}_touch").adr[0] for leg in LEGS]
        assert list(range(m.nsensor))[b.touch] == sensors


def test_new_case_is_a_config_entry(fresh_cfg, bodies):
    # a case the code has never heard of: the floor at half gravity's load density, say
    fresh_cfg["cases"]["moon"] = {"fixed": False, "floor": True, "load_density": 500}
    fresh_cfg["curricula"]["moonwalk"] = ["air", "moon"]
    from g2p.config import validate

    s = settings_mod.from_config(validate(fresh_cfg))
    b = load_case(s, "moon")
    assert b.case == "moon" and b.on_floor
    assert bodies["floor"].mass_kg < b.mass_kg < bodies["light"].mass_kg


def test_case_names_in_model(bodies):
    for c, b in bodies.items():
        assert c in b.model.names.decode(errors="ignore")
        assert len([i for i in range(b.model.ngeom) if b.model.geom(i).name == "load"]) == (
            1 if c in ("light", "heavy") else 0)
