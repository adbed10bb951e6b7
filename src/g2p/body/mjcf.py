"""A body read from an MJCF file (``body.mjcf``): MyoSuite's finger and elbow, or any model.

The G2P study needs of a body only what ``g2p.body.model.Body`` holds: a compiled model, where its
controlled joints sit in ``qpos``/``qvel``, its muscles (the model's actuators, in order), its
touch sensors and its mass. The quadruped is built by ``g2p.body`` from numbers; a body read
from a file gets the same from here, so the science modules never ask which kind they run.

The layout (``g2p.names.Layout``) comes from the config's names: joints are the model's joint
names, muscles its actuator names, one touch reading per limb (the column is the limb's name,
``Limb.touch`` the sensor's). The layout fixes every array's order, so the model must agree
with it: the controlled joints consecutive in ``qpos`` in layout order, every actuator a
muscle of the layout in actuator order, the touch sensors consecutive in ``sensordata``.
``check`` says which key breaks that, once, before any job runs (``g2p.body.check.validate``).

The model is kept as it is (its timestep, integrator, gravity, base): a case may only add a
load, ``cases.<c>.load_kg`` as a point-like sphere on ``body.mjcf.load.body`` that collides
with nothing. Floor cases, free roots, load densities and injuries are the quadruped's.

A model inside an installed package is named ``"<package>:<path inside it>"`` and found
through ``importlib.resources``, never imported (the code hash reads import statements as
code dependencies).
"""

from __future__ import annotations

import functools
import importlib.resources
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from g2p.config import ConfigError, Configuration
from g2p.names import Layout, Limb
from g2p.settings.body import BodySettings, Case, MjcfBody
from g2p.settings.study import Tasks

#: The name of the body a case's load adds (a child of ``body.mjcf.load.body``).
LOAD_BODY = "g2p_load"
#: The tasks whose boxes an MJCF body gives joint by joint (``task.<t>.joints``).
TASK_KEYS: tuple[str, ...] = ("cyclical", "p2p")

_CONTROLLED = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def model_path(model: str) -> Path:
    """The file of ``body.mjcf.model``: a path, or ``"<package>:<path inside it>"``.

    Raises ConfigError naming ``body.mjcf.model`` when the package is not installed or the
    file does not exist.
    """
    pkg, sep, rel = model.partition(":")
    if sep and pkg.isidentifier() and rel:
        try:
            path = Path(str(importlib.resources.files(pkg) / rel))
        except (ModuleNotFoundError, TypeError):  # not installed, or not a package
            raise ConfigError(f"config key 'body.mjcf.model': {model!r} names package {pkg!r}, "
                              "which is not installed; allowed: a path, or "
                              "'<installed package>:<path inside it>'") from None
    else:
        path = Path(model)
    if not path.is_file():
        raise ConfigError(f"config key 'body.mjcf.model': {model!r}: no file {str(path)!r}")
    return path


def load_spec(mjcf: MjcfBody) -> mujoco.MjSpec:
    """The model's file as a fresh ``MjSpec`` (ConfigError naming the key if MuJoCo fails)."""
    path = model_path(mjcf.model)
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as err:  # MuJoCo's parse errors are plain ValueErrors with its message
        raise ConfigError(f"config key 'body.mjcf.model': MuJoCo cannot read {str(path)!r}: "
                          f"{err}") from None


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, n: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(n)]


def _is_muscle(model: mujoco.MjModel, i: int) -> bool:
    return (int(model.actuator_dyntype[i]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)
            or int(model.actuator_gaintype[i]) == int(mujoco.mjtGain.mjGAIN_MUSCLE))


class _Limb(NamedTuple):
    """One limb as the config gives it (defaults filled in) and its config key."""

    name: str
    key: str
    joints: tuple[str, ...]
    muscles: tuple[str, ...]
    touch: str | None


def _limbs(mjcf: MjcfBody, model: mujoco.MjModel) -> tuple[_Limb, ...]:
    """Each limb of the layout, defaults filled in, duplicates refused."""
    joint_names = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    actuators = _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
    if mjcf.limbs is None:
        joints = mjcf.joints if mjcf.joints is not None else tuple(
            n for i, n in enumerate(joint_names) if int(model.jnt_type[i]) in _CONTROLLED)
        muscles = mjcf.muscles if mjcf.muscles is not None else tuple(actuators)
        return (_Limb(mjcf.name, "body.mjcf", tuple(joints), tuple(muscles), None),)
    limbs = tuple(_Limb(name, f"body.mjcf.limbs.{name}", limb.joints, limb.muscles, limb.touch)
                  for name, limb in mjcf.limbs.items())
    for what, given in (("joints", mjcf.joints), ("muscles", mjcf.muscles)):
        listed = tuple(n for limb in limbs for n in getattr(limb, what))
        if given is not None and tuple(given) != listed:
            raise ConfigError(f"config key 'body.mjcf.{what}': {list(given)} differs from the "
                              f"limbs' {what} in order, {list(listed)}; allowed: null or that "
                              "list")
        seen: dict[str, str] = {}
        for limb in limbs:
            for n in getattr(limb, what):
                if n in seen:
                    raise ConfigError(f"config key 'body.mjcf.limbs': {what[:-1]} {n!r} is in "
                                      f"limbs {seen[n]!r} and {limb.name!r}; allowed: one limb "
                                      "each")
                seen[n] = limb.name
    return limbs


#: A moment arm (m/rad or m/m) below this is no moment: a muscle spans only the joints it moves.
SPAN_TOLERANCE = 1e-6


def moment_arms(model: mujoco.MjModel, eps: float = 1e-6) -> np.ndarray:
    """(actuators, qpos) d(actuator length)/d(qpos) at the model's initial posture, by central
    differences (MuJoCo's own moments are sparse; this reads every joint the same way)."""
    d = mujoco.MjData(model)
    arms = np.zeros((model.nu, model.nq))
    for k in range(model.nq):
        lengths = []
        for step in (eps, -eps):
            d.qpos[:] = model.qpos0
            d.qpos[k] += step
            mujoco.mj_fwdPosition(model, d)
            lengths.append(d.actuator_length.copy())
        arms[:, k] = (lengths[0] - lengths[1]) / (2 * eps)
    return arms


def _check_spans(model: mujoco.MjModel, limbs: tuple[_Limb, ...], joint_names: list[str]) -> None:
    """A muscle that moves a joint of another limb makes the per-limb nets wrong: refuse it."""
    arms = moment_arms(model)
    actuators = _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
    for limb in limbs:
        for m in limb.muscles:
            row = arms[actuators.index(m)]
            for other in limbs:
                if other is limb:
                    continue
                for j in other.joints:
                    arm = row[model.jnt_qposadr[joint_names.index(j)]]
                    if abs(arm) > SPAN_TOLERANCE:
                        raise ConfigError(
                            f"config key 'body.mjcf.limbs': muscle {m!r} of limb "
                            f"{limb.name!r} spans joint {j!r} of limb {other.name!r} (moment "
                            f"arm {arm:.3g} at the initial posture); allowed: a limb holding "
                            "every joint its muscles move")


def layout(mjcf: MjcfBody, model: mujoco.MjModel) -> Layout:
    """The body's layout read off the config and checked against the compiled model.

    Raises one ConfigError naming the key for a joint, muscle or touch sensor that is not in
    the model, not of its kind, or out of the order the layout needs (module docstring).
    """
    joint_names = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    actuators = _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
    sensors = _names(model, mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor)
    muscle_acts = [a for i, a in enumerate(actuators) if _is_muscle(model, i)]
    touch_sensors = [x for i, x in enumerate(sensors)
                     if int(model.sensor_type[i]) == int(mujoco.mjtSensor.mjSENS_TOUCH)]
    if not muscle_acts:
        raise ConfigError(f"config key 'body.mjcf.model': {mjcf.model!r}: the model has no "
                          "muscles (actuators with muscle dynamics/gain); allowed: a model "
                          "with muscle actuators")
    limbs = _limbs(mjcf, model)
    for limb in limbs:
        jkey, mkey = f"{limb.key}.joints", f"{limb.key}.muscles"
        if not limb.joints:
            raise ConfigError(f"config key {jkey!r}: no hinge or slide joint to "
                              "control; allowed: at least one")
        for j in limb.joints:
            if j not in joint_names:
                raise ConfigError(f"config key {jkey!r}: joint {j!r} is not in the "
                                  f"model; allowed: {joint_names}")
            jtype = int(model.jnt_type[joint_names.index(j)])
            if jtype not in _CONTROLLED:
                raise ConfigError(f"config key {jkey!r}: joint {j!r} is a "
                                  f"{mujoco.mjtJoint(jtype).name} joint; allowed: hinge or "
                                  "slide joints")
            if not model.jnt_limited[joint_names.index(j)]:
                raise ConfigError(f"config key {jkey!r}: joint {j!r} has no range in the "
                                  "model (limited false), so no task box, audit grid or "
                                  "free posture can be set inside it; allowed: limited hinge "
                                  "or slide joints")
        for m in limb.muscles:
            if m not in actuators:
                raise ConfigError(f"config key {mkey!r}: muscle {m!r} is not an "
                                  f"actuator of the model; allowed: {actuators}")
            if m not in muscle_acts:
                raise ConfigError(f"config key {mkey!r}: actuator {m!r} is not a muscle "
                                  "(muscle dynamics/gain); allowed: the muscle actuators "
                                  f"{muscle_acts}")
    order = [j for limb in limbs for j in limb.joints]
    jkey = "body.mjcf.joints" if mjcf.limbs is None else "body.mjcf.limbs"
    for a, b in zip(order, order[1:], strict=False):
        ia, ib = joint_names.index(a), joint_names.index(b)
        if (model.jnt_qposadr[ib] != model.jnt_qposadr[ia] + 1
                or model.jnt_dofadr[ib] != model.jnt_dofadr[ia] + 1):
            raise ConfigError(f"config key {jkey!r}: joint {b!r} does not follow {a!r} in qpos; "
                              "the layout needs the controlled joints consecutive in qpos, in "
                              f"the order given (the model's joints, in order: {joint_names})")
    muscles = [m for limb in limbs for m in limb.muscles]
    mkey = "body.mjcf.muscles" if mjcf.limbs is None else "body.mjcf.limbs"
    for a in actuators:
        if a not in muscles:
            raise ConfigError(f"config key {mkey!r}: actuator {a!r} is not among the layout's "
                              "muscles; every actuator must be a muscle of the layout (all of "
                              f"{actuators})")
    if muscles != actuators:
        raise ConfigError(f"config key {mkey!r}: the layout's muscles {muscles}, limb by limb, "
                          f"are not in the model's actuator order {actuators}; allowed: that "
                          "order")
    if len(limbs) > 1:
        _check_spans(model, limbs, joint_names)
    touch = [limb.touch for limb in limbs]
    if any(t is not None for t in touch):
        if any(t is None for t in touch):
            some = [limb.name for limb in limbs if limb.touch is not None]
            raise ConfigError(f"config key 'body.mjcf.limbs': touch sensors on limbs {some} "
                              f"but not on {[x.name for x in limbs if x.name not in some]}; "
                              "allowed: every limb or none")
        for limb in limbs:
            t = limb.touch
            if t not in sensors:
                raise ConfigError(f"config key '{limb.key}.touch': sensor {t!r} is not in the "
                                  f"model; allowed: {touch_sensors}")
            if t not in touch_sensors:
                raise ConfigError(f"config key '{limb.key}.touch': sensor {t!r} is not a touch "
                                  f"sensor; allowed: {touch_sensors}")
        adr = [int(model.sensor_adr[sensors.index(t)]) for t in touch]
        if adr != list(range(adr[0], adr[0] + len(adr))):
            raise ConfigError(f"config key 'body.mjcf.limbs': the touch sensors {touch} are "
                              "not consecutive in sensordata in limb order (the layout needs "
                              "them so); allowed: sensors declared in that order, with no other "
                              "sensor between them")
    return Layout(tuple(Limb(x.name, x.joints, x.muscles, x.touch) for x in limbs))


def spec(mjcf: MjcfBody, case: Case) -> mujoco.MjSpec:
    """The case's model as an ``MjSpec``: the file, plus the case's load if it has one."""
    s = load_spec(mjcf)
    if case.load_kg is not None:
        if mjcf.load is None:
            raise ConfigError(f"config key 'cases.{case.name}.load_kg': body.mjcf.load is "
                              "null; allowed: a load_kg only with body.mjcf.load set")
        parent = s.body(mjcf.load.body)
        if parent is None:
            raise ConfigError(f"config key 'body.mjcf.load.body': {mjcf.load.body!r} is not a "
                              f"body of the model; allowed: {[b.name for b in s.bodies]}")
        load = parent.add_body(name=LOAD_BODY, pos=list(mjcf.load.pos))
        load.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[mjcf.load.radius, 0.0, 0.0],
                      mass=float(case.load_kg), contype=0, conaffinity=0,
                      rgba=[0.8, 0.3, 0.2, 1.0])
    return s


def _compile(s: mujoco.MjSpec, mjcf: MjcfBody, what: str) -> mujoco.MjModel:
    try:
        return s.compile()
    except Exception as err:  # MuJoCo's compiler errors are plain ValueErrors
        raise ConfigError(f"config key 'body.mjcf.model': MuJoCo cannot compile "
                          f"{mjcf.model!r}{what}: {err}") from None


@functools.lru_cache(maxsize=32)
def compile_case(mjcf: MjcfBody, case: Case) -> dict[str, Any]:
    """The keyword arguments of ``g2p.body.model.Body`` for one case of an MJCF body (cached).

    ``Body(**compile_case(mjcf, case))``. The root is the model's own (``free_root=False``):
    ``qpos_start``/``qvel_start`` are the first controlled joint's addresses, ``touch_start``
    the first touch sensor's in ``sensordata`` (0 without touch), ``mass_kg`` the whole
    model's mass, load included. Callers must not mutate the returned model.
    """
    _check_case(mjcf, case)
    model = _compile(spec(mjcf, case), mjcf, f" for case {case.name!r}")
    lay = layout(mjcf, model)
    first = model.joint(lay.joint_names[0]).id
    touch = lay.limbs[0].touch
    return {"case": case.name, "model": model, "qpos_start": int(model.jnt_qposadr[first]),
            "qvel_start": int(model.jnt_dofadr[first]),
            "mass_kg": float(model.body_subtreemass[0]), "layout": lay,
            "touch_start": 0 if touch is None else int(model.sensor_adr[model.sensor(touch).id]),
            "free_root": False}


def model_digest(mjcf: MjcfBody) -> str:
    """A short hash of the compiled model (MuJoCo's binary model: every number of the file, its
    includes and its meshes as the dynamics see them). The pipeline passes it to every job that
    simulates the body, so a changed model file (a new release of the package it comes from)
    reruns them; the config alone names the file, not its content."""
    import hashlib

    model = _compile(load_spec(mjcf), mjcf, "")
    buf = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()[:16]


@functools.lru_cache(maxsize=8)
def model_layout(mjcf: MjcfBody) -> Layout:
    """The layout of an MJCF body, from its model as the file gives it (no case's load)."""
    return layout(mjcf, _compile(load_spec(mjcf), mjcf, ""))


def _check_case(mjcf: MjcfBody | None, case: Case) -> None:
    """A case an MJCF body can run (its own base, load by load_kg, no injury, no body change),
    or the quadruped's (no load_kg)."""
    key = f"cases.{case.name}"
    if mjcf is None:
        if case.load_kg is not None:
            raise ConfigError(f"config key '{key}.load_kg': only an MJCF body (body.mjcf) takes "
                              "load_kg; the quadruped's load is load_density")
        return
    if not case.fixed or case.floor or case.load_density is not None:
        raise ConfigError(f"config key '{key}': an MJCF body keeps its own base: fixed true, "
                          "floor false, load by load_kg (load_density null); got fixed "
                          f"{case.fixed}, floor {case.floor}, load_density {case.load_density}")
    if case.injury is not None:
        raise ConfigError(f"config key '{key}.injury': not supported for an MJCF body yet")
    if case.body is not None:  # the quadruped's keys: an MJCF body has none of them
        raise ConfigError(f"config key '{key}.body.{case.body.names()[0]}': not supported for "
                          "an MJCF body (a case's body change is the parametric quadruped's)")


def check(body: BodySettings, cases: Mapping[str, Case], task: Tasks,
          study_cases: Iterable[str],
          configurations: Iterable[Configuration] = ()) -> None:
    """Every check of an MJCF body's config (and the quadruped's MJCF-only keys), once.

    ``study_cases`` are the cases the study runs (its curricula's and the scaling case):
    only they must be cases an MJCF body can run (a preset's unused cases may stay).
    ``configurations`` are the study's: a tactile one needs touch sensors. Raises the first
    error as one ConfigError naming the config key.
    """
    mjcf = body.mjcf
    study_cases = tuple(dict.fromkeys(study_cases))
    if mjcf is None:
        for c in cases.values():
            _check_case(None, c)
        for t in TASK_KEYS:
            if task[t].joints is not None:
                raise ConfigError(f"config key 'task.{t}.joints': only an MJCF body's task "
                                  f"gives boxes by joint; the quadruped's boxes are "
                                  f"task.{t}.thigh_range and task.{t}.shin_range")
        return
    for c in cases.values():
        if c.load_kg is not None and mjcf.load is None:
            raise ConfigError(f"config key 'cases.{c.name}.load_kg': body.mjcf.load is null; "
                              "allowed: a load_kg only with body.mjcf.load set")
    for name in study_cases:
        _check_case(mjcf, cases[name])
    model = _compile(load_spec(mjcf), mjcf, "")
    if mjcf.load is not None and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                                   mjcf.load.body) < 0:
        raise ConfigError(f"config key 'body.mjcf.load.body': {mjcf.load.body!r} is not a "
                          "body of the model; allowed: "
                          f"{_names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)[1:]}")
    lay = layout(mjcf, model)
    sizes = {(len(x.joints), len(x.muscles)) for x in lay.limbs}
    for i, conf in enumerate(configurations):
        if conf.ann in ("multi", "hybrid") and len(sizes) > 1:
            raise ConfigError(f"config key 'study.configurations.{i}': ann {conf.ann!r} trains "
                              "one net per limb, batched, so every limb needs as many joints "
                              f"and as many muscles; the limbs of {mjcf.name!r} have (joints, "
                              f"muscles) {[(len(x.joints), len(x.muscles)) for x in lay.limbs]}"
                              "; allowed: ann single")
        if conf.tactile and not lay.has_touch:
            raise ConfigError(f"config key 'study.configurations.{i}': {conf.name} is tactile "
                              f"but the body {mjcf.name!r} has no touch sensors (body.mjcf.limbs"
                              ".<limb>.touch); allowed: tactile false")
    for t in TASK_KEYS:
        boxes = task[t].joints
        if boxes is None:
            raise ConfigError(f"config key 'task.{t}.joints': an MJCF body must give "
                              f"task.cyclical.joints and task.p2p.joints, a box for every "
                              f"controlled joint {list(lay.joint_names)}")
        for j in boxes:
            if j not in lay.joint_names:
                raise ConfigError(f"config key 'task.{t}.joints.{j}': {j!r} is not a controlled "
                                  f"joint; allowed: {list(lay.joint_names)}")
        for j in lay.joint_names:
            if j not in boxes:
                raise ConfigError(f"config key 'task.{t}.joints': no box for the controlled "
                                  f"joint {j!r}; an MJCF body needs one for every joint "
                                  f"{list(lay.joint_names)}")
            lo, hi = boxes[j].range
            if not lo < hi:
                raise ConfigError(f"config key 'task.{t}.joints.{j}.range': lower bound {lo} "
                                  f"must be below upper {hi}")
            jid = model.joint(j).id
            if model.jnt_limited[jid]:
                jlo, jhi = (float(x) for x in model.jnt_range[jid])
                if lo < jlo or hi > jhi:
                    raise ConfigError(f"config key 'task.{t}.joints.{j}.range': [{lo}, {hi}] "
                                      f"leaves the joint's range in the model, [{jlo:.6g}, "
                                      f"{jhi:.6g}]; allowed: a box inside it")
