"""The authors' robot through our config (config/authors.yaml) against their own files.

For each of their four case files (marjanin/quadruped, branch develop, assets/V11_4cases, MIT),
the model MuJoCo compiles from their XML and the one we compile from config/config.yaml +
config/authors.yaml must agree, names aside, on every field the dynamics reads, to 1e-6
relative or 1e-9 absolute; and the same 2 s babbling fed to both must give the same joint
angles to 1e-6 rad.

Elements are paired by a name mapping (their ``SITE_RB_3`` is our ``rb_site3``), never by
index: the two files need not list elements in the same order (their load box comes right
after the torso's box, ours after the tail), and each pairing is checked to be one-to-one.

Their files are read from ``shared/reference/v11_4cases`` beside the repository (or from
``G2P_AUTHORS_MODELS``). Where that folder is absent the tests skip, saying why; in CI (``CI``
set) its absence is a failure. MuJoCo 4.0.1 compiles their files unchanged (it still accepts
the ``nstack`` size attribute, and its length-range computation converges on this design), so
no patch of their XML is made.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from g2p import settings as settings_mod
from g2p.body.quadruped import build
from g2p.config import load, validate
from g2p.learning.babble import babble_activations, n_steps

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(os.environ.get("G2P_AUTHORS_MODELS")
                 or Path(__file__).parents[2] / "shared" / "reference" / "v11_4cases")
CASE_FILES = {"air": "tendon_quadruped_ws_inair.xml",
              "floor": "tendon_quadruped_ws_onfloor.xml",
              "light": "tendon_quadruped_ws_onfloorloaded1000.xml",
              "heavy": "tendon_quadruped_ws_onfloorloaded2000.xml"}
RTOL, ATOL = 1e-6, 1e-9
Q_TOL = 1e-6  # rad, joint angles after the babbling

OBJ = mujoco.mjtObj
KINDS = {  # model field prefix -> (MuJoCo object type, element count attribute)
    "body": (OBJ.mjOBJ_BODY, "nbody"),
    "jnt": (OBJ.mjOBJ_JOINT, "njnt"),
    "geom": (OBJ.mjOBJ_GEOM, "ngeom"),
    "site": (OBJ.mjOBJ_SITE, "nsite"),
    "tendon": (OBJ.mjOBJ_TENDON, "ntendon"),
    "actuator": (OBJ.mjOBJ_ACTUATOR, "nu"),
    "sensor": (OBJ.mjOBJ_SENSOR, "nsensor"),
}
#: Fields the dynamics never reads (names, looks, user data) or that only say where an
#: element's rows sit in an array (their order may differ; the relations they encode are
#: compared through the mapped ids: ``*_bodyid``, ``*_parentid``, the tendons' wrap lists).
SKIP = re.compile(r"_(rgba|group|matid|user|castshadow|dataid)$|adr$|^tendon_width$"
                  r"|^body_(bvhnum|treeid)$|^(dof|tendon)_tree(id|num)$"
                  r"|^body_(iquat|inertia)$")  # compared as one inertia tensor instead
#: Fields holding ids of other elements: compared after mapping (field -> kind of the id).
ID_FIELDS = {"body_parentid": "body", "body_rootid": "body", "body_weldid": "body",
             "jnt_bodyid": "body", "geom_bodyid": "body", "site_bodyid": "body",
             "sensor_objid": "site", "jnt_actuatorid": "actuator",
             "tendon_actuatorid": "actuator"}
QUATS = {"body_quat", "geom_quat", "site_quat"}
SIZES = ("nq", "nv", "nu", "na", "nbody", "njnt", "ngeom", "nsite", "ntendon", "nwrap",
         "nsensor", "nsensordata", "npair", "nexclude", "neq", "ntree")


def _reference_dir() -> Path:
    if not REFERENCE.is_dir():
        why = (f"the authors' case files are not at {REFERENCE} (shared/reference/v11_4cases "
               "beside the repository, or G2P_AUTHORS_MODELS)")
        if os.environ.get("CI"):
            pytest.fail(f"CI must compare the authors' model: {why}")
        pytest.skip(why)
    return REFERENCE


def _our_name(kind: str, name: str) -> str:
    """Our name of the element their files call ``name``."""
    rules = {
        "body": [(r"(rb|rf|lb|lf)(thigh|shin)", r"\1_\2")],
        "jnt": [(r"(rb|rf|lb|lf)(thigh|shin)", r"\1_\2"), (r"rooty_rot", "root_pitch"),
                (r"rootx_rot", "root_roll")],
        "geom": [(r"(rb|rf|lb|lf)(thigh|shin)", r"\1_\2"),
                 (r"(RB|RF|LB|LF)_(HIP|KNEE)", lambda mt: mt.group(0).lower())],
        "site": [(r"SITE_(RB|RF|LB|LF)_(\d)", lambda mt: f"{mt[1].lower()}_site{mt[2]}"),
                 (r"SIDESITE_(RB|RF|LB|LF)_(\d)", lambda mt: f"{mt[1].lower()}_side{mt[2]}"),
                 (r"(rb|rf|lb|lf)_sensor_site", r"\1_foot")],
        "tendon": [(r"T_(RB|RF|LB|LF)_M(\d)", lambda mt: f"{mt[1].lower()}_tendon{mt[2]}")],
        "actuator": [(r"T_(RB|RF|LB|LF)_M(\d)", lambda mt: f"{mt[1].lower()}_muscle{mt[2]}")],
        "sensor": [(r"(rb|rf|lb|lf)_sensor", r"\1_touch")],
    }[kind]
    for pattern, repl in rules:
        if re.fullmatch(pattern, name):
            return re.sub(pattern, repl, name)
    return name  # world, torso, floor, neck, head, tail, load, rootx, rootz


def _pairing(ours: mujoco.MjModel, theirs: mujoco.MjModel) -> dict[str, np.ndarray]:
    """For each kind, ``perm[i]`` = our index of their element ``i`` (one-to-one, checked)."""
    perms = {}
    for kind, (obj, count) in KINDS.items():
        n = getattr(theirs, count)
        assert getattr(ours, count) == n, f"{count}: ours {getattr(ours, count)}, theirs {n}"
        perm = np.empty(n, dtype=int)
        for i in range(n):
            name = mujoco.mj_id2name(theirs, obj, i)
            assert name, f"their {kind} {i} has no name: cannot pair it"
            j = mujoco.mj_name2id(ours, obj, _our_name(kind, name))
            assert j >= 0, f"their {kind} {name!r} has no counterpart {_our_name(kind, name)!r}"
            perm[i] = j
        assert sorted(perm) == list(range(n)), f"{kind}: pairing is not one-to-one"
        perms[kind] = perm
    # degrees of freedom follow their joints (every joint here is a hinge or a slide: one each)
    for m in (ours, theirs):
        assert set(m.jnt_type.tolist()) <= {int(mujoco.mjtJoint.mjJNT_HINGE),
                                            int(mujoco.mjtJoint.mjJNT_SLIDE)}
    perms["dof"] = ours.jnt_dofadr[perms["jnt"]][np.argsort(theirs.jnt_dofadr)]
    perms["qpos"] = ours.jnt_qposadr[perms["jnt"]][np.argsort(theirs.jnt_qposadr)]
    return perms


def _mapped(ids: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """Their ids translated to ours (-1, no element, stays -1)."""
    ids = np.asarray(ids)
    return np.where(ids >= 0, perm[np.clip(ids, 0, None)], ids)


def _mismatch(a: np.ndarray, b: np.ndarray) -> float | None:
    """The largest error of ``a`` (ours) against ``b`` (theirs) beyond tolerance, or None."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return float("inf")
    err = np.abs(a - b)
    bad = err > np.maximum(ATOL, RTOL * np.abs(b))
    return float(err[bad].max()) if bad.any() else None


def _inertia_tensors(m: mujoco.MjModel) -> np.ndarray:
    """(nbody, 3, 3) each body's inertia tensor in its own frame (principal axes may differ)."""
    out = np.empty((m.nbody, 3, 3))
    for b in range(m.nbody):
        r = np.empty(9)
        mujoco.mju_quat2Mat(r, m.body_iquat[b])
        r = r.reshape(3, 3)
        out[b] = r @ np.diag(m.body_inertia[b]) @ r.T
    return out


def _wraps(m: mujoco.MjModel, t: int, perms: dict | None) -> list[tuple]:
    """Tendon ``t``'s path: (wrap type, object, side site), ids translated when ``perms``."""
    out = []
    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
        typ, obj, prm = int(m.wrap_type[w]), int(m.wrap_objid[w]), float(m.wrap_prm[w])
        if perms is not None:
            obj = int(_mapped(obj, perms["site" if typ == mujoco.mjtWrap.mjWRAP_SITE
                                         else "geom"]))
            if typ != mujoco.mjtWrap.mjWRAP_SITE and prm >= 0:  # a geom's side site
                prm = float(_mapped(int(prm), perms["site"]))
        out.append((typ, obj, prm))
    return out


def compare_models(ours: mujoco.MjModel, theirs: mujoco.MjModel) -> list[str]:
    """Every disagreement between the two models, names aside (empty: they agree)."""
    problems = []
    for n in SIZES:
        if getattr(ours, n) != getattr(theirs, n):
            problems.append(f"{n}: ours {getattr(ours, n)}, theirs {getattr(theirs, n)}")
    if problems:
        return problems
    perms = _pairing(ours, theirs)
    for name in dir(theirs.opt):
        if name.startswith("_"):
            continue
        err = _mismatch(getattr(ours.opt, name), getattr(theirs.opt, name))
        if err is not None:
            problems.append(f"opt.{name}: ours {getattr(ours.opt, name)}, "
                            f"theirs {getattr(theirs.opt, name)}")
    compared = set()
    for kind in (*KINDS, "dof"):
        perm = perms[kind]
        for field in sorted(f for f in dir(theirs) if f.startswith(kind + "_")):
            if SKIP.search(field):
                continue
            a, b = getattr(ours, field), getattr(theirs, field)
            if not isinstance(b, np.ndarray) or b.shape[:1] != perm.shape:
                continue
            a = a[perm]
            if field in ID_FIELDS:
                b = _mapped(b, perms[ID_FIELDS[field]])
            elif field == "dof_parentid":
                b = _mapped(b, perms["dof"])
            elif field == "dof_jntid":
                b = _mapped(b, perms["jnt"])
            elif field == "dof_bodyid":
                b = _mapped(b, perms["body"])
            elif field == "actuator_trnid":  # tendon transmissions
                b = np.column_stack([_mapped(b[:, 0], perms["tendon"]), b[:, 1]])
            elif field in QUATS:  # q and -q are the same rotation
                b = b * np.where((a * b).sum(axis=1) < 0, -1.0, 1.0)[:, None]
            err = _mismatch(a, b)
            compared.add(field)
            if err is not None:
                problems.append(f"{field}: largest error {err:.3g}")
    err = _mismatch(_inertia_tensors(ours)[perms["body"]], _inertia_tensors(theirs))
    if err is not None:
        problems.append(f"body inertia tensor: largest error {err:.3g}")
    for field in ("qpos0", "qpos_spring"):
        err = _mismatch(getattr(ours, field)[perms["qpos"]], getattr(theirs, field))
        if err is not None:
            problems.append(f"{field}: largest error {err:.3g}")
    for i in range(theirs.ntendon):
        if _wraps(ours, perms["tendon"][i], None) != _wraps(theirs, i, perms):
            problems.append(f"tendon {mujoco.mj_id2name(theirs, OBJ.mjOBJ_TENDON, i)} path")
    # the comparison must have covered what the dynamics reads (a renamed field would skip)
    must = {"body_pos", "body_quat", "body_ipos", "body_mass", "jnt_range", "jnt_stiffness",
            "dof_damping", "dof_armature", "geom_size", "geom_pos", "geom_quat",
            "geom_friction", "geom_contype", "geom_conaffinity", "geom_solref", "geom_solimp",
            "site_pos", "site_size", "tendon_stiffness", "tendon_lengthspring",
            "actuator_gainprm", "actuator_biasprm", "actuator_dynprm", "actuator_gear",
            "actuator_lengthrange", "sensor_objid"}
    assert must <= compared, f"fields not compared: {sorted(must - compared)}"
    return problems


@pytest.fixture(scope="module")
def authors() -> settings_mod.Settings:
    return settings_mod.load(ROOT / "config" / "config.yaml", ROOT / "config" / "authors.yaml")


def _theirs(case: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(_reference_dir() / CASE_FILES[case]))


def test_authors_preset_validates_with_the_task_box_equal_to_the_joint_range():
    cfg = load(ROOT / "config" / "config.yaml", ROOT / "config" / "authors.yaml")
    for task in ("cyclical", "p2p"):
        for joint in ("thigh_range", "shin_range"):
            assert cfg["task"][task][joint] == cfg["body"]["leg"][joint]
    validate(cfg)
    assert cfg["results_root"] == "results/authors"


@pytest.mark.parametrize("case", list(CASE_FILES))
def test_compiled_models_agree(authors, case):
    theirs = _theirs(case)
    ours = build(authors.body, authors.case(case)).model
    problems = compare_models(ours, theirs)
    assert not problems, f"case {case}: " + "; ".join(problems)


def test_the_comparison_sees_a_difference(authors):
    """A changed number in their file is found (the comparison is not vacuous)."""
    text = (_reference_dir() / CASE_FILES["floor"]).read_text()
    changed = text.replace('<site name="SITE_RB_6" pos="0.0067 0 -0.0984"',
                           '<site name="SITE_RB_6" pos="0.0068 0 -0.0984"')
    assert changed != text
    theirs = mujoco.MjModel.from_xml_string(changed)
    problems = compare_models(build(authors.body, authors.case("floor")).model, theirs)
    assert any(p.startswith("site_pos") for p in problems), problems


@pytest.mark.parametrize("case", list(CASE_FILES))
def test_babbling_gives_the_same_joint_angles(authors, case):
    theirs = _theirs(case)
    ours = build(authors.body, authors.case(case)).model
    perms = _pairing(ours, theirs)
    dt = theirs.opt.timestep
    steps = n_steps(2.0, dt)
    # 3 redraws a second (their babbling's 1 would change few activations in 2 s)
    acts = babble_activations(steps, theirs.nu, dt, 3.0, np.random.default_rng(7))
    d_ours, d_theirs = mujoco.MjData(ours), mujoco.MjData(theirs)
    worst = 0.0
    legs = [i for i in range(theirs.njnt) if theirs.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
            and mujoco.mj_id2name(theirs, OBJ.mjOBJ_JOINT, i) not in ("rooty_rot", "rootx_rot")]
    assert len(legs) == 8
    q_theirs = theirs.jnt_qposadr[legs]
    q_ours = ours.jnt_qposadr[perms["jnt"][legs]]
    moved = np.zeros(8)
    for t in range(steps):
        d_theirs.ctrl[:] = acts[t]
        d_ours.ctrl[perms["actuator"]] = acts[t]
        mujoco.mj_step(theirs, d_theirs)
        mujoco.mj_step(ours, d_ours)
        worst = max(worst, float(np.abs(d_ours.qpos[q_ours] - d_theirs.qpos[q_theirs]).max()))
        moved = np.maximum(moved, np.abs(d_theirs.qpos[q_theirs] - theirs.qpos0[q_theirs]))
    assert np.isfinite(d_theirs.qpos).all() and moved.min() > 0.01, "the legs hardly moved"
    assert worst <= Q_TOL, f"case {case}: joint angles differ by up to {worst:.3g} rad"
    # the whole state, root included (the floor cases' body moves as theirs)
    err = _mismatch(d_ours.qpos[perms["qpos"]], d_theirs.qpos)
    assert err is None or err <= Q_TOL, f"case {case}: generalized positions differ by {err}"


def test_authors_body_options_without_their_files(authors):
    """The options their robot needs do what they say (runs without the reference files)."""
    for case in CASE_FILES:
        m = build(authors.body, authors.case(case)).model
        assert m.body("torso").pos[2] == 0.7  # start height fixed, floor cases too
        assert (m.actuator_lengthrange[:, 1] > m.actuator_lengthrange[:, 0]).all()  # compiler's
        for leg in ("rb", "lf"):
            assert np.allclose(m.site(f"{leg}_foot").pos, [0.12, 0.0, -0.17])
            assert np.allclose(m.geom(f"{leg}_thigh").size[:2], [0.046, 0.133])
            assert m.geom(f"{leg}_hip").contype[0] == 1
        assert m.geom("head").contype[0] == 1
        if authors.case(case).load_density:
            assert np.allclose(m.geom("load").pos, [0.075, 0.0, 0.075])
    assert build(authors.body, authors.case("air")).model.geom("floor").id >= 0
