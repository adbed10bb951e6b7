"""The body: one parametric description of the tendon-driven quadruped, built per case.

Every number comes from the config's ``body`` section; a case only toggles the root (fixed in
``air``, free in the sagittal plane plus roll on the floor) and the load on the back. The MJCF
text is generated, compiled once without muscles to sweep the tendon lengths over the joint
ranges, and compiled again with each muscle's ``lengthrange`` set from that sweep (MuJoCo's
own length-range search does not converge on this design).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from g2p.layout import LEGS, MUSCLES_PER_LEG

CASES: tuple[str, ...] = ("air", "floor", "light", "heavy")

# Legs: name -> (sign of x of the hip, sign of y of the hip). Right is -y, back is -x.
_LEG_SIGNS = {"rb": (-1, -1), "rf": (1, -1), "lb": (-1, 1), "lf": (1, 1)}


@dataclass(frozen=True)
class Body:
    """A compiled case: the MuJoCo model and where its leg joints live in qpos/qvel."""

    case: str
    model: mujoco.MjModel
    qpos_start: int  # leg joints occupy qpos[qpos_start : qpos_start + 8]
    qvel_start: int
    mass_kg: float

    @property
    def start_height(self) -> float:
        """Height of the torso centre at the initial state (root slide z = 0)."""
        return float(self.model.body_pos[self.model.body("torso").id][2])

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)


def _fmt(v) -> str:
    if np.isscalar(v):
        return f"{float(v):.6g}"
    return " ".join(f"{float(x):.6g}" for x in v)


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    el = ET.SubElement(parent, tag)
    for k, v in attrs.items():
        el.set(k.rstrip("_"), v if isinstance(v, str) else _fmt(v))
    return el


def case_spec(cases_cfg: dict, case: str) -> dict:
    """The config entry of one case, with a clear error for an unknown name."""
    if case not in cases_cfg:
        raise ValueError(f"unknown case {case!r}; allowed: {sorted(cases_cfg)}")
    return cases_cfg[case]


def build_mjcf(body: dict, case_cfg: dict, lengthranges: np.ndarray | None = None) -> str:
    """MJCF text of the quadruped for one case.

    ``body`` is the config's ``body`` section; ``case_cfg`` one entry of ``cases``. Without
    ``lengthranges`` the muscles are left out (used to sweep the tendon lengths).
    """
    leg = body["leg"]
    torso = body["torso"]
    mus = body["muscle"]
    root = ET.Element("mujoco", model=f"g2p_quadruped_{case_cfg['name']}")
    _sub(root, "compiler", angle="radian", inertiafromgeom="true")
    _sub(root, "option", timestep=body["timestep"], gravity=[0, 0, -body["gravity"]],
         integrator=body["integrator"])
    default = _sub(root, "default")
    _sub(default, "joint", armature=leg["armature"], limited="true",
         solimplimit=leg["solimplimit"], solreflimit=leg["solreflimit"])
    _sub(default, "geom", conaffinity="0", condim=str(body["contact"]["condim"]), contype="1",
         density=body["density"],
         friction=body["contact"]["friction"], solimp=body["contact"]["solimp"],
         solref=body["contact"]["solref"], rgba="0.8 0.6 0.4 1")
    _sub(default, "tendon", stiffness=leg["tendon_stiffness"], width="0.006")
    world = _sub(root, "worldbody")
    _sub(world, "light", directional="true", pos="0 0 3", dir="0 0 -1")
    if case_cfg["floor"]:
        _sub(world, "geom", name="floor", type="plane", size="40 40 40", conaffinity="1",
             rgba="0.8 0.9 0.8 1")

    half = torso["half_size"]
    t = _sub(world, "body", name="torso", pos=[0, 0, torso["height"]])
    if not case_cfg["fixed"]:
        for name, typ, axis in (("rootx", "slide", "1 0 0"), ("rootz", "slide", "0 0 1"),
                                ("root_pitch", "hinge", "0 1 0"), ("root_roll", "hinge", "1 0 0")):
            _sub(t, "joint", name=name, type=typ, axis=axis, limited="false",
                 armature=body["root"]["armature"], damping=body["root"]["damping"],
                 stiffness="0")
    _sub(t, "geom", name="torso", type="box", size=half)
    for part, typ in (("neck", "capsule"), ("head", "ellipsoid"), ("tail", "capsule")):
        v = body["visual"][part]
        sign = 1.0 if v["end"] == "front" else -1.0
        _sub(t, "geom", name=part, type=typ, density=body["visual_density"],
             axisangle=[0, 1, 0, v["pitch"]], pos=[sign * (half[0] + v["x"]), 0, v["z"]],
             size=v["size"], contype="0")
    load = case_cfg.get("load_density")
    if load:
        lh = body["load"]["half_size"]
        _sub(t, "geom", name="load", type="box", size=lh, density=load,
             pos=[0, 0, half[2] + lh[2]], rgba="0.4 0.4 0.9 1")

    tendons = _sub(root, "tendon")
    sensors = _sub(root, "sensor")
    hips = body["hip"]
    r_wrap = leg["wrap_radius"]
    h_wrap = leg["wrap_half_length"]
    r_limb = leg["limb_radius"]
    for name in LEGS:
        sx, sy = _LEG_SIGNS[name]
        hip = np.array([sx * hips["x"], sy * hips["y"], 0.0])
        U = name.upper()
        for i, off in enumerate(leg["torso_sites"]):
            _sub(t, "site", name=f"S_{U}_{i}", pos=hip + np.array([off[0], 0, off[1]]),
                 size="0.01")
        th = _sub(t, "body", name=f"{name}_thigh", pos=hip)
        _sub(th, "joint", name=f"{name}_thigh", type="hinge", axis="0 1 0",
             range=leg["thigh_range"], damping=leg["thigh_damping"],
             stiffness=leg["thigh_stiffness"], springref=leg["thigh_springref"])
        _sub(th, "geom", name=f"{U}_HIP", type="cylinder", zaxis="0 1 0",
             size=[r_wrap, h_wrap], rgba="1 1 1 .5", contype="0")
        knee = leg["knee"]
        _sub(th, "geom", name=f"{name}_thigh", type="capsule",
             fromto=[0, 0, 0, knee[0], 0, knee[1]], size=[r_limb])
        for i, p in enumerate(leg["thigh_sidesites"]):
            _sub(th, "site", name=f"SS_{U}_{i}", pos=[p[0], 0, p[1]], size="0.01", group="1")
        for i, p in enumerate(leg["thigh_sites"], start=3):
            _sub(th, "site", name=f"S_{U}_{i}", pos=[p[0], 0, p[1]], size="0.01")
        sh = _sub(th, "body", name=f"{name}_shin", pos=[knee[0], 0, knee[1]])
        _sub(sh, "joint", name=f"{name}_shin", type="hinge", axis="0 1 0",
             range=leg["shin_range"], damping=leg["shin_damping"],
             stiffness=leg["shin_stiffness"], springref=leg["shin_springref"])
        _sub(sh, "geom", name=f"{U}_KNEE", type="cylinder", zaxis="0 1 0",
             size=[r_wrap, h_wrap], rgba="1 1 1 .5", contype="0")
        foot = leg["foot"]
        _sub(sh, "geom", name=f"{name}_shin", type="capsule", fromto=[0, 0, 0, foot[0], 0, foot[1]],
             size=[r_limb], rgba="0.9 0.6 0.6 1")
        _sub(sh, "site", name=f"{name}_foot", type="capsule", pos=[foot[0], 0, foot[1]],
             zaxis=[foot[0], 0, foot[1]], size=leg["touch_size"], rgba="0 1 0 .2")
        for i, p in enumerate(leg["shin_sidesites"], start=2):
            _sub(sh, "site", name=f"SS_{U}_{i}", pos=[p[0], 0, p[1]], size="0.01", group="1")
        for i, p in enumerate(leg["shin_sites"], start=6):
            _sub(sh, "site", name=f"S_{U}_{i}", pos=[p[0], 0, p[1]], size="0.01")
        for k, path in enumerate(leg["tendon_paths"]):
            sp = _sub(tendons, "spatial", name=f"T_{U}_M{k}")
            for el in path:
                if el.startswith("S"):
                    _sub(sp, "site", site=f"S_{U}_{el[1:]}")
                else:  # "HIP:0" / "KNEE:3": wrap around a joint cylinder via a side site
                    geom, side = el.split(":")
                    _sub(sp, "geom", geom=f"{U}_{geom}", sidesite=f"SS_{U}_{side}")
        _sub(sensors, "touch", name=f"touch_{name}", site=f"{name}_foot")

    if lengthranges is not None:
        act = _sub(root, "actuator")
        for idx, (name, k) in enumerate((n, k) for n in LEGS for k in range(MUSCLES_PER_LEG)):
            _sub(act, "muscle", name=f"{name}_{k}", tendon=f"T_{name.upper()}_M{k}",
                 gear=mus["gear"], force=mus["force"], ctrllimited="true", ctrlrange="0 1",
                 lengthrange=lengthranges[idx] * mus["gear"], range=mus["operating_range"],
                 timeconst=mus["timeconst"], vmax=mus["vmax"])
    return ET.tostring(root, encoding="unicode")


def tendon_length_ranges(model: mujoco.MjModel, qpos_start: int, n_grid: int) -> np.ndarray:
    """Min and max length of every tendon over a grid of each leg's (thigh, shin) range."""
    d = mujoco.MjData(model)
    lo = model.jnt_range[model.jnt_qposadr >= qpos_start][:, 0]
    hi = model.jnt_range[model.jnt_qposadr >= qpos_start][:, 1]
    thigh = np.linspace(lo[0], hi[0], n_grid)
    shin = np.linspace(lo[1], hi[1], n_grid)
    lengths = []
    for a in thigh:
        for b in shin:
            d.qpos[qpos_start:qpos_start + 8] = np.tile([a, b], 4)
            mujoco.mj_kinematics(model, d)
            mujoco.mj_comPos(model, d)
            mujoco.mj_tendon(model, d)
            lengths.append(d.ten_length.copy())
    lengths = np.array(lengths)
    return np.stack([lengths.min(0), lengths.max(0)], axis=1)


def _settle_height(model: mujoco.MjModel, body: dict) -> float:
    """Torso height at which the lowest foot at the initial posture touches the floor."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    feet = [model.site(f"{n}_foot").id for n in LEGS]
    lowest = min(d.site_xpos[i][2] for i in feet) - body["leg"]["limb_radius"]
    return body["torso"]["height"] - lowest


def build(body: dict, cases_cfg: dict, case: str) -> Body:
    """Compile the model of one case from the parametric description."""
    spec = dict(case_spec(cases_cfg, case), name=case)
    body = _with_start_height(body, spec)
    xml0 = build_mjcf(body, spec)
    m0 = mujoco.MjModel.from_xml_string(xml0)
    qstart = 0 if spec["fixed"] else 4
    lr = tendon_length_ranges(m0, qstart, body["muscle"]["lengthrange_grid"])
    model = mujoco.MjModel.from_xml_string(build_mjcf(body, spec, lr))
    mass = float(model.body_subtreemass[model.body("torso").id])
    return Body(case=case, model=model, qpos_start=qstart, qvel_start=qstart, mass_kg=mass)


def _with_start_height(body: dict, spec: dict) -> dict:
    """On the floor, start with the feet just on the ground; in air, hang at the set height."""
    if spec["fixed"]:
        return body
    probe = build_mjcf(body, dict(spec, fixed=True, floor=False, load_density=None))
    h = _settle_height(mujoco.MjModel.from_xml_string(probe), body)
    torso = dict(body["torso"], height=h + body["torso"]["start_clearance"])
    return dict(body, torso=torso)


@lru_cache(maxsize=32)
def _cached(body_json: str, cases_json: str, case: str) -> Body:
    return build(json.loads(body_json), json.loads(cases_json), case)


def load_case(cfg: dict, case: str) -> Body:
    """Compile (once per process) the model of ``case`` from a full config."""
    return _cached(json.dumps(cfg["body"], sort_keys=True), json.dumps(cfg["cases"],
                   sort_keys=True), case)

