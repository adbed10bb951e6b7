"""Shared fixtures: the study config (raw and typed), the compiled bodies (each case once) and
the tiny preset's finished results tree (run once per session)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from g2p import settings as settings_mod
from g2p.body.cases import load_case
from g2p.config import load

ROOT = Path(__file__).resolve().parents[1]
CONFIG_PATH = ROOT / "config" / "config.yaml"


def pytest_collection_modifyitems(config, items):
    """Every test in test_pipeline.py runs the real workflow: mark it ``pipeline``."""
    for item in items:
        if item.path.name == "test_pipeline.py":
            item.add_marker(pytest.mark.pipeline)


@pytest.fixture(scope="session")
def tiny_ref(tmp_path_factory) -> Path:
    """The tiny preset, run once a session uninterrupted in a copy of the workflow: the
    reference of test_pipeline's kill-and-resume test and the tree test_snippets runs the
    documentation against. Read-only: a test that changes it works on a copy (``copy_run``)."""
    # test_pipeline's runner (tests/ is on sys.path: the tests are not a package)
    from test_pipeline import CORES, TINY, TINY_TIMEOUT, copy_workflow, smk

    work = copy_workflow(tmp_path_factory.mktemp("tiny_ref"))
    smk(work, *CORES, *TINY, timeout=TINY_TIMEOUT)
    return work


@pytest.fixture
def one_torch_thread():
    """Bitwise reproducibility needs one torch thread; restore the caller's setting after."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def config_path() -> Path:
    return CONFIG_PATH


@pytest.fixture(scope="session")
def cfg() -> dict:
    """The default study config (validated). Do not mutate: use ``fresh_cfg`` for that."""
    return load(CONFIG_PATH)


@pytest.fixture(scope="session")
def settings(cfg) -> settings_mod.Settings:
    """The default study config as typed settings (what the library takes)."""
    return settings_mod.from_config(cfg)


@pytest.fixture
def fresh_cfg(cfg) -> dict:
    """A deep copy of the default config that a test may modify."""
    return copy.deepcopy(cfg)


@pytest.fixture(scope="session")
def bodies(settings) -> dict:
    """Every case of the config, compiled once per session."""
    return {case: load_case(settings, case) for case in settings.cases}


@pytest.fixture(scope="session", params=["air", "floor", "light", "heavy"])
def case_body(request, bodies):
    """Parametrized over the default config's cases: (case name, compiled Body)."""
    return request.param, bodies[request.param]
