"""Loading and validating the study configuration; configuration names; seeded streams.

The JSON schema (``schemas/config.schema.yaml``) checks every key and type; ``validate`` adds
the cross-references a schema cannot express (a curriculum naming an unknown case, ``hybrid``
without touch, an empty range). Errors name the offending key and the allowed values, and are
raised before any simulation starts.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

SCHEMA_PATH = Path(__file__).with_name("schemas") / "config.schema.yaml"
ANNS: tuple[str, ...] = ("single", "multi", "hybrid")
#: The inverse map's hidden-layer activations (``ann.activation``): ``linear`` (the paper's; the
#: whole net is then affine) or a saturating nonlinearity.
ACTIVATIONS: tuple[str, ...] = ("linear", "tanh", "logistic")
#: The data policies (``learn.data``, a configuration's ``data``): which rows a retraining reads.
#: ``keep_all`` (the paper's: every row so far), ``window`` (the newest rows), ``decay`` (every
#: row, weighted by its age); docs/methods.md, Data policies.
DATA_POLICIES: tuple[str, ...] = ("keep_all", "window", "decay")
#: Each policy's parameter under ``learn.data`` (keep_all has none).
POLICY_PARAMETER: dict[str, str] = {"window": "window_rows", "decay": "half_life_rows"}


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


def error_line(err: BaseException) -> str:
    """The one line a user sees for a bad config or a missing file: the workflow's and every
    ``g2p`` command's edge print it instead of a traceback. The message names the key or the
    file (``config error: key 'babble.duration_s': value 'abc' is not allowed; ...``)."""
    if isinstance(err, FileNotFoundError) and err.filename is not None:
        return f"error: no such file: {str(err.filename)!r}"
    text = " ".join(str(err).split())
    if not isinstance(err, ConfigError):
        return f"error: {text}"
    return f"config error: {text.removeprefix('config ')}"


def check_ann(ann: str, tactile: bool) -> None:
    """The one check of an ANN structure: a known name; ``hybrid`` needs the feet's touch."""
    if ann not in ANNS:
        raise ConfigError(f"unknown ann {ann!r}; allowed: {list(ANNS)}")
    if ann == "hybrid" and not tactile:
        raise ConfigError("ann 'hybrid' needs tactile input (tactile: true)")


def check_activation(activation: str) -> None:
    """The one check of ``ann.activation``: a known name."""
    if activation not in ACTIVATIONS:
        raise ConfigError(f"config key 'ann.activation': unknown activation {activation!r}; "
                          f"allowed: {list(ACTIVATIONS)}")


def check_data_policy(policy: str, window_rows: int | None = None,
                      half_life_rows: float | None = None) -> None:
    """The one check of a data policy: a known name, and the parameter it needs, in range."""
    if policy not in DATA_POLICIES:
        raise ConfigError(f"config key 'learn.data.policy': unknown data policy {policy!r}; "
                          f"allowed: {list(DATA_POLICIES)}")
    given = {"window_rows": window_rows, "half_life_rows": half_life_rows}
    for key, value in given.items():
        if value is not None and not (isinstance(value, int | float) and math.isfinite(value)
                                      and value > 0):
            raise ConfigError(f"config key 'learn.data.{key}': value {value!r} is not "
                              "allowed; allowed: a positive number")
    key = POLICY_PARAMETER.get(policy)
    if key is not None and given[key] is None:
        raise ConfigError(f"config key 'learn.data.{key}' is missing; data policy {policy!r} "
                          "needs it")


def check_batch_block(batch_size: int, batch_block: int) -> None:
    """The one check of ``ann.batch_block``: the blocks must tile a minibatch exactly."""
    if batch_block < 1 or batch_size % batch_block:
        raise ConfigError(f"batch_block {batch_block!r} is not a positive divisor of "
                          f"batch_size {batch_size}; allowed: a divisor of it")


def stage_case(entry: str | dict) -> str:
    """The case of one curriculum entry: a case's name, or ``{case: weak, babble: false}``."""
    return entry if isinstance(entry, str) else entry["case"]


def stage_babbles(entry: str | dict) -> bool:
    """Whether one curriculum entry babbles on its case before attempting: a plain name does
    (the paper's); ``{case: ..., babble: false}`` is an unannounced body change, attempted with
    the map carried over."""
    return isinstance(entry, str) or bool(entry.get("babble", True))


def curriculum_cases(order: list) -> list[str]:
    """The cases of a curriculum's entries (``curricula.<name>``), stage by stage."""
    return [stage_case(e) for e in order]


@dataclass(frozen=True)
class Configuration:
    """One level of each factor: position-error feedback, tactile input, ANN structure, the
    map's form (``activation``: ``linear``, the paper's affine map, or a nonlinear one) and
    the data policy (``data``: ``keep_all``, the paper's, or one that forgets old rows)."""

    feedback: bool
    tactile: bool
    ann: str
    activation: str = "linear"
    data: str = "keep_all"

    def __post_init__(self) -> None:
        check_ann(self.ann, self.tactile)
        check_activation(self.activation)
        if self.data not in DATA_POLICIES:
            raise ConfigError(f"unknown data policy {self.data!r}; allowed: "
                              f"{list(DATA_POLICIES)}")

    @property
    def linear(self) -> bool:
        return self.activation == "linear"

    @property
    def name(self) -> str:
        """Readable, path-safe name, for example ``fb1-tac1-multi``; a nonlinear map's ends in
        its activation (``fb1-tac1-multi-tanh``), then a policy other than ``keep_all`` in its
        name (``fb1-tac1-multi-window``), so the paper's configurations keep their names."""
        name = f"fb{int(self.feedback)}-tac{int(self.tactile)}-{self.ann}"
        if not self.linear:
            name = f"{name}-{self.activation}"
        return name if self.data == "keep_all" else f"{name}-{self.data}"

    @classmethod
    def parse(cls, name: str) -> Configuration:
        parts = name.split("-")
        fb, tac, ann, *rest = parts + [""] * (3 - len(parts))
        act = rest.pop(0) if rest and rest[0] in ACTIVATIONS[1:] else "linear"
        data = rest.pop(0) if rest and rest[0] in DATA_POLICIES[1:] else "keep_all"
        if len(parts) < 3 or rest or fb not in ("fb0", "fb1") or tac not in ("tac0", "tac1"):
            raise ConfigError(f"bad configuration name {name!r}; expected fb{{0,1}}-tac{{0,1}}-"
                              f"{{{','.join(ANNS)}}}[-{{{','.join(ACTIVATIONS[1:])}}}]"
                              f"[-{{{','.join(DATA_POLICIES[1:])}}}], for example "
                              "fb1-tac1-multi, fb1-tac1-multi-tanh or fb1-tac1-multi-window")
        return cls(feedback=fb == "fb1", tactile=tac == "tac1", ann=ann, activation=act,
                   data=data)

    def as_dict(self) -> dict:
        """The run's labels: a nonlinear map's carry its ``activation``, a policy other than
        ``keep_all`` its ``data`` (the paper's rows have neither column;
        ``stats.stack_runs`` fills them)."""
        labels: dict = {"feedback": self.feedback, "tactile": self.tactile, "ann": self.ann}
        if not self.linear:
            labels["activation"] = self.activation
        if self.data != "keep_all":
            labels["data"] = self.data
        return labels


def load_schema() -> dict:
    return yaml.safe_load(SCHEMA_PATH.read_text())


def _path(err) -> str:  # a jsonschema.ValidationError
    return ".".join(str(p) for p in err.absolute_path) or "<top level>"


def _short(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _allowed(e) -> str:
    """What the schema allows where ``e`` (a jsonschema.ValidationError) failed, in words."""
    v, arg = e.validator, e.validator_value
    if v == "enum":
        return f"one of {arg}"
    if v == "type":
        return f"a value of type {arg}"
    if v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        word = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">",
                "exclusiveMaximum": "<"}[v]
        return f"a number {word} {arg}"
    if v in ("minItems", "maxItems"):
        return f"a list with {'at least' if v == 'minItems' else 'at most'} {arg} items"
    if v == "additionalProperties":
        keys = sorted(e.schema.get("properties", {}))
        return f"the keys {keys}" if keys else "names matching " + ", ".join(
            e.schema.get("patternProperties", {}))
    if v == "required":
        return f"the keys {arg}"
    if v == "pattern":
        return f"a string matching {arg}"
    if v == "uniqueItems":
        return "a list without repeats"
    if v == "oneOf":
        return "one of the documented forms (see config/config.yaml)"
    return _short(e.message, 80)


#: A number in exponent notation that YAML 1.1 (PyYAML, Snakemake) reads as a string: its
#: floats need a dot in the mantissa and a sign in the exponent (``1.0e-3``, ``1.0e+3``).
_EXPONENT = re.compile(r"([-+]?)(\d+)(?:\.(\d*))?[eE]([-+]?)(\d+)")


def _yaml_float_hint(value: object) -> str:
    """For a string such as ``'1e-3'`` where a number belongs, how to write it so that YAML
    reads a number (``1.0e-3``); empty for any other value."""
    m = _EXPONENT.fullmatch(value) if isinstance(value, str) else None
    if m is None:
        return ""
    sign, whole, frac, esign, exp = m.groups()
    fixed = f"{sign}{whole}.{frac or '0'}e{esign or '+'}{exp}"
    return (f" (YAML reads {value} as a string, not a number: write {fixed}, with a dot and a "
            "signed exponent)")


def _not_finite(value: object, path: str = "") -> str | None:
    """The key of the first NaN or infinite number in ``value`` (JSON schema accepts them)."""
    if isinstance(value, float) and not math.isfinite(value):
        return path or "<top level>"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(
        value, list) else ()
    for k, v in items:
        found = _not_finite(v, f"{path}.{k}" if path else str(k))
        if found:
            return found
    return None


def validate(cfg: dict) -> dict:
    """Check ``cfg`` against the schema and its cross-references; return it unchanged.

    The one validation of the study (the workflow calls it, nothing else): the first error
    is raised as one ConfigError naming the key, the value given and what is allowed.
    """
    import jsonschema  # here, not at the top: jobs get a validated config and skip it

    validator = jsonschema.Draft202012Validator(load_schema())
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        if e.validator == "additionalProperties":
            patterns = [re.compile(p) for p in e.schema.get("patternProperties", {})]
            extra = sorted(k for k in set(e.instance) - set(e.schema.get("properties", {}))
                           if not any(p.search(k) for p in patterns))
            if len(extra) == 1:  # the misspelled key itself, in full
                where = f"{_path(e)}.{extra[0]}" if e.absolute_path else str(extra[0])
                raise ConfigError(f"config key {where!r}: unknown key {extra[0]!r} in "
                                  f"{_path(e)!r}; allowed: {_allowed(e)}")
            raise ConfigError(f"config key {_path(e)!r}: unknown key(s) {extra}; allowed: "
                              f"{_allowed(e)}")
        if e.validator == "required":
            missing = [k for k in e.validator_value if k not in e.instance]
            raise ConfigError(f"config key {_path(e)!r}: missing key(s) {missing}; required: "
                              f"{e.validator_value}")
        raise ConfigError(f"config key {_path(e)!r}: value {_short(e.instance)} is not "
                          f"allowed; allowed: {_allowed(e)}{_yaml_float_hint(e.instance)}")
    bad = _not_finite(cfg)
    if bad:
        raise ConfigError(f"config key {bad!r}: value is NaN or infinite; allowed: a finite "
                          "number")
    cases = cfg["cases"]
    for cname, order in cfg["curricula"].items():
        for c in curriculum_cases(order):
            if c not in cases:
                raise ConfigError(f"config key 'curricula.{cname}' names case {c!r}, which is not "
                                  f"defined under 'cases'; allowed: {sorted(cases)}")
        if not stage_babbles(order[0]):  # an unannounced stage refines the map it carries over
            raise ConfigError(f"config key 'curricula.{cname}.0.babble': the first stage has no "
                              "map to carry over; allowed: true (babble first) or a plain case "
                              "name")
    for cname in cfg["study"]["curricula"]:
        if cname not in cfg["curricula"]:
            raise ConfigError(f"config key 'study.curricula' names curriculum {cname!r}; "
                              f"allowed: {sorted(cfg['curricula'])}")
    if cfg["learn"]["scaling_case"] not in cases:
        raise ConfigError(f"config key 'learn.scaling_case': {cfg['learn']['scaling_case']!r} "
                          f"is not a defined case; allowed: {sorted(cases)}")
    data = cfg["learn"].get("data", {})
    check_data_policy(data.get("policy", "keep_all"), data.get("window_rows"),
                      data.get("half_life_rows"))
    for i, c in enumerate(cfg["study"]["configurations"]):
        try:
            conf = configuration(c, cfg["ann"]["activation"], default_data(cfg))
        except ConfigError as err:
            raise ConfigError(f"config key 'study.configurations.{i}': {err}") from None
        check_data_policy(conf.data, data.get("window_rows"), data.get("half_life_rows"))
    names = [c.name for c in configurations(cfg)]
    if len(set(names)) < len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ConfigError(f"config key 'study.configurations': {dup} listed twice; allowed: "
                          "each configuration once")
    videos = cfg["render"]["videos"]
    if videos["curriculum"] not in cfg["curricula"]:
        raise ConfigError(f"config key 'render.videos.curriculum' names curriculum "
                          f"{videos['curriculum']!r}; allowed: {sorted(cfg['curricula'])}")
    for side in ("best", "worst"):
        try:
            Configuration.parse(videos[side])
        except ConfigError as err:
            raise ConfigError(f"config key 'render.videos.{side}': {err}") from None
    # the joint ranges of the body and of each case that changes them
    joints = {"body.leg": cfg["body"]["leg"], **{
        f"cases.{c}.body.leg": {**cfg["body"]["leg"], **spec["body"]["leg"]}
        for c, spec in cases.items() if "leg" in spec.get("body", {})}}
    ranges = [(f"{where}.{j}", leg[j]) for where, leg in joints.items()
              for j in ("thigh_range", "shin_range")]
    for t in ("cyclical", "p2p"):
        for j in ("thigh_range", "shin_range"):
            ranges.append((f"task.{t}.{j}", cfg["task"][t][j]))
    ranges.append(("babble.low/high", [cfg["babble"]["low"], cfg["babble"]["high"]]))
    for key, (lo, hi) in ranges:
        if not lo < hi:
            raise ConfigError(f"config key {key!r}: lower bound {lo} must be below upper {hi}")
    try:
        check_batch_block(cfg["ann"]["batch_size"], cfg["ann"]["batch_block"])
    except ConfigError as err:
        raise ConfigError(f"config key 'ann.batch_block': {err}") from None
    if "injury" in cfg:
        for key in ("curriculum", "control"):
            name = cfg["injury"][key]
            if name not in cfg["study"]["curricula"]:
                raise ConfigError(f"config key 'injury.{key}': {name!r} is not among "
                                  f"study.curricula; allowed: {cfg['study']['curricula']}")
    for t in ("cyclical", "p2p"):  # a target the joint cannot reach is a config error
        for j in ("thigh_range", "shin_range"):
            for where, leg in joints.items():
                (lo, hi), (jlo, jhi) = cfg["task"][t][j], leg[j]
                if lo < jlo or hi > jhi:
                    raise ConfigError(f"config key 'task.{t}.{j}': [{lo}, {hi}] leaves the "
                                      f"joint's range {where}.{j} = [{jlo}, {jhi}]; allowed: "
                                      "a box inside it (equal bounds allowed)")
    for c, spec in cases.items():  # an injured muscle is changed by its injury alone
        inj = spec.get("injury")
        muscle = None if inj is None else f"{inj['leg']}_{inj['muscle']}"
        if muscle in (spec.get("body", {}).get("muscles") or {}):
            raise ConfigError(f"config key 'cases.{c}.body.muscles.{muscle}': the case's "
                              "injury sets this muscle already; allowed: one of the two")
    return cfg


def deep_merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k),
                                                                              dict) else v
    return out


#: The default study's config file, named from the checkout's root (``project_file``).
DEFAULT_CONFIG = "config/config.yaml"


def project_root() -> Path:
    """The checkout a ``g2p`` command's default files are named from, so that it works from
    any directory: the one holding this package (``src/g2p``), else the nearest directory up
    from the working one with a Snakefile and ``config/config.yaml``, else the working one."""
    here = Path.cwd().resolve()
    for d in (Path(__file__).resolve().parents[2], here, *here.parents):
        if (d / "Snakefile").is_file() and (d / DEFAULT_CONFIG).is_file():
            return d
    return here


def project_file(rel: str) -> str:
    """A default file (``rel`` from the checkout's root) as a path from the working directory:
    relative below it (what provenance records from the root: ``config/config.yaml``), else
    absolute."""
    path = project_root() / rel
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _missing_file(p: Path) -> str:
    """The error of a config file that is not there; a relative name that the checkout has
    from its root gets that file's path (the name was meant from the root, not from here)."""
    alt = project_root() / p
    hint = "" if p.is_absolute() or not alt.is_file() else (
        f" in {os.getcwd()}; the checkout's is {str(alt)!r}")
    return f"config file {str(p)!r} does not exist{hint}"


def load(*paths: str | Path) -> dict:
    """Load and merge YAML files (later ones override), then validate."""
    cfg: dict = {}
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise ConfigError(_missing_file(p))
        try:
            part = yaml.safe_load(p.read_text()) or {}
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise ConfigError(f"config file {str(p)!r} is not valid YAML{where}: "
                              f"{getattr(err, 'problem', None) or err}") from None
        if not isinstance(part, dict):
            raise ConfigError(f"config file {str(p)!r}: expected a mapping of config keys, got "
                              f"{type(part).__name__}")
        cfg = deep_merge(cfg, part)
    return validate(cfg)


def config_hash(section: object) -> str:
    """Stable short hash of any JSON-able part of the config (provenance, change detection)."""
    blob = json.dumps(section, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def configurations(cfg: dict) -> list[Configuration]:
    """The study's configurations; one without ``activation`` has ``ann.activation``'s, one
    without ``data`` ``learn.data.policy``'s."""
    return [configuration(c, cfg["ann"]["activation"], default_data(cfg))
            for c in cfg["study"]["configurations"]]


def default_data(cfg: dict) -> str:
    """The data policy of a configuration that names none: ``learn.data.policy``, else
    ``keep_all`` (the paper's)."""
    return cfg.get("learn", {}).get("data", {}).get("policy", "keep_all")


def configuration(entry: dict, default_activation: str,
                  default_policy: str = "keep_all") -> Configuration:
    """A ``study.configurations`` entry; its map's form defaults to ``ann.activation``, its
    data policy to ``learn.data.policy``."""
    return Configuration(**{"activation": default_activation, "data": default_policy, **entry})


def rng(seed: int, *stream: str | int) -> np.random.Generator:
    """An independent random stream for ``seed`` and a purpose, e.g. ``rng(3, "babble", "air")``.

    Streams are keyed by name (CRC32 of each part), so adding a stream never shifts another.
    """
    keys = [zlib.crc32(str(s).encode()) for s in stream]
    return np.random.default_rng(np.random.SeedSequence([int(seed), *keys]))
