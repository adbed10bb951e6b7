"""Names and orderings: a body's layout (limbs, joints, muscles, touch) and its dataset columns.

A body's ``Layout`` fixes the order of every array in the project: its joints, limb by limb,
then its muscles, limb by limb, then one touch reading per limb (or none). The inverse map's
input vector is [q, dq, ddq of every joint, touch of every limb]; a per-limb net (``multi``)
sees its limb's kinematics and outputs its limb's muscles.

The quadruped's layout, ``QUADRUPED``, fixes the leg order RB, RF, LB, LF and the joint order
thigh, shin; each leg has three muscles (indices 0, 1, 2). A body read from an MJCF file gets
its layout from the config (``g2p.body.mjcf``): the model's joint and actuator names.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class Limb:
    """One limb: its joints and muscles (by name, in layout order) and its touch reading.

    Column names are ``q_<joint>`` and ``act_<muscle>``; the touch column is
    ``touch_<limb name>`` (None: the limb senses no touch).
    """

    name: str
    joints: tuple[str, ...]
    muscles: tuple[str, ...]
    touch: str | None = None


@dataclass(frozen=True)
class Layout:
    """The order of every array of a body: joints and muscles limb by limb, touch per limb.

    Either every limb senses touch or none does (the tactile factor needs all of them).
    """

    limbs: tuple[Limb, ...]

    def __post_init__(self) -> None:
        if not self.limbs:
            raise ValueError("a layout needs at least one limb")
        touched = {limb.touch is not None for limb in self.limbs}
        if len(touched) > 1:
            raise ValueError("either every limb has a touch sensor or none has")
        for what in ("joints", "muscles"):
            names = [n for limb in self.limbs for n in getattr(limb, what)]
            if any(not getattr(limb, what) for limb in self.limbs):
                raise ValueError(f"every limb needs at least one of its {what}")
            if len(set(names)) != len(names):
                raise ValueError(f"a name appears twice among the layout's {what}: {names}")

    def to_dict(self) -> dict:
        """Plain lists and strings (checkpoints, JSON metadata); ``from_dict`` reads it back."""
        return {"limbs": [{"name": x.name, "joints": list(x.joints), "muscles": list(x.muscles),
                           "touch": x.touch} for x in self.limbs]}

    @classmethod
    def from_dict(cls, d: dict) -> Layout:
        return cls(tuple(Limb(x["name"], tuple(x["joints"]), tuple(x["muscles"]), x["touch"])
                         for x in d["limbs"]))

    @property
    def n_limbs(self) -> int:
        return len(self.limbs)

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j for limb in self.limbs for j in limb.joints)

    @cached_property
    def muscle_names(self) -> tuple[str, ...]:
        return tuple(m for limb in self.limbs for m in limb.muscles)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_muscles(self) -> int:
        return len(self.muscle_names)

    @property
    def has_touch(self) -> bool:
        return self.limbs[0].touch is not None

    @property
    def n_touch(self) -> int:
        return self.n_limbs if self.has_touch else 0

    @cached_property
    def q_cols(self) -> tuple[str, ...]:
        return tuple(f"q_{n}" for n in self.joint_names)

    @cached_property
    def dq_cols(self) -> tuple[str, ...]:
        return tuple(f"dq_{n}" for n in self.joint_names)

    @cached_property
    def ddq_cols(self) -> tuple[str, ...]:
        return tuple(f"ddq_{n}" for n in self.joint_names)

    @cached_property
    def touch_cols(self) -> tuple[str, ...]:
        return tuple(f"touch_{limb.name}" for limb in self.limbs) if self.has_touch else ()

    @cached_property
    def act_cols(self) -> tuple[str, ...]:
        return tuple(f"act_{n}" for n in self.muscle_names)

    @cached_property
    def trial_cols(self) -> tuple[str, ...]:
        """Columns of every trial and babbling dataset, in this order."""
        return ("time", *self.q_cols, *self.dq_cols, *self.ddq_cols, *self.touch_cols,
                *self.act_cols)

    @cached_property
    def input_cols(self) -> tuple[str, ...]:
        """The inverse map's full input vector: kinematics of all joints, then all touch."""
        return (*self.q_cols, *self.dq_cols, *self.ddq_cols, *self.touch_cols)

    @property
    def n_inputs(self) -> int:
        return len(self.input_cols)

    @property
    def n_kinematic_inputs(self) -> int:
        return 3 * self.n_joints

    def limb_joints(self, limb: int) -> list[int]:
        """Indices into ``joint_names`` of one limb's joints."""
        start = sum(len(x.joints) for x in self.limbs[:limb])
        return list(range(start, start + len(self.limbs[limb].joints)))

    def limb_kinematic_inputs(self, limb: int) -> list[int]:
        """Indices into ``input_cols`` of one limb's q, dq, ddq."""
        j, n = self.limb_joints(limb), self.n_joints
        return [*j, *(n + i for i in j), *(2 * n + i for i in j)]

    def limb_touch_input(self, limb: int) -> int:
        """Index into ``input_cols`` of one limb's touch reading."""
        if not self.has_touch:
            raise ValueError("this body has no touch sensors")
        return self.n_kinematic_inputs + limb

    def limb_muscles(self, limb: int) -> list[int]:
        """Indices into ``act_cols`` of one limb's muscles."""
        start = sum(len(x.muscles) for x in self.limbs[:limb])
        return list(range(start, start + len(self.limbs[limb].muscles)))

    def limb_of_muscle(self, muscle: str) -> int:
        """The index of the limb a muscle belongs to."""
        for i, limb in enumerate(self.limbs):
            if muscle in limb.muscles:
                return i
        raise KeyError(f"no muscle {muscle!r} in the layout; known: {list(self.muscle_names)}")


# --- the quadruped (g2p.body's parametric builder) ------------------------------------------

LEGS: tuple[str, ...] = ("rb", "rf", "lb", "lf")
JOINTS: tuple[str, ...] = ("thigh", "shin")
MUSCLES_PER_LEG = 3
N_LEGS = len(LEGS)

#: The quadruped: four legs (RB, RF, LB, LF), each thigh and shin, three muscles, one foot.
QUADRUPED = Layout(tuple(
    Limb(leg, tuple(f"{leg}_{j}" for j in JOINTS),
         tuple(f"{leg}_{i}" for i in range(MUSCLES_PER_LEG)), leg) for leg in LEGS))
