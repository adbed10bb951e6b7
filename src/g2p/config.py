"""Loading and validating the study configuration; configuration names; seeded streams.

The JSON schema (``schemas/config.schema.yaml``) checks every key and type; ``validate`` adds
the cross-references a schema cannot express (a curriculum naming an unknown case, ``hybrid``
without touch, an empty range). Errors name the offending key and the allowed values, and are
raised before any simulation starts.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

SCHEMA_PATH = Path(__file__).with_name("schemas") / "config.schema.yaml"
ANNS: tuple[str, ...] = ("single", "multi", "hybrid")


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


@dataclass(frozen=True)
class Configuration:
    """One level of each factor: position-error feedback, tactile input, ANN structure."""

    feedback: bool
    tactile: bool
    ann: str

    def __post_init__(self) -> None:
        if self.ann not in ANNS:
            raise ConfigError(f"unknown ann {self.ann!r}; allowed: {list(ANNS)}")
        if self.ann == "hybrid" and not self.tactile:
            raise ConfigError("ann 'hybrid' needs tactile input (tactile: true)")

    @property
    def name(self) -> str:
        """Readable, path-safe name, for example ``fb1-tac1-multi``."""
        return f"fb{int(self.feedback)}-tac{int(self.tactile)}-{self.ann}"

    @classmethod
    def parse(cls, name: str) -> Configuration:
        parts = name.split("-")
        if len(parts) != 3 or parts[0] not in ("fb0", "fb1") or parts[1] not in ("tac0", "tac1"):
            raise ConfigError(f"bad configuration name {name!r}; expected fb{{0,1}}-tac{{0,1}}-"
                              f"{{{','.join(ANNS)}}}, for example fb1-tac1-multi")
        fb, tac, ann = parts
        return cls(feedback=fb == "fb1", tactile=tac == "tac1", ann=ann)

    def as_dict(self) -> dict:
        return {"feedback": self.feedback, "tactile": self.tactile, "ann": self.ann}


def load_schema() -> dict:
    return yaml.safe_load(SCHEMA_PATH.read_text())


def _path(err) -> str:  # a jsonschema.ValidationError
    return ".".join(str(p) for p in err.absolute_path) or "<top level>"


def validate(cfg: dict) -> dict:
    """Check ``cfg`` against the schema and its cross-references; return it unchanged."""
    import jsonschema  # here, not at the top: jobs get a validated config and skip it

    validator = jsonschema.Draft202012Validator(load_schema())
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        allowed = ""
        if e.validator == "enum":
            allowed = f"; allowed: {e.validator_value}"
        elif e.validator == "additionalProperties":
            allowed = f"; allowed keys: {sorted(e.schema.get('properties', {}))}"
        raise ConfigError(f"config key {_path(e)!r}: {e.message}{allowed}")
    cases = cfg["cases"]
    for cname, order in cfg["curricula"].items():
        for c in order:
            if c not in cases:
                raise ConfigError(f"config key 'curricula.{cname}' names case {c!r}, which is not "
                                  f"defined under 'cases'; allowed: {sorted(cases)}")
    for cname in cfg["study"]["curricula"]:
        if cname not in cfg["curricula"]:
            raise ConfigError(f"config key 'study.curricula' names curriculum {cname!r}; "
                              f"allowed: {sorted(cfg['curricula'])}")
    if cfg["learn"]["scaling_case"] not in cases:
        raise ConfigError(f"config key 'learn.scaling_case': {cfg['learn']['scaling_case']!r} "
                          f"is not a defined case; allowed: {sorted(cases)}")
    for i, c in enumerate(cfg["study"]["configurations"]):
        try:
            Configuration(**c)
        except ConfigError as err:
            raise ConfigError(f"config key 'study.configurations.{i}': {err}") from None
    ranges = [("body.leg.thigh_range", cfg["body"]["leg"]["thigh_range"]),
              ("body.leg.shin_range", cfg["body"]["leg"]["shin_range"])]
    for t in ("cyclical", "p2p"):
        for j in ("thigh_range", "shin_range"):
            ranges.append((f"task.{t}.{j}", cfg["task"][t][j]))
    ranges.append(("babble.low/high", [cfg["babble"]["low"], cfg["babble"]["high"]]))
    for key, (lo, hi) in ranges:
        if not lo < hi:
            raise ConfigError(f"config key {key!r}: lower bound {lo} must be below upper {hi}")
    for t in ("cyclical", "p2p"):  # a target the joint cannot reach is a config error
        for j in ("thigh_range", "shin_range"):
            (lo, hi), (jlo, jhi) = cfg["task"][t][j], cfg["body"]["leg"][j]
            if lo < jlo or hi > jhi:
                raise ConfigError(f"config key 'task.{t}.{j}': [{lo}, {hi}] leaves the joint's "
                                  f"range body.leg.{j} = [{jlo}, {jhi}]; allowed: a box inside "
                                  "it (equal bounds allowed)")
    return cfg


def deep_merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k),
                                                                              dict) else v
    return out


def load(*paths: str | Path) -> dict:
    """Load and merge YAML files (later ones override), then validate."""
    cfg: dict = {}
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise ConfigError(f"config file {str(p)!r} does not exist")
        cfg = deep_merge(cfg, yaml.safe_load(p.read_text()) or {})
    return validate(cfg)


def config_hash(section: object) -> str:
    """Stable short hash of any JSON-able part of the config (provenance, change detection)."""
    blob = json.dumps(section, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def configurations(cfg: dict) -> list[Configuration]:
    return [Configuration(**c) for c in cfg["study"]["configurations"]]


def rng(seed: int, *stream: str | int) -> np.random.Generator:
    """An independent random stream for ``seed`` and a purpose, e.g. ``rng(3, "babble", "air")``.

    Streams are keyed by name (CRC32 of each part), so adding a stream never shifts another.
    """
    keys = [zlib.crc32(str(s).encode()) for s in stream]
    return np.random.default_rng(np.random.SeedSequence([int(seed), *keys]))
