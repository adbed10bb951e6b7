"""Shared fixtures: the study config and the compiled bodies (each case compiled once)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from g2p.body import CASES, load_case
from g2p.config import load

ROOT = Path(__file__).resolve().parents[1]
CONFIG_PATH = ROOT / "config" / "config.yaml"


@pytest.fixture(scope="session")
def config_path() -> Path:
    return CONFIG_PATH


@pytest.fixture(scope="session")
def cfg() -> dict:
    """The default study config (validated). Do not mutate: use ``fresh_cfg`` for that."""
    return load(CONFIG_PATH)


@pytest.fixture
def fresh_cfg(cfg) -> dict:
    """A deep copy of the default config that a test may modify."""
    return copy.deepcopy(cfg)


@pytest.fixture(scope="session")
def bodies(cfg) -> dict:
    """Every case of the config, compiled once per session."""
    return {case: load_case(cfg, case) for case in CASES}


@pytest.fixture(scope="session", params=CASES)
def case_body(request, bodies):
    """Parametrized over the cases: (case name, compiled Body)."""
    return request.param, bodies[request.param]
