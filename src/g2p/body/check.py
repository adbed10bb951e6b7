"""A config checked against its body, once, before any job runs.

``g2p.settings.validate`` checks the config itself (its schema, cross-references, the injury
study's plan); an MJCF body must also agree with its model (the joints, muscles, touch sensors
and loads the config names, each configuration's nets against its limbs). This is the
workflow's one validation (workflow/rules/common.smk) and the tools': a bad key is one
``ConfigError`` naming it, before any long work starts. No job imports this module, so no
job's code hash depends on it.
"""

from __future__ import annotations

from pathlib import Path

from g2p import config, settings
from g2p.body import mjcf
from g2p.config import ConfigError


def validate(cfg: dict) -> dict:
    """``g2p.settings.validate``, then an MJCF body against its model; return ``cfg``."""
    settings.validate(cfg)
    s = settings.from_config({k: cfg[k] for k in ("body", "cases", "task", "curricula",
                                                  "study", "learn")})
    study_cases = [c for name in s.study.curricula for c in s.curricula[name]]
    if s.body.mjcf is not None and s.learn.scaling_case not in study_cases:
        try:  # a case only the scaling babbling runs: the key to change is learn.scaling_case
            mjcf.check(s.body, s.cases, s.task, [s.learn.scaling_case], ())
        except ConfigError as err:
            raise ConfigError(f"config key 'learn.scaling_case': case "
                              f"{s.learn.scaling_case!r} cannot run on this body ({err}); "
                              f"allowed: one of the study's cases {sorted(set(study_cases))}"
                              ) from None
    mjcf.check(s.body, s.cases, s.task, [*study_cases, s.learn.scaling_case],
               s.study.configurations)
    return cfg


def load(*paths: str | Path) -> settings.Settings:
    """``g2p.settings.load`` with the body checked too: the tools' entry for a config file."""
    return settings.from_config(validate(config.load(*paths)))
