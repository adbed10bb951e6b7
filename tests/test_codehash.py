"""The code hash of each job follows the library's import graph: a change to a module changes
the hash of exactly the jobs that import it (directly or not); docstrings, comments and
layout change nothing. Run on a copy of the package, one script per pipeline rule."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from g2p.pipeline import codehash

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "workflow" / "scripts").glob("*.py"))
PHYSICS = {"babble", "babble_repeat", "scaling_babble", "learn", "backward", "stage_backward",
           "ceiling_backward", "audit_case", "video", "video_pair"}
#: The jobs that run an inverse map in the closed loop.
CLOSED_LOOP = {"learn", "backward", "stage_backward", "ceiling_backward"}


@pytest.fixture
def pkg(tmp_path) -> Path:
    dest = tmp_path / "g2p"
    shutil.copytree(ROOT / "src" / "g2p", dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def hashes(pkg: Path) -> dict[str, str]:
    return {s.stem: codehash.script_hash(s, pkg).digest for s in SCRIPTS}


def changed_after(pkg: Path, module: str, edit) -> set[str]:
    before = hashes(pkg)
    path = pkg / f"{module}.py"
    path.write_text(edit(path.read_text()))
    after = hashes(pkg)
    return {k for k in before if before[k] != after[k]}


def test_every_rule_has_a_script_and_all_hashes_differ(pkg):
    h = hashes(pkg)
    used = set()
    for smk in (ROOT / "workflow" / "rules").glob("*.smk"):
        used |= set(re.findall(r'"\.\./scripts/(\w+)\.py"', smk.read_text()))
    assert set(h) == used, f"scripts without a rule or rules without a script: {set(h) ^ used}"
    assert len(set(h.values())) == len(h), "two jobs share a code hash"
    assert h == hashes(pkg), "the hash is not stable"


def test_controller_change_reruns_learn_and_backward_only(pkg):
    got = changed_after(pkg, "learning/controller", lambda s: s + "\nEXTRA_CONSTANT = 1\n")
    assert got == CLOSED_LOOP


def test_compiled_loop_change_reruns_learn_and_backward_only(pkg):
    got = changed_after(pkg, "learning/closed_loop", lambda s: s + "\nEXTRA_CONSTANT = 1\n")
    assert got == CLOSED_LOOP


def test_figures_change_reruns_the_figure_jobs_only(pkg):
    # the audit job draws the posture figure with g2p.analysis.figures; the audit cases do not
    got = changed_after(pkg, "analysis/figures", lambda s: s + "\nEXTRA_CONSTANT = 1\n")
    assert got == {"forward_figures", "backward_figures", "audit", "injury_figures",
                   "injury_survival_figures"}


def test_io_change_reruns_every_job(pkg):
    got = changed_after(pkg, "io", lambda s: s.replace('META_KEY = b"g2p"', 'META_KEY = b"g2q"'))
    assert got == {s.stem for s in SCRIPTS}


def test_a_job_edit_reruns_that_job_only(pkg):
    got = changed_after(pkg, "pipeline/jobs", lambda s: s.replace(
        'errors = backward_frame(attempts, reference, labels)',
        'errors = backward_frame(attempts, reference, labels)  # edited\n    errors = errors'))
    # the stage backward test runs the backward job: it reruns too
    assert got == {"backward", "stage_backward"}


def test_shared_job_helper_edit_reruns_the_jobs_that_share_it(pkg):
    got = changed_after(pkg, "pipeline/jobs", lambda s: s.replace(
        "def _labels(curriculum", "def _labels(curriculum_name").replace(
        '{"curriculum": curriculum, "task"', '{"curriculum": curriculum_name, "task"'))
    assert got == {s.stem for s in SCRIPTS}, "jobs.py's module body is shared by every job"


@pytest.mark.parametrize("module, edit", [
    ("learning/controller", lambda s: s.replace('"""', '"""Edited docstring. ', 1)),
    ("learning/curriculum",
     lambda s: s.replace("def learn_case(", "# a new comment\ndef learn_case(")),
    ("pipeline/jobs", lambda s: s.replace(
        '"""The frozen final map,', '"""An edited docstring of a job. The frozen final map,')),
    ("body/quadruped",
     lambda s: "\n\n" + s.replace("    ", "    ", 1) + "\n\n# trailing comment\n"),
])
def test_docstrings_comments_and_blank_lines_rerun_nothing(pkg, module, edit):
    assert changed_after(pkg, module, edit) == set()


def test_type_checking_imports_are_not_followed(pkg):
    # tables imports perform only for type hints: the table jobs run no physics code
    mods = {m for m, _ in codehash.script_hash(ROOT / "workflow/scripts/concat_tables.py",
                                               pkg).modules}
    assert "g2p.analysis.tables" not in mods and "g2p.learning.perform" not in mods
    learn = {m for m, _ in codehash.script_hash(ROOT / "workflow/scripts/learn.py", pkg).modules}
    assert {"g2p.analysis.tables", "g2p.learning.perform", "g2p.learning.controller",
            "g2p.learning.curriculum"} <= learn


def test_third_party_versions_of_imported_packages_are_in_the_hash(pkg):
    for s in SCRIPTS:
        h = codehash.script_hash(s, pkg)
        dists = dict(h.packages)
        assert ("mujoco" in dists) == (s.stem in PHYSICS), (s.stem, dists)
        # a backward test reads a nonlinear net from its checkpoint (torch's file)
        assert ("torch" in dists) == (s.stem in CLOSED_LOOP), (
            s.stem, dists)
        assert all(v and v != "not installed" for v in dists.values()), (s.stem, dists)
    assert "PyYAML" in dict(codehash.script_hash(SCRIPTS[0], pkg).packages), (
        "import names that differ from the distribution's name must be resolved")


def test_a_new_package_version_changes_the_hash(pkg, monkeypatch):
    before = hashes(pkg)
    real = codehash.metadata.version
    monkeypatch.setattr(codehash.metadata, "version",
                        lambda d: "99.0" if d == "mujoco" else real(d))
    codehash._top_versions.cache_clear()
    try:
        after = hashes(pkg)
    finally:
        codehash._top_versions.cache_clear()
    assert {k for k in before if before[k] != after[k]} == PHYSICS


def test_a_missing_package_module_fails_naming_it(pkg):
    (pkg / "learning" / "metrics.py").unlink()
    with pytest.raises(ImportError, match="g2p.learning.metrics"):
        codehash.script_hash(ROOT / "workflow/scripts/backward.py", pkg)
