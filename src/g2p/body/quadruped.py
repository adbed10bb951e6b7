"""The body: one parametric description of the tendon-driven quadruped, built per case.

Every number comes from the config's ``body`` section (``settings.BodySettings``); a case
sets the root (fixed in ``air``, free in the sagittal plane plus roll on the floor), the floor,
the load on the back and, optionally, one injured muscle (weakened, or cut) and a change of the
body (``cases.<c>.body``: body keys of its own, per-leg and per-muscle numbers). The MJCF is
generated in the style of MuJoCo Menagerie and dm_control: named default classes for each kind
of element, one builder for the two leg segments, one naming convention (``{leg}_{part}``:
``rb_thigh``, ``rb_hip``, ``rb_site3``, ``rb_side1``, ``rb_tendon0``, ``rb_muscle0``,
``rb_touch``). It is compiled once without muscles to sweep the tendon lengths over the joint
ranges, and again with each muscle's ``lengthrange`` set from that sweep (MuJoCo's own length-
range search does not converge on this design). A body may instead leave the length ranges to
MuJoCo's compiler (``muscle.lengthrange: compiler``), place its limb capsules and touch sites
by centre and pitch, fix the torso's start height and the load's position, and let the visual
parts and wrapping cylinders collide with the floor: what the authors' published robot needs.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from functools import lru_cache

import mujoco
import numpy as np

from g2p.body.model import Body
from g2p.names import LEGS, MUSCLES_PER_LEG, N_LEGS, QUADRUPED
from g2p.settings import BodySettings, Case, LegChange, LimbPose, MuscleChange, TouchSite
from g2p.settings.body import changed_body

# Legs: name -> (sign of x of the hip, sign of y of the hip). Right is -y, back is -x.
_LEG_SIGNS = {"rb": (-1, -1), "rf": (1, -1), "lb": (-1, 1), "lf": (1, 1)}
_VISUAL_TYPES = {"neck": "capsule", "head": "ellipsoid", "tail": "capsule"}
_ROOT_JOINTS = (("rootx", "slide", "1 0 0"), ("rootz", "slide", "0 0 1"),
                ("root_pitch", "hinge", "0 1 0"), ("root_roll", "hinge", "1 0 0"))


# --- MJCF ---------------------------------------------------------------------------------------

def _fmt(v) -> str:
    if np.isscalar(v):
        return f"{float(v):.6g}"
    return " ".join(f"{float(x):.6g}" for x in v)


def _full(v) -> str:
    """A number or vector at full precision (the shortest text that reads back exactly)."""
    if np.isscalar(v):
        return repr(float(v))
    return " ".join(repr(float(x)) for x in v)


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    el = ET.SubElement(parent, tag)
    for k, v in attrs.items():
        el.set(k.rstrip("_"), v if isinstance(v, str) else _fmt(v))
    return el


def _defaults(root: ET.Element, body: BodySettings) -> None:
    """The main defaults (every joint, geom, tendon) and one named class per kind of element."""
    leg, contact = body.leg, body.contact
    default = _sub(root, "default")
    _sub(default, "joint", armature=leg.armature, limited="true", solimplimit=leg.solimplimit,
         solreflimit=leg.solreflimit)
    _sub(default, "geom", conaffinity="0", condim=str(contact.condim), contype="1",
         density=body.density, friction=contact.friction, solimp=contact.solimp,
         solref=contact.solref, rgba="0.8 0.6 0.4 1")
    _sub(default, "tendon", stiffness=leg.tendon_stiffness, width="0.006")
    classes = {
        "root": ("joint", dict(limited="false", armature=body.root.armature,
                               damping=body.root.damping, stiffness="0")),
        "leg_joint": ("joint", dict(type="hinge", axis="0 1 0")),
        "visual": ("geom", dict(density=body.visual_density,
                                **({} if contact.collide_visual else {"contype": "0"}))),
        "wrap": ("geom", dict(type="cylinder", zaxis="0 1 0", size=[leg.wrap_radius,
                                                                     leg.wrap_half_length],
                              rgba="1 1 1 .5",
                              **({} if contact.collide_wrap else {"contype": "0"}))),
        "limb": ("geom", dict(type="capsule", size=[leg.limb_radius])),
        "site": ("site", dict(size="0.01")),
        "sidesite": ("site", dict(size="0.01", group="1")),
    }
    for name, (tag, attrs) in classes.items():
        _sub(_sub(default, "default", class_=name), tag, **attrs)


def _pitched(pos, pitch: float) -> dict[str, str]:
    """Attributes placing an element at (x, z) ``pos``, rotated by ``pitch`` about y."""
    return {"pos": _full([pos[0], 0, pos[1]]), "axisangle": _full([0, 1, 0, pitch])}


def _segment(parent: ET.Element, leg: str, part: str, pos, joint_range, damping, stiffness,
             springref, wrap: str, end, sidesites, first_side: int, sites, first_site: int,
             rgba: str | None = None, foot_touch: tuple[float, float] | None = None,
             limb: LimbPose | None = None, radius: float = 0.0,
             touch_site: TouchSite | None = None, armature: float | None = None,
             density: float | None = None) -> ET.Element:
    """One leg segment (thigh or shin): hinge, wrapping cylinder, limb, foot, tendon sites.

    ``limb`` places the capsule (of ``radius``) by centre, pitch and half-length instead of
    from the hinge to ``end``; ``touch_site`` places the foot's touch site likewise. A case's
    leg change sets the hinge's ``armature`` and the segment's geoms' ``density`` (None: the
    defaults'; nothing is written, so an unchanged body's MJCF stays as it was).
    """
    seg = _sub(parent, "body", name=f"{leg}_{part}", pos=pos)
    _sub(seg, "joint", class_="leg_joint", name=f"{leg}_{part}", range=joint_range,
         damping=damping, stiffness=stiffness, springref=springref,
         **({} if armature is None else {"armature": armature}))
    dens = {} if density is None else {"density": density}
    _sub(seg, "geom", class_="wrap", name=f"{leg}_{wrap}", **dens)
    colour = {"rgba": rgba, **dens} if rgba else dens
    if limb is None:
        _sub(seg, "geom", class_="limb", name=f"{leg}_{part}",
             fromto=[0, 0, 0, end[0], 0, end[1]], **colour)
    else:
        _sub(seg, "geom", class_="limb", name=f"{leg}_{part}", size=_full([radius,
                                                                             limb.half_length]),
             **_pitched(limb.pos, limb.pitch), **colour)
    if foot_touch is not None and touch_site is not None:  # the touch site's own pose
        _sub(seg, "site", name=f"{leg}_foot", type="capsule", size=_full(foot_touch),
             rgba="0 1 0 .2", **_pitched(touch_site.pos, touch_site.pitch))
    elif foot_touch is not None:  # the touch sensor's site at the tip of the shin
        _sub(seg, "site", name=f"{leg}_foot", type="capsule", pos=[end[0], 0, end[1]],
             zaxis=[end[0], 0, end[1]], size=foot_touch, rgba="0 1 0 .2")
    for i, p in enumerate(sidesites, start=first_side):
        _sub(seg, "site", class_="sidesite", name=f"{leg}_side{i}", pos=[p[0], 0, p[1]])
    for i, p in enumerate(sites, start=first_site):
        _sub(seg, "site", class_="site", name=f"{leg}_site{i}", pos=[p[0], 0, p[1]])
    return seg


def _muscle_change(case: Case, leg: str, muscle: int) -> MuscleChange:
    """What a case changes of one muscle: its ``body.muscles`` entry, or its injury (a force
    fraction; a cut tendon carries nothing: no force and no stiffness of its own)."""
    inj = case.injury
    if inj is not None and (inj.leg, inj.muscle) == (leg, muscle):
        return MuscleChange(force_scale=inj.fraction,
                            tendon_stiffness=0.0 if inj.cut else None)
    changes = case.body.muscles if case.body is not None else None
    return (changes or {}).get(f"{leg}_{muscle}", MuscleChange())


def _leg_change(case: Case, leg: str) -> LegChange:
    changes = case.body.legs if case.body is not None else None
    return (changes or {}).get(leg, LegChange())


#: The leg's numbers a case's ``body.legs.<leg>`` sets in place (the others are attributes).
_LEG_KEYS = ("thigh_damping", "shin_damping", "thigh_stiffness", "shin_stiffness",
             "thigh_springref", "shin_springref")


def _leg(torso: ET.Element, tendons: ET.Element, sensors: ET.Element, body: BodySettings,
         leg: str, case: Case) -> None:
    """One leg: torso sites, thigh and shin segments, its three tendons and its touch sensor,
    with what the case changes of this leg and its muscles' tendons."""
    own = _leg_change(case, leg)
    g = dataclasses.replace(body.leg, **{k: getattr(own, k) for k in _LEG_KEYS
                                          if getattr(own, k) is not None})
    sx, sy = _LEG_SIGNS[leg]
    hip = np.array([sx * body.hip.x, sy * body.hip.y, 0.0])
    for i, off in enumerate(g.torso_sites):
        _sub(torso, "site", class_="site", name=f"{leg}_site{i}",
             pos=hip + np.array([off[0], 0, off[1]]))
    n_torso, n_thigh = len(g.torso_sites), len(g.thigh_sites)
    thigh = _segment(torso, leg, "thigh", hip, g.thigh_range, g.thigh_damping,
                     g.thigh_stiffness, g.thigh_springref, "hip", g.knee, g.thigh_sidesites, 0,
                     g.thigh_sites, n_torso, limb=g.thigh_limb, radius=g.limb_radius,
                     armature=own.armature, density=own.thigh_density)
    _segment(thigh, leg, "shin", [g.knee[0], 0, g.knee[1]], g.shin_range, g.shin_damping,
             g.shin_stiffness, g.shin_springref, "knee", g.foot, g.shin_sidesites,
             len(g.thigh_sidesites), g.shin_sites, n_torso + n_thigh, rgba="0.9 0.6 0.6 1",
             foot_touch=g.touch_size, limb=g.shin_limb, radius=g.limb_radius,
             touch_site=g.touch_site, armature=own.armature, density=own.shin_density)
    for k, path in enumerate(g.tendon_paths):
        stiffness = _muscle_change(case, leg, k).tendon_stiffness
        stiffness = own.tendon_stiffness if stiffness is None else stiffness
        sp = _sub(tendons, "spatial", name=f"{leg}_tendon{k}",
                  **({} if stiffness is None else {"stiffness": stiffness}))
        for el in path:
            if el.startswith("S"):
                _sub(sp, "site", site=f"{leg}_site{el[1:]}")
            else:  # "HIP:0" / "KNEE:3": wrap around a joint cylinder via a side site
                geom, side = el.split(":")
                _sub(sp, "geom", geom=f"{leg}_{geom.lower()}", sidesite=f"{leg}_side{side}")
    _sub(sensors, "touch", name=f"{leg}_touch", site=f"{leg}_foot")


#: ``build_mjcf``'s ``lengthranges`` for muscles whose length range MuJoCo's compiler finds.
COMPILER = "compiler"


def build_mjcf(body: BodySettings, case: Case, lengthranges: np.ndarray | str | None = None,
               torso_height: float | None = None) -> str:
    """MJCF text of the quadruped for one case.

    A case's body change (``case.body``) sets its whole-body keys into ``body`` and its
    per-leg and per-muscle numbers on those elements. An injured case (``case.injury``) has
    one muscle at ``fraction`` of the config's force; at 0 (a cut) its tendon's stiffness
    is 0 as well.

    Without ``lengthranges`` the muscles are left out (used to sweep the tendon lengths);
    ``COMPILER`` writes them without a length range, for MuJoCo's compiler to find.
    ``torso_height`` overrides the config's (the floor cases start with the feet on the floor).
    """
    body = changed_body(body, case.body)
    root = ET.Element("mujoco", model=f"g2p_quadruped_{case.name}")
    _sub(root, "compiler", angle="radian", inertiafromgeom="true")
    _sub(root, "option", timestep=body.timestep, gravity=[0, 0, -body.gravity],
         integrator=body.integrator)
    _defaults(root, body)
    world = _sub(root, "worldbody")
    _sub(world, "light", directional="true", pos="0 0 3", dir="0 0 -1")
    if case.floor:
        _sub(world, "geom", name="floor", type="plane", size="40 40 40", conaffinity="1",
             rgba="0.8 0.9 0.8 1")

    half = body.torso.half_size
    height = body.torso.height if torso_height is None else torso_height
    t = _sub(world, "body", name="torso", pos=[0, 0, height])
    if not case.fixed:
        for name, typ, axis in _ROOT_JOINTS:
            _sub(t, "joint", class_="root", name=name, type=typ, axis=axis)
    _sub(t, "geom", name="torso", type="box", size=half)
    for part, typ in _VISUAL_TYPES.items():
        v = getattr(body.visual, part)
        sign = 1.0 if v.end == "front" else -1.0
        _sub(t, "geom", class_="visual", name=part, type=typ, axisangle=[0, 1, 0, v.pitch],
             pos=[sign * (half[0] + v.x), 0, v.z], size=v.size)
    if case.load_density:
        lh = body.load.half_size
        pos = [0, 0, half[2] + lh[2]] if body.load.pos is None else _full(body.load.pos)
        _sub(t, "geom", name="load", type="box", size=lh, density=case.load_density,
             pos=pos, rgba="0.4 0.4 0.9 1")

    tendons = _sub(root, "tendon")
    sensors = _sub(root, "sensor")
    for leg in LEGS:
        _leg(t, tendons, sensors, body, leg, case)

    if lengthranges is not None:
        mus = body.muscle
        act = _sub(root, "actuator")
        for idx, (leg, k) in enumerate((n, k) for n in LEGS for k in range(MUSCLES_PER_LEG)):
            # An injury scales the muscle's peak force F0: active and passive force alike
            # (MuJoCo's muscle scales both by F0); the geometry and length range are the
            # healthy ones, so the activation the map sends still means the same stretch.
            scale = _muscle_change(case, leg, k).force_scale
            force = mus.force * (1.0 if scale is None else scale)
            lr = {} if isinstance(lengthranges, str) else {
                "lengthrange": lengthranges[idx] * mus.gear}
            _sub(act, "muscle", name=f"{leg}_muscle{k}", tendon=f"{leg}_tendon{k}",
                 gear=mus.gear, force=force, ctrllimited="true", ctrlrange="0 1",
                 **lr, range=mus.operating_range, timeconst=mus.timeconst, vmax=mus.vmax)
    return ET.tostring(root, encoding="unicode")


# --- compiling a case ---------------------------------------------------------------------------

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
            d.qpos[qpos_start:qpos_start + QUADRUPED.n_joints] = np.tile([a, b], N_LEGS)
            mujoco.mj_kinematics(model, d)
            mujoco.mj_comPos(model, d)
            mujoco.mj_tendon(model, d)
            lengths.append(d.ten_length.copy())
    lengths = np.array(lengths)
    return np.stack([lengths.min(0), lengths.max(0)], axis=1)


def _floor_start_height(body: BodySettings, case: Case) -> float:
    """Torso height at which the lowest foot of the initial posture is ``start_clearance`` up."""
    probe = Case(name=case.name, fixed=True, floor=False, load_density=None, body=case.body)
    model = mujoco.MjModel.from_xml_string(build_mjcf(body, probe))
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    body = changed_body(body, case.body)  # a case that changes the legs' shape stands on them
    lowest = min(d.site_xpos[model.site(f"{n}_foot").id][2] for n in LEGS) - body.leg.limb_radius
    return body.torso.height - lowest + body.torso.start_clearance


def _qpos_start(case: Case) -> int:
    return 0 if case.fixed else len(_ROOT_JOINTS)


@lru_cache(maxsize=32)
def case_mjcf(body: BodySettings, case: Case) -> str:
    """The final MJCF text of one case (muscle length ranges and start height resolved).

    ``build`` compiles exactly this text; the renderer (``g2p.video``) adds its camera,
    light and floor texture to it, so a replay shows the simulated body and nothing else.

    The length ranges are swept on the case's own body. The sweep reads positions only
    (sites, wrapping cylinders, joint ranges), so an injury or a change of stiffness,
    damping, force or density leaves them the healthy body's, bit for bit; a change of the
    legs' shape or ranges sweeps its own.
    """
    own = changed_body(body, case.body)
    if case.fixed:
        height = None
    elif own.torso.start_height is not None:
        height = own.torso.start_height
    else:
        height = _floor_start_height(body, case)
    if own.muscle.lengthrange == COMPILER:
        return build_mjcf(body, case, COMPILER, torso_height=height)
    m0 = mujoco.MjModel.from_xml_string(build_mjcf(body, case, torso_height=height))
    lr = tendon_length_ranges(m0, _qpos_start(case), own.muscle.lengthrange_grid)
    return build_mjcf(body, case, lr, torso_height=height)


@lru_cache(maxsize=32)
def build(body: BodySettings, case: Case) -> Body:
    """Compile the model of one case (once per process: settings are hashable)."""
    qstart = _qpos_start(case)
    model = mujoco.MjModel.from_xml_string(case_mjcf(body, case))
    mass = float(model.body_subtreemass[model.body("torso").id])
    return Body(case=case.name, model=model, qpos_start=qstart, qvel_start=qstart, mass_kg=mass,
                layout=QUADRUPED)
