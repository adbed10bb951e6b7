"""The study's settings as frozen, typed objects: the config parsed once, at the job's edge.

``g2p.config`` validates the raw YAML (schema + cross-references); this module turns the
validated dict into dataclasses that mirror it key for key, so ``settings.body.leg.thigh_range``
is the config's ``body.leg.thigh_range`` as a tuple of floats. Everything below the pipeline's
jobs takes these objects (and the compiled ``Body``), never the raw dict.

A pipeline job gets only the config sections it depends on (its rule's ``params``, so that a
changed number reruns exactly its dependants). Parsing such a subset leaves the other sections
as ``MISSING``: reading one raises an error naming it, so a job cannot silently depend on a
section its rule does not declare.

Library use: ``g2p.settings.load("config/config.yaml", "my.yaml")``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

from g2p import config
from g2p.config import ConfigError, configuration
from g2p.settings.body import (
    BodyChange,
    BodySettings,
    Case,
    Contact,
    Hip,
    Injury,
    Leg,
    LegChange,
    LimbPose,
    Load,
    MjcfBody,
    MjcfLimb,
    MjcfLoad,
    Muscle,
    MuscleChange,
    Root,
    Torso,
    TouchSite,
    Visual,
    VisualPart,
)
from g2p.settings.render import Camera, Floor, Quality, Render, Videos
from g2p.settings.study import (
    P2P,
    TASKS,
    Ann,
    Audit,
    Babble,
    Ceiling,
    Cyclical,
    DataPolicy,
    Feedback,
    InjuryPlan,
    InjuryStudy,
    JointBox,
    Learn,
    Paper,
    Replication,
    Study,
    Task,
    Tasks,
    injury_plan,
)

#: What ``from g2p.settings import ...`` offers: every section's dataclass and the parsers.
__all__ = [
    "TASKS",
    "Ann",
    "Audit",
    "Babble",
    "BodyChange",
    "BodySettings",
    "Camera",
    "Case",
    "Ceiling",
    "Contact",
    "Cyclical",
    "DataPolicy",
    "Feedback",
    "Floor",
    "Hip",
    "Injury",
    "InjuryPlan",
    "InjuryStudy",
    "JointBox",
    "Learn",
    "Leg",
    "LegChange",
    "LimbPose",
    "Load",
    "MjcfBody",
    "MjcfLimb",
    "MjcfLoad",
    "Muscle",
    "MuscleChange",
    "P2P",
    "Paper",
    "Replication",
    "Quality",
    "Render",
    "Root",
    "Settings",
    "Study",
    "Task",
    "Tasks",
    "Torso",
    "TouchSite",
    "Videos",
    "Visual",
    "VisualPart",
    "from_config",
    "injury_plan",
    "load",
    "repeat_stream",
    "repeats",
    "stage_babbles",
    "stage_key",
    "stage_refinements",
    "validate",
]


class _Missing:
    """A config section this job was not given; any use names it."""

    def __init__(self, section: str) -> None:
        self._section = section

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        raise ConfigError(f"config section {self._section!r} is not among this job's inputs "
                          "(add it to the rule's params)")

    def __getitem__(self, key: object) -> Any:
        return self.__getattr__(str(key))

    def __repr__(self) -> str:
        return f"<missing config section {self._section!r}>"


@dataclass(frozen=True)
class Settings:
    """The whole study config, typed. Sections a job was not given are ``_Missing``."""

    results_root: str
    body: BodySettings
    cases: Mapping[str, Case]
    task: Tasks
    babble: Babble
    ann: Ann
    feedback: Feedback
    learn: Learn
    seeds: tuple[int, ...]
    curricula: Mapping[str, tuple[str, ...]]  # each curriculum's cases, stage by stage
    study: Study
    audit: Audit
    paper: Paper
    injury: InjuryStudy  # optional in the config: absent, it is a missing section
    ceiling: Ceiling  # optional too
    render: Render
    # whether each stage of a curriculum babbles first (read off ``curricula``: False for an
    # unannounced stage, ``{case: weak, babble: false}``); ``stage_babbles`` reads it
    babbling: Mapping[str, tuple[bool, ...]]

    def case(self, name: str) -> Case:
        if name not in self.cases:
            raise ConfigError(f"unknown case {name!r}; allowed: {sorted(self.cases)}")
        return self.cases[name]

    def curriculum(self, name: str) -> tuple[Case, ...]:
        if name not in self.curricula:
            raise ConfigError(f"unknown curriculum {name!r}; allowed: {sorted(self.curricula)}")
        return tuple(self.case(c) for c in self.curricula[name])

    def backward_cases(self, name: str) -> tuple[Case, ...]:
        """The cases a curriculum's backward test covers: its own, each once, in order.

        Not every case of the config: a case no curriculum of the study names (the injured
        bodies in the default config) never enters the study's backward tests.
        """
        return tuple(dict.fromkeys(self.curriculum(name)))


def repeats(cases: Sequence[str]) -> tuple[int, ...]:
    """For each stage of a curriculum, how often its case came before (0 the first time).

    A repeated case (the injury control's floor, floor, floor) is a new stage of the same
    body: its babbling, p2p targets and training shuffles get streams of their own
    (``repeat_stream``), so it gathers new data; a first occurrence keeps the streams it has
    always had.
    """
    seen: dict[str, int] = {}
    out = []
    for c in cases:
        out.append(seen.get(c, 0))
        seen[c] = out[-1] + 1
    return tuple(out)


def repeat_stream(repeat: int) -> tuple[str | int, ...]:
    """The extra random-stream key of a repeated stage (none for a first occurrence)."""
    return () if repeat == 0 else ("repeat", repeat)


def stage_refinements(s: Settings, curriculum: str) -> tuple[int, ...]:
    """The refinements of each stage of ``curriculum``: ``learn.refinements``, except the stages
    from the injury's onset on of the injury curriculum and of its control, which get
    ``injury.refinements`` when the config sets it (``InjuryPlan.refinements_at``).

    Needs settings that hold the config's ``injury`` section if it has one, with its
    ``curricula`` and ``cases`` (a whole config, as ``load`` gives; the workflow's parse): a
    section not given here is taken as a config without an injury study. A learning job's
    subset holds neither, so the workflow hands the job the result (``stage_refinements`` in
    its config subset, ``workflow/rules/common.smk``).
    """
    n = len(s.curriculum(curriculum))
    default = s.learn.refinements
    if isinstance(s.injury, _Missing):
        return (default,) * n
    plan = injury_plan(s.injury, s.curricula, s.cases)
    return tuple(plan.refinements_at(curriculum, k, default) for k in range(n))


def stage_babbles(s: Settings, curriculum: str) -> tuple[bool, ...]:
    """Whether each stage of ``curriculum`` babbles on its case before attempting: True but
    for an unannounced stage (``{case: weak, babble: false}``), which attempts and refines with
    the map the stage before left (docs/methods.md, Unannounced stages)."""
    s.curriculum(curriculum)  # a known name
    return s.babbling[curriculum]


def stage_key(case: str, repeat: int) -> str:
    """Name of a stage's babbling: the case, or ``floor/repeat1`` for its second occurrence."""
    return case if repeat == 0 else f"{case}/repeat{repeat}"


# --- parsing ---------------------------------------------------------------------------------


def _build(tp: Any, value: Any, key: str) -> Any:
    """Convert a validated YAML value to the annotated type (lists become tuples)."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _build(inner, value, key)
    if tp is BodyChange:
        return _body_change(value, key)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"config key {key!r}: expected a mapping, got {value!r}")
        hints = get_type_hints(tp)
        kwargs = {}
        for f in dataclasses.fields(tp):
            if f.name in value:
                kwargs[f.name] = _build(hints[f.name], value[f.name], f"{key}.{f.name}")
            elif f.default is dataclasses.MISSING:
                raise ConfigError(f"config key {key}.{f.name!r} is missing")
        return tp(**kwargs)
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_build(args[0], v, f"{key}.{i}") for i, v in enumerate(value))
        return tuple(_build(a, v, f"{key}.{i}") for i, (a, v) in enumerate(zip(args, value,
                                                                                strict=True)))
    if origin in (Mapping, dict, typing.Mapping):
        _, vt = get_args(tp)
        return types.MappingProxyType({k: _build(vt, v, f"{key}.{k}") for k, v in value.items()})
    if tp is float:
        return float(value)
    if tp is int:
        return int(value)
    if tp is bool:
        return bool(value)
    if tp is str:
        return str(value)
    raise TypeError(f"no parser for {tp!r} (config key {key!r})")


def _body_keys(tp: Any, value: Mapping[str, Any], path: str, key: str
               ) -> list[tuple[str, Any]]:
    """A case's whole-body keys as (dotted key, value typed as ``BodySettings`` types it):
    a mapping under a section (``leg``) merges key by key, any other value replaces."""
    hints = get_type_hints(tp)
    out = []
    for k, v in value.items():
        sub, where = f"{path}.{k}" if path else k, f"{key}.{k}"
        if dataclasses.is_dataclass(hints[k]) and isinstance(v, Mapping):
            out += _body_keys(hints[k], v, sub, where)
        else:
            out.append((sub, _build(hints[k], v, where)))
    return out


def _body_change(value: Mapping[str, Any], key: str) -> BodyChange:
    """A case's ``body``: whole-body keys, and the ``legs`` and ``muscles`` changes."""
    whole = {k: v for k, v in value.items() if k not in ("legs", "muscles")}
    groups = {g: None if value.get(g) is None else types.MappingProxyType(
        {n: _build(tp, c, f"{key}.{g}.{n}") for n, c in value[g].items()})
        for g, tp in (("legs", LegChange), ("muscles", MuscleChange))}
    return BodyChange(keys=tuple(_body_keys(BodySettings, whole, "", key)), **groups)


#: Settings fields read off another config section (the field's name: that section's).
_DERIVED = {"babbling": "curricula"}


def _section(name: str, cfg: Mapping[str, Any]) -> Any:
    value = cfg[_DERIVED.get(name, name)]
    if name == "curricula":
        return types.MappingProxyType({c: tuple(config.curriculum_cases(order))
                                       for c, order in value.items()})
    if name == "babbling":
        return types.MappingProxyType({c: tuple(config.stage_babbles(e) for e in order)
                                       for c, order in value.items()})
    if name == "cases":
        return types.MappingProxyType({c: _build(Case, {**spec, "name": c}, f"cases.{c}")
                                       for c, spec in value.items()})
    if name == "study":
        return Study(curricula=tuple(value["curricula"]), tasks=tuple(value["tasks"]),
                     configurations=tuple(
                         configuration(c, cfg["ann"]["activation"] if "ann" in cfg else "linear",
                                       config.default_data(cfg))
                         for c in value["configurations"]))
    hints = get_type_hints(Settings)
    return _build(hints[name], value, name)


def from_config(cfg: Mapping[str, Any]) -> Settings:
    """Typed settings of a validated config, or of the subset of sections a job was given."""
    kwargs = {f.name: (_section(f.name, cfg) if _DERIVED.get(f.name, f.name) in cfg
                       else _Missing(_DERIVED.get(f.name, f.name)))
              for f in dataclasses.fields(Settings)}
    return Settings(**kwargs)


def load(*paths: str | Path) -> Settings:
    """Load, merge (later files win) and validate config files; return the typed settings."""
    return from_config(validate(config.load(*paths)))


def validate(cfg: dict) -> dict:
    """``config.validate``, then the checks that read the typed settings (the injury study's
    plan); return ``cfg`` unchanged. An MJCF body is checked against its model by
    ``g2p.body.check.validate`` (the workflow's one validation, before any job runs), and
    again when a case of it is compiled."""
    config.validate(cfg)
    if "injury" in cfg:
        s = from_config({k: cfg[k] for k in ("injury", "curricula", "cases")})
        injury_plan(s.injury, s.curricula, s.cases)
    return cfg
