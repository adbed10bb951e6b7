"""Rendering recorded trials: the OpenGL context, the render model, recordings, replay.

A replay never steps the physics: each frame sets ``MjData.qpos`` to the recorded state
nearest ``i / fps`` s and runs only MuJoCo's position stage (``mj_fwdPosition``: kinematics,
tendon paths, the tracking camera and light), then draws it. The model drawn is the case's own
MJCF (``body.case_mjcf``, exactly what the simulation compiled) plus render-only elements: a
camera that tracks the torso at the same offset in every case, a light that follows it, a
checker floor (a visual-only plane in the air case, whose root is fixed) and the render
settings. None of them enters the dynamics (a test steps both models and compares bitwise).
"""


from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io
from g2p.body.trial import QPOS_META_KEY, frame_qpos
from g2p.names import LEGS, Layout, Limb
from g2p.settings import Render, Settings

#: Debian packages each ``MUJOCO_GL`` backend needs (``egl`` is the default here).
GL_PACKAGES = {
    "egl": "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1",
    "osmesa": "libosmesa6",
    "glfw": "libglfw3 libgl1 (and an X display)",
}


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be made: names the backend, its packages and the choices."""


class ReplayError(ValueError):
    """A trial file cannot be replayed (no generalized positions, or no such trial)."""


# --- OpenGL -------------------------------------------------------------------------------------

def gl_backend() -> str:
    """The ``MUJOCO_GL`` backend: the environment's, else ``egl`` (headless, no display)."""
    return os.environ.get("MUJOCO_GL", "").strip().lower() or "egl"


def _gl_help(backend: str, err: object) -> str:
    choices = "; ".join(f"MUJOCO_GL={b}: Debian packages {p}" for b, p in GL_PACKAGES.items())
    return (f"rendering needs OpenGL, and MUJOCO_GL={backend} could not make a context ({err}). "
            f"Install the packages of a backend and select it: {choices} "
            "(for example `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1`; "
            "software rendering with Mesa's llvmpipe needs no GPU)")


def gl_context(width: int, height: int):
    """An offscreen OpenGL context of the chosen backend, made current.

    The backend is chosen here rather than by ``import mujoco`` (which reads ``MUJOCO_GL``
    once and defaults to a windowed one), so a process that imported MuJoCo first still
    renders headless.
    """
    backend = gl_backend()
    # Mesa's software renderer would start a thread per core; a job declares one core
    os.environ.setdefault("LP_NUM_THREADS", "1")
    try:
        if backend == "egl":
            os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            from mujoco.osmesa import GLContext
        elif backend == "glfw":
            from mujoco.glfw import GLContext
        else:
            raise RenderUnavailable(_gl_help(backend, f"unknown backend; allowed: "
                                             f"{sorted(GL_PACKAGES)}"))
        ctx = GLContext(width, height)
        ctx.make_current()
    except RenderUnavailable:
        raise
    except Exception as e:  # ImportError, OSError from ctypes, the backend's own errors
        raise RenderUnavailable(_gl_help(backend, e)) from e
    return ctx


def check_gl() -> None:
    """Raise ``RenderUnavailable`` (with what to install) unless a context can be made."""
    gl_context(16, 16).free()


# --- the render model ---------------------------------------------------------------------------

def _set(el: ET.Element, **attrs) -> ET.Element:
    for k, v in attrs.items():
        el.set(k, v if isinstance(v, str) else " ".join(f"{float(x):.6g}" for x in np.ravel(v)))
    return el


def camera_axes(r: Render) -> tuple[np.ndarray, np.ndarray]:
    """Camera position relative to the torso and its ``xyaxes`` (looking at ``lookat``)."""
    c = r.camera
    az, el = math.radians(c.azimuth_deg), math.radians(c.elevation_deg)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    pos = np.asarray(c.lookat) - c.distance * forward
    return pos, np.concatenate([right, up])


def render_mjcf(mjcf: str, r: Render) -> str:
    """The case's MJCF with the render-only elements added (nothing of the dynamics)."""
    root = ET.fromstring(mjcf)
    vis = ET.SubElement(root, "visual")
    _set(ET.SubElement(vis, "global"), offwidth=str(r.width), offheight=str(r.height))
    q = r.quality
    _set(ET.SubElement(vis, "quality"), shadowsize=str(q.shadowsize),
         offsamples=str(q.offsamples), numslices=str(q.numslices), numstacks=str(q.numstacks))
    _set(ET.SubElement(vis, "headlight"), ambient=[0.3] * 3, diffuse=[0.4] * 3,
         specular=[0.05] * 3)
    asset = ET.SubElement(root, "asset")
    _set(ET.SubElement(asset, "texture"), name="render_checker", type="2d", builtin="checker",
         width="256", height="256", rgb1=r.floor.rgb1, rgb2=r.floor.rgb2)
    # texuniform: texrepeat counts repetitions per metre; one repetition holds 2 x 2 squares
    _set(ET.SubElement(asset, "material"), name="render_floor", texture="render_checker",
         texuniform="true", texrepeat=[1 / (2 * r.floor.square)] * 2, reflectance="0")
    _set(ET.SubElement(asset, "texture"), name="render_sky", type="skybox", builtin="gradient",
         width="64", height="64", rgb1=[0.75, 0.82, 0.9], rgb2=[0.3, 0.35, 0.45])
    world = root.find("worldbody")
    floor = world.find("geom[@name='floor']")
    if floor is None:  # the air case: a floor to see, which nothing touches
        floor = _set(ET.SubElement(world, "geom"), name="render_floor", type="plane",
                     size="40 40 40", contype="0", conaffinity="0")
    _set(floor, material="render_floor", rgba="1 1 1 1")  # the texture's own colours
    for light in world.findall("light"):  # one shadow (the following light's) costs enough
        light.set("castshadow", "false")
    torso = world.find("body[@name='torso']")
    pos, xyaxes = camera_axes(r)
    _set(ET.SubElement(torso, "camera"), name="render_track", mode="track", pos=pos,
         xyaxes=xyaxes, fovy="45")
    _set(ET.SubElement(torso, "light"), name="render_follow", mode="trackcom",
         pos=[0, 0, r.light_height], dir="0 0 -1", diffuse=[0.6] * 3, specular=[0.2] * 3,
         castshadow="true" if q.shadows else "false")
    return ET.tostring(root, encoding="unicode")


def render_model(settings: Settings, case: str):
    """The compiled render model of ``case`` (a ``mujoco.MjModel``): the quadruped's (its
    camera tracks the torso, the pairs plot one leg); a body from an MJCF file has none yet."""
    import mujoco

    from g2p.body.quadruped import case_mjcf
    from g2p.config import ConfigError

    if settings.body.mjcf is not None:
        raise ConfigError("config key 'body.mjcf': videos are rendered for the quadruped only "
                          "(a tracking camera on its torso, one leg's plot); a body from an "
                          "MJCF file has its tables, figures and report but no videos yet")

    return mujoco.MjModel.from_xml_string(render_mjcf(case_mjcf(settings.body,
                                                                settings.case(case)),
                                                      settings.render))


# --- recordings -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Recording:
    """One trial to replay: its case, times, generalized positions, leg angles, labels."""

    path: str
    case: str
    stage: int
    refinement: int
    time: np.ndarray  # (T,)
    qpos: np.ndarray  # (T, nq)
    q: np.ndarray  # (T, 8) actual leg angles
    qdes: np.ndarray | None  # (T, 8) desired, where recorded

    @property
    def what(self) -> str:
        """The trial in words: ``backward test`` or ``refinement 3``."""
        if self.stage < 0:
            return "backward test"
        return "after babbling, before refining" if self.refinement == 0 else (
            f"attempt {self.refinement}")

    def rmse_deg(self, error_window: float) -> float | None:
        """The study's error (RMSE over 8 joints, last ``error_window``), degrees."""
        if self.qdes is None:
            return None
        from g2p.learning.metrics import rmse

        return math.degrees(rmse(self.qdes, self.q, error_window))


def _q_cols(df: pl.DataFrame) -> list[str]:
    """The record's controlled joint angles ``q_*`` (its layout's order)."""
    return [c for c in df.columns if c.startswith("q_")]


def _layout_of(df: pl.DataFrame) -> Layout:
    """A one-limb layout naming the record's controlled joints (all ``frame_qpos`` needs)."""
    return Layout((Limb("record", tuple(c[2:] for c in _q_cols(df)), ("-",)),))


def _qpos(sel: pl.DataFrame, meta: dict, case: str, path: str) -> np.ndarray:
    """The recorded generalized positions of ``case``, rebuilt from ``q_*`` and the root's
    ``qpos_*`` in the order the file's ``qpos_joints`` names."""
    names = (meta.get(QPOS_META_KEY) or {}).get(case)
    if names is None:
        raise ReplayError(f"trial file {path} names no generalized positions for case {case!r} "
                          f"(metadata {QPOS_META_KEY!r}): it cannot be replayed. It was written "
                          "before the records held them; rerun the job that made it")
    try:
        qpos = frame_qpos(sel, names, _layout_of(sel))
    except KeyError as e:
        raise ReplayError(f"trial file {path}, case {case!r}: {e.args[0]}: it cannot be "
                          "replayed (written in an older record format?); rerun the job that "
                          "made it") from None
    if not np.isfinite(qpos).all():
        raise ReplayError(f"trial file {path}: case {case!r} has missing or non-finite "
                          "generalized positions")
    return qpos


def load_recording(path: str | Path, case: str, stage: int | None = None,
                   refinement: int | None = None) -> Recording:
    """The trial of ``case`` in a trials file (``stage`` / ``refinement`` pick an attempt).

    A backward-test file holds one trial per case; an attempts file one per refinement, so
    there ``refinement`` is needed (``-1`` picks the last). Errors name the file and what it
    holds.
    """
    path = str(path)
    df = io.read_parquet(path)
    meta = io.read_meta(path)
    has = {c for c in ("case", "stage", "refinement") if c in df.columns}
    sel = df.filter(pl.col("case") == case) if "case" in has else df
    if "stage" in has and stage is not None:
        sel = sel.filter(pl.col("stage") == stage)
    if "refinement" in has and refinement is not None:
        if refinement == -1 and len(sel) and sel["refinement"].max() >= 0:
            refinement = int(sel["refinement"].max())
        sel = sel.filter(pl.col("refinement") == refinement)
    keys = [c for c in ("stage", "refinement") if c in has]
    if keys and len(sel) and sel.select(keys).unique().height > 1:
        found = sel.select(keys).unique().sort(keys).rows()
        raise ReplayError(f"trial file {path} holds several trials of case {case!r} "
                          f"({', '.join(keys)}: {found}); name one with --stage / --refinement")
    if not len(sel):
        found = (df.select(sorted(has)).unique().sort(sorted(has)).rows() if has else [])
        raise ReplayError(f"trial file {path} has no trial of case {case!r} with stage "
                          f"{stage}, refinement {refinement}; it holds {sorted(has)}: {found}")
    qpos = _qpos(sel, meta, case, path)
    q_cols = _q_cols(sel)
    qdes_cols = [f"qdes_{c[2:]}" for c in q_cols]
    qdes = (sel.select(qdes_cols).to_numpy().astype(np.float64)
            if all(c in sel.columns for c in qdes_cols) else None)
    return Recording(path=path, case=case,
                     stage=int(sel["stage"][0]) if "stage" in has else -1,
                     refinement=int(sel["refinement"][0]) if "refinement" in has else -1,
                     time=sel["time"].to_numpy().astype(np.float64), qpos=qpos,
                     q=sel.select(q_cols).to_numpy().astype(np.float64), qdes=qdes)


# --- replay ---------------------------------------------------------------------------------------

def frame_rows(time: np.ndarray, fps: float) -> np.ndarray:
    """Row of the recorded state nearest ``i / fps`` s for every frame ``i`` of the trial."""
    n = int(math.floor(time[-1] * fps + 1e-9)) + 1
    t = np.arange(n) / fps
    hi = np.clip(np.searchsorted(time, t), 1, len(time) - 1)
    lo = hi - 1
    return np.where(np.abs(time[lo] - t) <= np.abs(time[hi] - t), lo, hi) if len(time) > 1 \
        else np.zeros(n, dtype=int)


def pose(model, data, qpos: np.ndarray) -> None:
    """Put the model in a recorded posture: positions only, the physics is not stepped."""
    import mujoco

    if qpos.shape != (model.nq,):
        raise ReplayError(f"a recorded posture has {qpos.shape[-1]} coordinates, the model "
                          f"{model.nq}: the file is of another case or body")
    data.qpos[:] = qpos
    mujoco.mj_fwdPosition(model, data)


def foot_positions(model, qpos: np.ndarray) -> np.ndarray:
    """(T, 4, 3) world positions of the feet (touch sites) of postures (T, nq)."""
    import mujoco

    d = mujoco.MjData(model)
    ids = [model.site(f"{leg}_foot").id for leg in LEGS]
    out = np.empty((len(qpos), len(ids), 3))
    for t, row in enumerate(qpos):
        pose(model, d, row)
        out[t] = d.site_xpos[ids]
    return out


class Renderer:
    """Offscreen pictures of a render model through its tracking camera."""

    def __init__(self, model, r: Render) -> None:
        import mujoco

        self.model, self.r = model, r
        self._ctx = gl_context(r.width, r.height)
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = model.camera("render_track").id
        self._opt = mujoco.MjvOption()
        self._opt.sitegroup[:] = 0  # tendon attachment points would clutter the picture
        self._pert = mujoco.MjvPerturb()
        self._view = mujoco.MjrRect(0, 0, r.width, r.height)
        self._rgb = np.empty((r.height, r.width, 3), dtype=np.uint8)

    def render(self, data) -> np.ndarray:
        """(height, width, 3) uint8 picture of ``data``'s posture (call ``pose`` first)."""
        import mujoco

        mujoco.mjv_updateScene(self.model, data, self._opt, self._pert, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.r.quality.shadows
        mujoco.mjr_render(self._view, self._scene, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._view, self._con)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        self._con.free()
        self._ctx.free()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def replay_frames(model, r: Render, rec: Recording) -> Iterator[np.ndarray]:
    """The trial's pictures at ``r.fps``, each the recorded state nearest its time."""
    import mujoco

    d = mujoco.MjData(model)
    with Renderer(model, r) as ren:
        for row in frame_rows(rec.time, r.fps):
            pose(model, d, rec.qpos[row])
            yield ren.render(d)


