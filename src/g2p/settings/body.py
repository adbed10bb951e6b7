"""The body's settings: its parametric description (``body:``) and its cases (``cases:``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Torso:
    half_size: tuple[float, float, float]
    height: float
    start_clearance: float
    # the torso centre's height at the start of a floor case (None: computed so that the lowest
    # foot starts ``start_clearance`` above the floor)
    start_height: float | None = None


@dataclass(frozen=True)
class Hip:
    x: float
    y: float


@dataclass(frozen=True)
class Load:
    half_size: tuple[float, float, float]
    pos: tuple[float, float, float] | None = None  # centre in the torso frame (None: on top)


@dataclass(frozen=True)
class Root:
    armature: float
    damping: float


@dataclass(frozen=True)
class VisualPart:
    """Head, neck or tail: at ``x`` outward of the torso's ``end``, pitched by ``pitch`` rad."""

    end: str
    x: float
    z: float
    pitch: float
    size: tuple[float, ...]


@dataclass(frozen=True)
class Visual:
    neck: VisualPart
    head: VisualPart
    tail: VisualPart


@dataclass(frozen=True)
class Contact:
    condim: int
    friction: tuple[float, float, float]
    solimp: tuple[float, float, float]
    solref: tuple[float, float]
    collide_visual: bool = False  # head, neck and tail collide with the floor
    collide_wrap: bool = False  # the hip and knee cylinders collide with the floor


@dataclass(frozen=True)
class LimbPose:
    """A limb capsule placed by its centre ``pos`` (x, z in the segment's frame), its pitch
    (rotation about the y axis, rad) and its half-length, instead of hinge-to-end."""

    pos: tuple[float, float]
    pitch: float
    half_length: float


@dataclass(frozen=True)
class TouchSite:
    """The touch sensor's site placed by its own centre (x, z in the shin frame) and pitch."""

    pos: tuple[float, float]
    pitch: float


@dataclass(frozen=True)
class Leg:
    thigh_range: tuple[float, float]
    shin_range: tuple[float, float]
    thigh_damping: float
    shin_damping: float
    thigh_stiffness: float
    shin_stiffness: float
    thigh_springref: float
    shin_springref: float
    armature: float
    solimplimit: tuple[float, float, float]
    solreflimit: tuple[float, float]
    tendon_stiffness: float
    limb_radius: float
    wrap_radius: float
    wrap_half_length: float
    knee: tuple[float, float]
    foot: tuple[float, float]
    touch_size: tuple[float, float]
    torso_sites: tuple[tuple[float, float], ...]
    thigh_sidesites: tuple[tuple[float, float], ...]
    thigh_sites: tuple[tuple[float, float], ...]
    shin_sidesites: tuple[tuple[float, float], ...]
    shin_sites: tuple[tuple[float, float], ...]
    tendon_paths: tuple[tuple[str, ...], ...]
    thigh_limb: LimbPose | None = None  # None: the capsule runs from the hip to the knee
    shin_limb: LimbPose | None = None  # None: from the knee to the foot
    touch_site: TouchSite | None = None  # None: at the foot, along the knee-to-foot line


@dataclass(frozen=True)
class Muscle:
    force: float
    gear: float
    operating_range: tuple[float, float]
    timeconst: tuple[float, float]
    vmax: float
    lengthrange_grid: int
    # how each muscle's length range is found: "sweep" (a grid over the joint ranges) or
    # "compiler" (MuJoCo's own length-range computation when it compiles the model)
    lengthrange: str = "sweep"


@dataclass(frozen=True)
class MjcfLimb:
    """One limb of an MJCF body: the model's joints and actuators it holds, its touch sensor."""

    joints: tuple[str, ...]  # joint names of the model
    muscles: tuple[str, ...]  # actuator names of the model
    touch: str | None = None  # a touch sensor's name in the model (None: none)


@dataclass(frozen=True)
class MjcfLoad:
    """Where an MJCF body's case load (``cases.<c>.load_kg``) hangs: a point-like mass."""

    body: str  # the model body the load hangs on
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)  # in that body's frame, m
    radius: float = 0.01  # the load's sphere (visual only: it collides with nothing)


@dataclass(frozen=True)
class MjcfBody:
    """A body read from an MJCF file (``body.mjcf``, ``g2p.body.mjcf``) instead of the quadruped.

    ``model`` is a path, or ``"<installed package>:<path inside it>"`` such as
    ``"myo_sim:models/legacy/finger/myofinger_v0.xml"``. Hashable (cases are cached): the
    ``limbs`` mapping hashes by its items.
    """

    model: str
    name: str  # the body's name: the one limb's name when `limbs` is None, in titles
    # the controlled joints (None: every hinge and slide joint of the model, in model order);
    # with `limbs` given, None or the limbs' joints in order
    joints: tuple[str, ...] | None = None
    # the muscles (None: every actuator of the model, which must all be muscles); with
    # `limbs` given, None or the limbs' muscles in order
    muscles: tuple[str, ...] | None = None
    limbs: Mapping[str, MjcfLimb] | None = None  # None: one limb `name`, all joints and muscles
    load: MjcfLoad | None = None  # None: no case may set load_kg

    def __hash__(self) -> int:
        limbs = None if self.limbs is None else tuple(self.limbs.items())
        return hash((self.model, self.name, self.joints, self.muscles, limbs, self.load))


@dataclass(frozen=True)
class BodySettings:
    """The parametric description every case is built from (hashable: cases are cached)."""

    timestep: float
    gravity: float
    integrator: str
    density: float
    visual_density: float
    torso: Torso
    hip: Hip
    load: Load
    root: Root
    visual: Visual
    contact: Contact
    leg: Leg
    muscle: Muscle
    mjcf: MjcfBody | None = None  # None: the parametric quadruped above; set: g2p.body.mjcf's body


@dataclass(frozen=True)
class Injury:
    """One injured muscle: ``fraction`` of its healthy force is left (0: the tendon is cut).

    ``leg`` is a layout leg name, ``muscle`` the muscle's index within that leg (from 0), so
    ``{leg: rb, muscle: 1}`` is the muscle behind ``act_rb_1``.
    """

    leg: str
    muscle: int
    fraction: float

    @property
    def cut(self) -> bool:
        return self.fraction == 0.0


@dataclass(frozen=True)
class LegChange:
    """One leg's own numbers in a case (``cases.<c>.body.legs.<leg>``; None: the body's).

    ``thigh_density``/``shin_density`` set the density of that segment's geoms (its limb
    capsule and wrapping cylinder), so its mass and inertia, not its shape.
    """

    thigh_damping: float | None = None
    shin_damping: float | None = None
    thigh_stiffness: float | None = None
    shin_stiffness: float | None = None
    thigh_springref: float | None = None
    shin_springref: float | None = None
    armature: float | None = None
    tendon_stiffness: float | None = None  # the leg's three tendons
    thigh_density: float | None = None
    shin_density: float | None = None


@dataclass(frozen=True)
class MuscleChange:
    """One muscle's own numbers in a case (``cases.<c>.body.muscles.<leg>_<k>``)."""

    force_scale: float | None = None  # times body.muscle.force (active and passive alike)
    tendon_stiffness: float | None = None  # its tendon's (None: the leg's)


@dataclass(frozen=True)
class BodyChange:
    """What a case changes of the body (``cases.<c>.body``): whole-body keys deep-merged into
    the config's ``body:`` (``keys``: dotted key and its typed value), and per-leg and
    per-muscle numbers. Hashable (cases are cached): the mappings hash by their items."""

    keys: tuple[tuple[str, Any], ...] = ()
    legs: Mapping[str, LegChange] | None = None
    muscles: Mapping[str, MuscleChange] | None = None  # by "<leg>_<index in the leg>"

    def __hash__(self) -> int:
        legs = None if self.legs is None else tuple(self.legs.items())
        muscles = None if self.muscles is None else tuple(self.muscles.items())
        return hash((self.keys, legs, muscles))

    def names(self) -> tuple[str, ...]:
        """Every key it sets, dotted from the case's ``body`` (for messages)."""
        out = [k for k, _ in self.keys]
        for group, changes in (("legs", self.legs), ("muscles", self.muscles)):
            for name, change in (changes or {}).items():
                out += [f"{group}.{name}.{f.name}" for f in dataclasses.fields(change)
                        if getattr(change, f.name) is not None]
        return tuple(out)


def _replace_at(obj: Any, path: list[str], value: Any) -> Any:
    if not path:
        return value
    head, *rest = path
    return dataclasses.replace(obj, **{head: _replace_at(getattr(obj, head), rest, value)})


def changed_body(body: BodySettings, change: BodyChange | None) -> BodySettings:
    """``body`` with a case's whole-body keys set (its per-leg and per-muscle numbers are the
    builder's to apply); ``body`` itself when the case changes none."""
    for key, value in () if change is None else change.keys:
        body = _replace_at(body, key.split("."), value)
    return body


@dataclass(frozen=True)
class Case:
    """One environment: what a case can set (a new case is a config entry, not code)."""

    name: str
    fixed: bool
    floor: bool
    load_density: float | None
    injury: Injury | None = None
    load_kg: float | None = None  # an MJCF body's load: this mass on body.mjcf.load.body
    body: BodyChange | None = None  # None: the config's body as it is


