"""The ``g2p`` command line at its edge: a bad config file or a missing one is one line
naming the key or the file (exit 2), never a traceback, for every subcommand that reads one."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from g2p.config import ConfigError, error_line

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "config" / "config.yaml")
BAD = "babble:\n  duration_s: abc\n"


def g2p(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``g2p ARGS`` in a fresh process, the package of this checkout first on the path."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "g2p.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def one_line(proc: subprocess.CompletedProcess, *needles: str) -> str:
    """The one line of stderr, after checking it is one, no traceback, exit 2, and names all."""
    text = f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert proc.returncode == 2, text
    assert "Traceback" not in proc.stderr, text
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, text
    for needle in needles:
        assert needle in lines[0], text
    return lines[0]


@pytest.fixture
def bad(tmp_path) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(BAD)
    return str(path)


def test_g2p_boxes_on_a_bad_config_prints_one_line(bad):
    line = one_line(g2p("boxes", CONFIG, bad), "'babble.duration_s'", "'abc'")
    assert line.startswith("config error: key 'babble.duration_s'")


@pytest.mark.parametrize("args", [
    ("body", "--case", "floor", "--config", CONFIG, "{bad}"),
    ("bench", "--config", CONFIG, "{bad}"),
    ("bridge", "keys", "--base", CONFIG, "{bad}"),
    ("design", "screen", "{bad}", "--base", CONFIG),
    ("design", "maps", "{bad}", "--base", CONFIG),
], ids=["body", "bench", "bridge", "design-screen", "design-maps"])
def test_every_subcommand_on_a_bad_config_prints_one_line(bad, args):
    one_line(g2p(*(a.format(bad=bad) for a in args)), "'babble.duration_s'", "'abc'")


@pytest.mark.parametrize("module", ["g2p.tools.boxes", "g2p.tools.bench"])
def test_a_tools_module_form_on_a_bad_config_prints_one_line(bad, module):
    """``python -m g2p.tools.<tool>`` goes through the same edge as ``g2p <tool>``."""
    args = [CONFIG, bad] if module.endswith("boxes") else ["--config", CONFIG, bad]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    one_line(proc, "'babble.duration_s'", "'abc'")


def test_a_missing_config_file_is_one_line_naming_it(tmp_path):
    missing = str(tmp_path / "nope.yaml")
    one_line(g2p("boxes", CONFIG, missing), missing, "does not exist")


def test_a_config_file_that_is_not_yaml_is_one_line_naming_it(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("babble:\n  duration_s: [1, 2\n")
    one_line(g2p("body", "--case", "floor", "--config", CONFIG, str(broken)), str(broken),
             "not valid YAML")
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    one_line(g2p("bench", "--config", CONFIG, str(listed)), str(listed), "a mapping")


def test_error_line_is_one_line():
    assert error_line(ConfigError("config key 'a.b': value 'x'\n  is not allowed")) == (
        "config error: key 'a.b': value 'x' is not allowed")
    assert error_line(FileNotFoundError(2, "No such file", "x.parquet")) == (
        "error: no such file: 'x.parquet'")


# --- from any directory: the defaults are the checkout's, not the working directory's ---------

def test_g2p_body_with_its_default_config_works_outside_the_checkout(tmp_path):
    here = g2p("body", "--case", "floor")
    away = g2p("body", "--case", "floor", cwd=tmp_path)
    assert here.returncode == 0 and away.returncode == 0, away.stderr
    assert away.stdout == here.stdout and away.stdout.startswith("<mujoco")


def test_g2p_bridge_keys_with_its_default_configs_works_from_a_subdirectory():
    proc = g2p("bridge", "keys", cwd=ROOT / "docs")
    assert proc.returncode == 0, proc.stderr
    assert "body.integrator: 'Euler'" in proc.stdout


def test_a_config_named_from_the_root_in_a_subdirectory_names_the_checkouts_file():
    proc = g2p("boxes", "config/config.yaml", "config/myofinger.yaml", cwd=ROOT / "docs")
    one_line(proc, "'config/config.yaml' does not exist", str(ROOT / "config" / "config.yaml"))
