"""Shared fixtures: the study config (raw and typed), the compiled bodies (each case once) and
the tiny preset's finished results tree (run once per session)."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from g2p import settings as settings_mod
from g2p.body import load_case
from g2p.config import load

ROOT = Path(__file__).resolve().parents[1]
CONFIG_PATH = ROOT / "config" / "config.yaml"
TINY_TIMEOUT = 300 * float(os.environ.get("G2P_TEST_TIMEOUT_SCALE", "1"))


def pytest_collection_modifyitems(config, items):
    """Every test in test_pipeline.py runs the real workflow: mark it ``pipeline``."""
    for item in items:
        if item.path.name == "test_pipeline.py":
            item.add_marker(pytest.mark.pipeline)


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


@pytest.fixture(scope="session")
def tiny_ref(tmp_path_factory) -> Path:
    """The tiny preset run once, uninterrupted, in a copy of the workflow (Snakefile,
    workflow/, config/, profiles/; never the checkout's results): the reference of
    test_pipeline's kill-and-resume and corrupted-input tests and the tree test_docs reads."""
    work = tmp_path_factory.mktemp("tiny_ref")
    shutil.copy2(ROOT / "Snakefile", work / "Snakefile")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("workflow", "config", "profiles"):
        shutil.copytree(ROOT / folder, work / folder, ignore=ignore)
    venv = ROOT / ".venv" / "bin" / "snakemake"
    snakemake = venv if venv.is_file() else Path(sys.executable).with_name("snakemake")
    env = {**os.environ, "PATH": f"{snakemake.parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.setdefault("MPLBACKEND", "Agg")
    cmd = [str(snakemake), "--cores", "2", "--configfile", "config/config.yaml",
           "config/tiny.yaml"]
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True,
                          timeout=TINY_TIMEOUT)
    tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-40:])
    assert proc.returncode == 0, f"the tiny preset failed in {work}:\n{tail}"
    return work
