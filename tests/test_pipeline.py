"""The Snakemake pipeline end to end, in temporary copies of the workflow.

One quick-preset run (``config/quick.yaml``, about 90 s on 2 cores) is shared by the tests of
its outputs, of the dry runs and of determinism; a tiny preset (``config/tiny.yaml``, about
15 s on 2 cores, docs/performance.md) is run uninterrupted once a session (``tiny_ref``,
tests/conftest.py) and serves the kill-and-resume and corrupted-input tests (and
tests/test_snippets.py).
Each run happens in its own copy of ``Snakefile``, ``workflow/`` and ``config/`` (never
``results/`` or ``.snakemake/``), so the tests neither need nor touch the checkout's results.
The whole file takes about 3 to 4 minutes.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import polars as pl
import pytest
import yaml

from g2p.config import configurations, load
from g2p.io import read_meta
from g2p.pipeline.planning import seed_job_rule, seed_jobs
from g2p.settings import load as settings_load

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / ".venv" / "bin"
SNAKEMAKE = BIN / "snakemake" if (BIN / "snakemake").is_file() else Path(sys.executable).with_name(
    "snakemake")
QUICK = ("--configfile", "config/config.yaml", "config/quick.yaml")
TINY = ("--configfile", "config/config.yaml", "config/tiny.yaml")
# Each preset writes under its own results root (README.md, paths table).
QUICK_ROOT = Path("results") / "quick"
TINY_ROOT = Path("results") / "tiny"
CORES = ("--cores", "2")

# Generous limits: a hang fails the test instead of blocking the suite. On a machine shared
# with other work (a nice'd test run gets a small share of the CPU) scale them all with
# G2P_TEST_TIMEOUT_SCALE.
_SCALE = float(os.environ.get("G2P_TEST_TIMEOUT_SCALE", "1"))
QUICK_TIMEOUT = 900 * _SCALE
TINY_TIMEOUT = 300 * _SCALE
SHORT_TIMEOUT = 120 * _SCALE

FORWARD_SCHEMA = {
    "curriculum": pl.String, "task": pl.String, "feedback": pl.Boolean, "tactile": pl.Boolean,
    "ann": pl.String, "seed": pl.Int64, "stage": pl.Int64, "case": pl.String,
    "refinement": pl.Int64, "rmse_rad": pl.Float64, "rmse_rel": pl.Float64,
}
BACKWARD_SCHEMA = {
    "curriculum": pl.String, "task": pl.String, "feedback": pl.Boolean, "tactile": pl.Boolean,
    "ann": pl.String, "seed": pl.Int64, "case": pl.String, "rmse_rad": pl.Float64,
    "rmse_rel": pl.Float64, "lsq_rmse_rad": pl.Float64, "lsq_rmse_rel": pl.Float64,
}
PROVENANCE_KEYS = {"config_hash", "seed", "code_hash", "packages", "git_commit"}
TABLES = ("forward", "backward", "anova")


# --- helpers -------------------------------------------------------------------------------------

def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{SNAKEMAKE.parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("MPLBACKEND", "Agg")
    return env


@contextlib.contextmanager
def background_snakemake(work: Path, logs: Path, *args: str):
    """Snakemake started in its own session (stdout and stderr to files in ``logs``), for tests
    that act on a live run; however the test ends, the run's process group is killed."""
    with open(logs / "stdout", "w") as out, open(logs / "stderr", "w") as err:
        proc = subprocess.Popen([str(SNAKEMAKE), *args], cwd=work, env=_env(),
                                stdout=out, stderr=err, start_new_session=True)
        try:
            yield proc
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=30)


def _tail(text: str | bytes | None, n: int = 40) -> str:
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    return "\n".join((text or "").splitlines()[-n:])


def _errors(text: str | None, n: int = 30) -> str:
    """The lines of Snakemake's output that report an error (they may be far from the tail)."""
    lines = (text or "").splitlines()
    hits = [i for i, line in enumerate(lines) if re.search(r"Error|Exception|Traceback", line)]
    keep = sorted({j for i in hits for j in range(i, min(i + 6, len(lines)))})
    return "\n".join(lines[j] for j in keep[:n])


def _describe(proc: subprocess.CompletedProcess) -> str:
    return (f"command: {' '.join(map(str, proc.args))}\nexit code: {proc.returncode}\n"
            f"--- error lines ---\n{_errors(proc.stdout)}\n{_errors(proc.stderr)}\n"
            f"--- stdout (tail) ---\n{_tail(proc.stdout)}\n--- stderr (tail) ---\n"
            f"{_tail(proc.stderr)}")


def smk(cwd: Path, *args: str, timeout: float = SHORT_TIMEOUT, check: bool = True,
        env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run the venv's snakemake in ``cwd``; with ``check``, fail with the tail of its output."""
    cmd = [str(SNAKEMAKE), *args]
    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env or _env(), capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"timed out after {timeout} s: {' '.join(cmd)}\n--- stderr (tail) ---\n"
                    f"{_tail(e.stderr)}")
    if check:
        assert proc.returncode == 0, f"snakemake failed in {cwd}\n{_describe(proc)}"
    return proc


def copy_workflow(dest: Path) -> Path:
    """A fresh copy of the workflow (Snakefile, workflow/, config/, profiles/), no results."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "Snakefile", dest / "Snakefile")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "workflow", dest / "workflow", ignore=ignore)
    shutil.copytree(ROOT / "config", dest / "config", ignore=ignore)
    shutil.copytree(ROOT / "profiles", dest / "profiles", ignore=ignore)
    return dest


def copy_run(src: Path, dest: Path) -> Path:
    """A copy of a finished run directory (results, logs and Snakemake's metadata, mtimes kept)."""
    shutil.copytree(src, dest, symlinks=True)
    return dest


def tables(workdir: Path, root: Path) -> dict[str, pl.DataFrame]:
    return {t: pl.read_parquet(workdir / root / "tables" / f"{t}.parquet") for t in TABLES}


def sort_all(df: pl.DataFrame) -> pl.DataFrame:
    return df.sort(df.columns)


def assert_frames_equal(a: pl.DataFrame, b: pl.DataFrame, what: str) -> None:
    assert a.schema == b.schema, f"{what}: schemas differ: {a.schema} vs {b.schema}"
    assert a.shape == b.shape, f"{what}: shapes differ: {a.shape} vs {b.shape}"
    a, b = sort_all(a), sort_all(b)
    if not a.equals(b):
        diff = pl.concat([a.with_row_index(), b.with_row_index()]).unique(
            keep="none", maintain_order=True)
        pytest.fail(f"{what}: data differ; rows present on one side only:\n{diff}")


CHUNK_RULE = re.compile(
    r"^(babble|babble_repeat|scaling_babble|learn|backward|stage_backward)_seeds?(\d+)(?:to(\d+))?$")


def dry_run_jobs(output: str) -> list[tuple[str, dict[str, str]]]:
    """(rule, wildcards) of every job a non-quiet ``snakemake -n`` lists (a dry run shows the
    jobs of a group, as the learning and backward rules' `run`, indented). A chunk rule
    (``learn_seeds0to6``, ``babble_seed3``: g2p.pipeline.jobs.chunk_rule) is listed by its stage
    (``learn``) with the seed range it covers as ``seeds`` (``0-6``)."""
    jobs: list[tuple[str, dict[str, str]]] = []
    for line in output.splitlines():
        m = re.match(r"^\s*(?:local)?rule (\w+):\s*$", line)  # indented: in a group
        if m:
            c = CHUNK_RULE.match(m.group(1))
            if c:
                jobs.append((c.group(1), {"seeds": f"{c.group(2)}-{c.group(3) or c.group(2)}"}))
            else:
                jobs.append((m.group(1), {}))
            continue
        m = re.match(r"^\s+wildcards: (.*)$", line)
        if m and jobs:
            jobs[-1][1].update(dict(kv.split("=", 1) for kv in m.group(1).split(", ")))
    return jobs


def study_grid(workdir: Path, *configfiles: str) -> dict:
    """What the config of a run directory asks for (merged and validated like the workflow)."""
    cfg = load(*(workdir / c for c in configfiles))
    curricula = cfg["study"]["curricula"]
    return {
        "cfg": cfg,
        "seeds": cfg["seeds"],
        "curricula": curricula,
        "tasks": cfg["study"]["tasks"],
        "configurations": configurations(cfg),
        "cases": {c: list(cfg["curricula"][c]) for c in curricula},
        "all_cases": sorted({c for cur in curricula for c in cfg["curricula"][cur]}),
        "refinements": cfg["learn"]["refinements"],
        "root": Path(cfg["results_root"]),
        "seeds_per_job": cfg["jobs"]["seeds_per_job"],
    }


def learn_rule(grid: dict, seed: int) -> str:
    """The name of the rule whose job learns ``seed``'s runs when the command line names one of
    its files: a job of that seed alone (g2p.pipeline.planning)."""
    per_job = grid["seeds_per_job"]
    chunk, seeds = next(j for j in seed_jobs(grid["seeds"], per_job, {seed}) if seed in j[1])
    return seed_job_rule("learn", chunk, seeds, per_job)


def run_dirs(workdir: Path, grid: dict):
    """(curriculum, task, Configuration, seed, path) of every run of the grid."""
    for cur in grid["curricula"]:
        for task in grid["tasks"]:
            for conf in grid["configurations"]:
                for seed in grid["seeds"]:
                    yield cur, task, conf, seed, (workdir / grid["root"] / "runs" / cur / task
                                                   / conf.name / f"seed{seed}")


# --- shared runs ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    """The quick preset, run once to completion in a temporary copy of the workflow."""
    work = copy_workflow(tmp_path_factory.mktemp("quick"))
    t0 = time.perf_counter()
    smk(work, *CORES, *QUICK, timeout=QUICK_TIMEOUT)
    print(f"quick preset: {time.perf_counter() - t0:.1f} s in {work}")
    return work


@pytest.fixture(scope="module")
def quick_grid(quick_run) -> dict:
    return study_grid(quick_run, "config/config.yaml", "config/quick.yaml")


# --- 1. the quick preset end to end --------------------------------------------------------------

def test_quick_tables_schema_and_values(quick_run, quick_grid):
    t = tables(quick_run, QUICK_ROOT)
    fwd, bwd = t["forward"], t["backward"]
    assert dict(fwd.schema) == FORWARD_SCHEMA, f"forward columns/dtypes: {fwd.schema}"
    assert list(fwd.columns) == list(FORWARD_SCHEMA), f"forward column order: {fwd.columns}"
    assert dict(bwd.schema) == BACKWARD_SCHEMA, f"backward columns/dtypes: {bwd.schema}"
    assert list(bwd.columns) == list(BACKWARD_SCHEMA), f"backward column order: {bwd.columns}"
    for name, df in (("forward", fwd), ("backward", bwd)):
        assert df.null_count().sum_horizontal().item() == 0, f"{name} has nulls"
        rmse = df["rmse_rad"]
        bad = df.filter(~rmse.is_finite() | (rmse <= 0))
        assert bad.is_empty(), f"{name}: non-finite or non-positive rmse_rad:\n{bad}"
        assert rmse.max() < math.pi, f"{name}: implausible rmse_rad {rmse.max()} rad"
        # rmse_rel = rmse_rad / the desired swing, one number for the cyclical task and box:
        swing = df.filter(pl.col("task") == "cyclical").select(
            (pl.col("rmse_rad") / pl.col("rmse_rel")).alias("s"), "task")
        spread = swing.group_by("task").agg((pl.col("s").max() - pl.col("s").min()).alias("d"))
        assert (spread["d"] < 1e-9).all(), f"{name}: rmse_rel is not rmse_rad / swing: {spread}"
    lsq = bwd["lsq_rmse_rad"]
    assert (lsq.is_finite() & (lsq > 0)).all(), "least-squares reference missing or non-finite"
    assert (bwd["lsq_rmse_rad"] != bwd["rmse_rad"]).all(), "reference equals G2P: not a fit"

    g = quick_grid
    R = g["refinements"]
    runs_per_curriculum = len(g["tasks"]) * len(g["configurations"]) * len(g["seeds"])
    # per run: stage 0 has refinements 1..R+1, every later stage 0..R+1
    n_fwd = sum(runs_per_curriculum * ((R + 1) + (len(cases) - 1) * (R + 2))
                for cases in g["cases"].values())
    n_bwd = sum(runs_per_curriculum * len(cases) for cases in g["cases"].values())
    n_stages = sum(runs_per_curriculum * len(cases) for cases in g["cases"].values())
    assert fwd.height == n_fwd, f"forward rows: {fwd.height}, expected {n_fwd}"
    assert bwd.height == n_bwd, f"backward rows: {bwd.height}, expected {n_bwd}"

    confs = {(c.feedback, c.tactile, c.ann) for c in g["configurations"]}
    for name, df in (("forward", fwd), ("backward", bwd)):
        got = set(df.select("feedback", "tactile", "ann").unique().iter_rows())
        assert got == confs, f"{name} configurations {got} != config {confs}"
        assert sorted(df["seed"].unique()) == sorted(g["seeds"]), f"{name} seeds"
        assert set(df["curriculum"].unique()) == set(g["curricula"]), f"{name} curricula"
        assert set(df["task"].unique()) == set(g["tasks"]), f"{name} tasks"

    run_key = ["curriculum", "task", "feedback", "tactile", "ann", "seed"]
    dup = fwd.filter(fwd.select(*run_key, "stage", "refinement").is_duplicated())
    assert dup.is_empty(), f"duplicated forward attempts:\n{dup}"
    stages = fwd.group_by(*run_key, "stage", "case").agg(pl.col("refinement").sort())
    for row in stages.iter_rows(named=True):
        order = g["cases"][row["curriculum"]]
        assert order[row["stage"]] == row["case"], f"stage/case mismatch: {row}"
        first = 1 if row["stage"] == 0 else 0
        assert row["refinement"] == list(range(first, R + 2)), f"refinements of {row}"
    assert stages.height == n_stages, f"{stages.height} (run, stage) groups, expected {n_stages}"

    dup = bwd.filter(bwd.select(*run_key, "case").is_duplicated())
    assert dup.is_empty(), f"duplicated backward attempts:\n{dup}"
    assert set(bwd["case"].unique()) == set(g["all_cases"])


def test_quick_anova_figures_summary(quick_run):
    res = quick_run / QUICK_ROOT
    anova = pl.read_parquet(res / "tables" / "anova.parquet")
    assert anova.height > 0, "anova table is empty"
    for kind in ("forward", "backward"):
        figs = res / "figures" / kind
        png = {p.stem for p in figs.glob("*.png")}
        svg = {p.stem for p in figs.glob("*.svg")}
        assert png, f"no PNG figures in {figs}: {sorted(os.listdir(figs))}"
        assert png == svg, f"PNG and SVG figures differ: {sorted(png ^ svg)}"
        assert all(f"_{kind}_" in n for n in png), f"{figs} holds other figures: {sorted(png)}"
        empty = [p.name for p in figs.glob("*.*g") if p.stat().st_size == 0]
        assert not empty, f"empty figure files: {empty}"
    summary = res / "summary.md"
    assert summary.is_file() and summary.stat().st_size > 0, "summary.md missing or empty"


def test_quick_provenance(quick_run):
    files = sorted((quick_run / QUICK_ROOT).rglob("*.parquet"))
    assert not (quick_run / "results" / "tables").exists(), "quick preset wrote the default root"
    assert len(files) > 10, f"too few Parquet files: {files}"
    for p in files:
        meta = read_meta(p)
        missing = PROVENANCE_KEYS - set(meta)
        assert not missing, f"{p.relative_to(quick_run)} lacks provenance keys {missing}: {meta}"
        assert isinstance(meta["packages"], dict) and "g2p" in meta["packages"], (
            f"{p.relative_to(quick_run)}: packages {meta['packages']}")
        assert meta["config_hash"], f"{p.relative_to(quick_run)}: empty config_hash"


def test_quick_run_dirs_and_logs(quick_run, quick_grid):
    g = quick_grid
    missing = []
    for cur, task, conf, seed, rdir in run_dirs(quick_run, g):
        for f in ("forward.parquet", "model.pt", "affine.npz", "backward.parquet",
                  "backward_trials.parquet"):
            if not (rdir / f).is_file():
                missing.append(rdir / f)
        expected = [f"stage{i}-{case}" for i, case in enumerate(g["cases"][cur])]
        got = sorted(p.name for p in (rdir / "stages").glob("stage*"))
        assert got == expected, f"{rdir}: stage dirs {got}, expected {expected}"
        for s in expected:
            for f in ("model.pt", "trials.parquet"):
                if not (rdir / "stages" / s / f).is_file():
                    missing.append(rdir / "stages" / s / f)
        log = quick_run / QUICK_ROOT / "logs" / "learn" / cur / task / conf.name / f"seed{seed}.log"
        if not log.is_file():
            missing.append(log)
        elif "run done" not in log.read_text():
            missing.append(f"'run done' in {log}")
        log = (quick_run / QUICK_ROOT / "logs" / "backward" / cur / task / conf.name
               / f"seed{seed}.log")
        if not log.is_file():
            missing.append(log)
    # every job Snakemake ran declared a log; each must exist (whatever rules the workflow has)
    (smk_log,) = sorted((quick_run / ".snakemake" / "log").glob("*.snakemake.log"))
    text = smk_log.read_text()
    declared = re.findall(r"^\s+log: (.+)$", text, re.M)
    n_jobs = len(re.findall(r"^(?:local)?rule (?!all:)\w+:", text, re.M))
    assert len(declared) == n_jobs, f"{n_jobs} jobs but {len(declared)} declared logs"
    for group in declared:
        missing += [quick_run / f for f in group.split(", ") if not (quick_run / f).is_file()]
    logs = quick_run / QUICK_ROOT / "logs"
    for seed in g["seeds"]:
        for c in g["all_cases"]:
            if not (logs / "babble" / c / f"seed{seed}.log").is_file():
                missing.append(logs / "babble" / c / f"seed{seed}.log")
        for c in g["curricula"]:
            if not (logs / "scaling" / c / f"seed{seed}.log").is_file():
                missing.append(logs / "scaling" / c / f"seed{seed}.log")
    for rel in ("tables/forward.log", "tables/backward.log", "report/anova.log",
                "report/forward_figures.log", "report/backward_figures.log", "report/summary.log"):
        if not (logs / rel).is_file():
            missing.append(logs / rel)
    assert not missing, "missing outputs or logs:\n" + "\n".join(map(str, missing))


def test_docs_renders_every_quick_block_from_the_quick_tree(quick_run):
    """`g2p docs` reads a tree the workflow made (the numbers are the tree's: docs/results.md's
    quick blocks are checked against a tree of this machine by `g2p docs --check`)."""
    from g2p.tools.docs import command as docs

    names = [n for n in docs.REGISTRY if n.startswith("quick.")]
    out = docs.render_all(names, docs.REGISTRY, quick_run, ROOT)
    assert not out.missing and set(out.rendered) == set(names), out.missing
    head = out.rendered["quick.headline_full"]
    assert head.startswith("_Generated by `g2p docs` from results/quick (config hash "), head
    assert "| cyclical, E2H | best |" in head and "| cyclical, E2H | worst |" in head, head
    assert re.fullmatch(r"\d+ of \d+", out.rendered["quick.claim_a_cyclical"])


# --- 2. nothing to do after a finished run -------------------------------------------------------

def test_dry_run_after_finished_run_is_empty(quick_run):
    proc = smk(quick_run, "-n", *QUICK)
    out = proc.stdout + proc.stderr
    assert "Nothing to be done" in out, f"dry run would do something\n{_describe(proc)}"
    assert not dry_run_jobs(out), f"dry run lists jobs: {dry_run_jobs(out)}"


# --- 3. one more seed reruns only that seed's jobs and the aggregation ---------------------------

def test_extra_seed_dry_run_lists_only_new_seed(quick_run, quick_grid):
    # `--config seeds=[0,1,2,3]` does not work: Snakemake parses the list items as strings
    # (YAML BaseLoader) and the schema wants integers, so the new seed list is a configfile.
    # The new seed opens a chunk of its own (seed // seeds_per_job): a seed added to an
    # existing chunk reruns that chunk's learning and backward jobs (g2p.pipeline.jobs.seed_chunks).
    g = quick_grid
    k = g["seeds_per_job"]
    new = (max(g["seeds"]) // k + 1) * k
    extra = quick_run / "config" / "test_extra_seed.yaml"
    extra.write_text(f"seeds: {[*g['seeds'], new]}\n")
    try:
        proc = smk(quick_run, "-n", *QUICK, "config/test_extra_seed.yaml")
    finally:
        extra.unlink()
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    assert jobs, f"dry run lists no jobs\n{_describe(proc)}"
    per_seed = {"babble", "scaling_babble", "learn", "backward"}
    aggregate = {"forward_table", "backward_table", "anova", "forward_figures",
                 "backward_figures", "summary", "replication", "all"}
    rules = {r for r, _ in jobs}
    assert rules == per_seed | aggregate, f"rules listed: {sorted(rules)}"
    old = [(r, w) for r, w in jobs if "seed" in w and w["seed"] != str(new)]
    assert not old, f"jobs for existing seeds listed: {old}"
    chunk = f"{new}-{new + k - 1}"
    old_chunks = [(r, w) for r, w in jobs if "seeds" in w and w["seeds"] != chunk]
    assert not old_chunks, f"jobs of existing seed chunks listed: {old_chunks}"
    no_seed = [(r, w) for r, w in jobs if r in per_seed and not {"seed", "seeds"} & set(w)]
    assert not no_seed, f"per-seed jobs without a seed or seed chunk: {no_seed}"
    counts = {r: sum(1 for j, _ in jobs if j == r) for r in rules}
    n_runs = len(g["curricula"]) * len(g["tasks"]) * len(g["configurations"])
    assert counts["babble"] == len(g["all_cases"]), counts
    assert counts["scaling_babble"] == len(g["curricula"]), counts
    assert counts["learn"] == n_runs and counts["backward"] == n_runs, counts
    assert all(counts[r] == 1 for r in aggregate), counts
    assert not (quick_run / QUICK_ROOT / "babble" / "air" / f"seed{new}.parquet").exists(), (
        "the dry run wrote outputs")


# --- 3b. asking for one run plans that run ------------------------------------------------------

def test_the_readmes_one_run_target_plans_that_seed_alone(tmp_path):
    """The README's one-run target plans the jobs of its seed only (its four babblings, its
    scaling babbling, its learning and backward jobs), not the seven runs of its chunk."""
    (line,) = [x for x in (ROOT / "README.md").read_text().splitlines() if x.endswith("# one run")]
    args = line.split("#")[0].split()[1:]  # after `snakemake`
    target = next(a for a in args if a.endswith(".parquet"))
    seed = re.search(r"/seed(\d+)/", target).group(1)
    work = copy_workflow(tmp_path / "one")
    proc = smk(work, "-n", *args)
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    counts = Counter(r for r, _ in jobs)
    assert counts == {"babble": 4, "scaling_babble": 1, "learn": 1, "backward": 1}, counts
    assert {w["seeds"] for _, w in jobs} == {f"{seed}-{seed}"}, jobs


def test_a_run_made_alone_and_in_its_chunk_are_up_to_date_for_each_other(tiny_ref, tmp_path):
    """A finished study's run asked for by its file plans nothing; made again alone, the rest of
    the study plans none of its chunk's jobs (the alone job's params and set of inputs are its
    chunk's)."""
    work = copy_run(tiny_ref, tmp_path / "alone")
    grid = study_grid(work, "config/config.yaml", "config/tiny.yaml")
    *_, seed, rdir = list(run_dirs(work, grid))[-1]
    target = str(rdir.relative_to(work) / "backward.parquet")
    proc = smk(work, "-n", target, *TINY)
    assert "Nothing to be done" in proc.stdout + proc.stderr, _describe(proc)
    proc = smk(work, *CORES, "--forcerun", learn_rule(grid, seed), *TINY, "--", target,
               timeout=TINY_TIMEOUT)
    ran = re.findall(r"^(?:local)?rule (\w+):", proc.stderr + proc.stdout, re.M)
    assert sorted(ran) == [f"backward_seed{seed}", f"learn_seed{seed}"], ran
    jobs = dry_run_jobs((p := smk(work, "-n", *TINY)).stdout + p.stderr)
    per_seed = [r for r, w in jobs if "seeds" in w]  # the tables may follow (newer inputs)
    assert not per_seed, f"the study would redo runs: {per_seed}"


# --- 4. same config and seed, same data ----------------------------------------------------------

def test_rerun_of_learn_job_is_identical(quick_run, quick_grid, tmp_path):
    work = copy_run(quick_run, tmp_path / "rerun")
    cur, task, conf, seed, rdir = next(
        r for r in run_dirs(work, quick_grid) if r[2].ann == "multi" and r[2].tactile)
    rel = rdir.relative_to(work)
    before = {f: pl.read_parquet(rdir / f) for f in
              ("forward.parquet", *(str(p.relative_to(rdir)) for p in
                                    sorted((rdir / "stages").glob("*/trials.parquet"))))}
    meta_before = read_meta(rdir / "forward.parquet")
    mtime = (rdir / "forward.parquet").stat().st_mtime_ns
    rule = learn_rule(quick_grid, seed)
    proc = smk(work, *CORES, "--forcerun", rule, *QUICK, "--", str(rel / "forward.parquet"),
               timeout=TINY_TIMEOUT)
    ran = re.findall(r"^(?:local)?rule (\w+):", proc.stderr + proc.stdout, re.M)
    assert ran == [rule], f"expected exactly the learn job of its seed to run, got {ran}"
    assert (rdir / "forward.parquet").stat().st_mtime_ns != mtime, "learn job did not rerun"
    for f, df in before.items():
        assert_frames_equal(pl.read_parquet(rdir / f), df, f"{rel / f} after rerun")
    meta = read_meta(rdir / "forward.parquet")
    assert meta["config_hash"] == meta_before["config_hash"]
    assert meta["seed"] == meta_before["seed"] == seed


# --- 5. kill and resume --------------------------------------------------------------------------

def test_kill_and_resume_matches_uninterrupted_run(tiny_ref, tmp_path):
    work = copy_workflow(tmp_path / "killed")
    grid = study_grid(work, "config/config.yaml", "config/tiny.yaml")
    learn_outputs = [r[4] / "forward.parquet" for r in run_dirs(work, grid)]
    assert len(learn_outputs) >= 3, "tiny config must have several learn jobs to kill between"
    final = work / TINY_ROOT / "tables" / "forward.parquet"
    with background_snakemake(work, tmp_path, *CORES, *TINY) as proc:
        deadline = time.monotonic() + TINY_TIMEOUT
        while not any(p.exists() for p in learn_outputs):
            assert proc.poll() is None, (
                f"snakemake ended (exit {proc.returncode}) before any learn output existed\n"
                f"{_tail((tmp_path / 'stderr').read_text())}")
            assert time.monotonic() < deadline, "no learn output before the timeout"
            time.sleep(0.05)
        done_at_kill = [p for p in learn_outputs if p.exists()]
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not final.exists(), "the run finished before it was killed; tiny config too small?"
    assert len(done_at_kill) < len(learn_outputs), "every learn job finished before the kill"

    # The SIGKILLed Snakemake left its locks (and maybe incomplete markers): the same command
    # resumes with no manual step (g2p.pipeline.runlock clears the stale locks while holding the run
    # lock; the workflow profile sets --rerun-incomplete).
    assert (work / ".snakemake" / "locks").is_dir() and any(
        (work / ".snakemake" / "locks").iterdir()), "the killed run left no Snakemake lock"
    # What a writer killed mid-write leaves behind; rewriting its file must remove it.
    stale = final.parent / f".{final.name}.killed.tmp"
    stale.parent.mkdir(parents=True, exist_ok=True)
    stale.write_bytes(b"half a file")

    smk(work, *CORES, *TINY, timeout=TINY_TIMEOUT)

    got, ref = tables(work, TINY_ROOT), tables(tiny_ref, TINY_ROOT)
    for t in TABLES:
        assert_frames_equal(got[t], ref[t], f"{t} table after kill and resume")
    leftovers = sorted(str(p.relative_to(work)) for p in (work / "results").rglob("*.tmp"))
    assert not leftovers, f"temporary files left in results/: {leftovers}"
    proc = smk(work, "-n", *TINY)
    assert "Nothing to be done" in proc.stdout + proc.stderr, _describe(proc)


def test_study_steps_equal_the_steps_tiny_simulates(tiny_ref):
    """``bench.study_steps`` (the floor's count) against the steps every job of the tiny
    preset logged having simulated, per case."""
    from g2p.tools.bench import study_steps

    s = settings_load(tiny_ref / "config" / "config.yaml", tiny_ref / "config" / "tiny.yaml")
    simulated: Counter[str] = Counter()
    logs = sorted((tiny_ref / TINY_ROOT / "logs").rglob("*.log"))
    for log in logs:
        for m in re.finditer(r"mujoco steps (\{.*\})", log.read_text()):
            simulated.update(json.loads(m.group(1)))
    assert simulated, f"no 'mujoco steps' line in {len(logs)} logs"
    assert dict(simulated) == study_steps(s)


def test_second_run_beside_a_live_one_refuses_and_the_live_one_finishes(tiny_ref, tmp_path):
    """A second run of the live run's root is refused, naming it; another preset (its own root)
    runs beside it in the same checkout."""
    work = copy_workflow(tmp_path / "live")
    holder = work / TINY_ROOT / ".g2p-run.holder"
    locks = work / ".snakemake" / "locks"
    with background_snakemake(work, tmp_path, *CORES, *TINY) as live:
        deadline = time.monotonic() + TINY_TIMEOUT
        while not (holder.exists() and locks.is_dir() and any(locks.iterdir())):
            assert live.poll() is None, f"the live run ended (exit {live.returncode}) early"
            assert time.monotonic() < deadline, "the live run never took the run lock"
            time.sleep(0.05)
        (work / "config" / "beside.yaml").write_text("results_root: results/beside\n")
        beside = smk(work, "--cores", "1", *TINY, "config/beside.yaml", "--",
                     "results/beside/babble/air/seed0.parquet", check=False)
        assert beside.returncode == 0, (
            f"another preset refused beside a live run\n{_describe(beside)}")
        assert (work / "results" / "beside" / "babble" / "air" / "seed0.parquet").is_file()
        assert live.poll() is None, "the live run finished before the other preset ran beside it"
        t0 = time.perf_counter()
        second = smk(work, *CORES, *TINY, check=False)
        elapsed = time.perf_counter() - t0
        assert live.poll() is None, "the live run finished before the second one was refused"
        text = second.stdout + second.stderr
        assert second.returncode != 0, f"a second run started beside a live one\n{text}"
        assert f"another run of {work / TINY_ROOT} is in progress" in text, text
        assert f"pid {live.pid}" in text, text
        assert elapsed < SHORT_TIMEOUT / 2, f"the refusal took {elapsed:.1f} s"
        # a dry run takes no lock: it still works beside the live run
        probe = smk(work, "-n", *TINY, check=False)
        assert probe.returncode == 0, _describe(probe)
        assert live.wait(timeout=TINY_TIMEOUT) == 0, _tail((tmp_path / "stderr").read_text())
    got, ref = tables(work, TINY_ROOT), tables(tiny_ref, TINY_ROOT)
    for t in TABLES:
        assert_frames_equal(got[t], ref[t], f"{t} table of the live run")


# --- 6. a corrupted input fails the job, naming the file -----------------------------------------

def test_corrupted_babbling_fails_learn_naming_file(tiny_ref, tmp_path):
    work = copy_run(tiny_ref, tmp_path / "corrupt")
    grid = study_grid(work, "config/config.yaml", "config/tiny.yaml")
    cur, task, conf, seed, rdir = next(run_dirs(work, grid))
    case = grid["cases"][cur][0]
    bad = TINY_ROOT / "babble" / case / f"seed{seed}.parquet"
    size = (work / bad).stat().st_size
    with open(work / bad, "r+b") as f:
        f.truncate(size // 2)
    target = rdir.relative_to(work) / "forward.parquet"
    proc = smk(work, "--cores", "1", "--forcerun", learn_rule(grid, seed), *TINY, "--", str(target),
               timeout=TINY_TIMEOUT, check=False)
    assert proc.returncode != 0, f"learn succeeded on a truncated input\n{_describe(proc)}"
    log = work / TINY_ROOT / "logs" / "learn" / cur / task / conf.name / f"seed{seed}.log"
    text = (log.read_text() if log.is_file() else "") + proc.stdout + proc.stderr
    assert str(bad) in text, f"neither the log nor stderr names {bad}\n{_describe(proc)}"
    assert str(bad) in log.read_text(), f"the job log does not name {bad}"
    assert "unreadable" in log.read_text(), f"log does not say why:\n{_tail(log.read_text())}"
    assert not (work / target).exists(), "the failed job's output was left behind"


# --- 7. config errors fail fast, naming the key --------------------------------------------------

@pytest.mark.parametrize(("extra", "cli", "key"), [
    ("babble:\n  duration_s: -1\n", None, "duration_s"),
    ("babble:\n  duraton_s: 5\n", None, "duraton_s"),
    ("study:\n  curricula: [E2H, nope]\n", None, "study.curricula"),
    (None, 'babble={"duration_s": -1}', "duration_s"),
    ("learn:\n  data: {policy: forget}\n", None, "learn.data.policy"),
    ("learn:\n  data: {policy: window}\n", None, "learn.data.window_rows"),
], ids=["negative-value", "unknown-key", "unknown-curriculum", "command-line",
        "unknown-data-policy", "window-without-its-size"])
def test_bad_config_fails_fast_naming_key(tmp_path, extra, cli, key):
    work = copy_workflow(tmp_path / "w")
    args = ["-n", *QUICK]
    if extra is not None:
        (work / "config" / "bad.yaml").write_text(extra)
        args.append("config/bad.yaml")
    if cli is not None:
        args += ["--config", cli]
    t0 = time.perf_counter()
    proc = smk(work, *args, check=False, timeout=60)
    elapsed = time.perf_counter() - t0
    assert proc.returncode != 0, f"invalid config accepted\n{_describe(proc)}"
    # With -n Snakemake logs to stdout, so look at both streams.
    out = proc.stdout + proc.stderr
    assert key in out, f"output does not name {key!r}\n{_describe(proc)}"
    # The user sees one line naming the key (g2p.config.error_line), not Snakemake's traceback.
    assert "Traceback" not in out and "File \"" not in out, f"a traceback\n{_describe(proc)}"
    lines = [ln for ln in out.splitlines() if ln.startswith("config error: key ")]
    assert len(lines) == 1 and key in lines[0], f"no one config-error line\n{_describe(proc)}"
    assert elapsed < 30, f"validation took {elapsed:.1f} s"
    assert not (work / "results").exists(), "results written despite the invalid config"


def _documented_target_then_presets() -> list[str]:
    """The README's command that runs a target of a preset: the target before --configfile."""
    for line in (ROOT / "README.md").read_text(encoding="utf-8").splitlines():
        words = line.split("#")[0].split()
        if words[:1] == ["snakemake"] and "--configfile" in words:
            i = words.index("--configfile")
            if any(not w.startswith("-") and not w.isdigit() for w in words[1:i]):
                return words[1:]
    pytest.fail("README.md shows no target of a preset (a target before --configfile)")


def test_a_target_of_a_preset_as_documented_runs_and_after_configfile_is_a_config_file(
        tmp_path):
    """Snakemake reads every word after --configfile as a config file, before the workflow
    runs (none of its code can catch it): the README says to put targets first, and that
    order dry-runs the target; the other order fails on the target as a file."""
    work = copy_workflow(tmp_path / "w")
    args = _documented_target_then_presets()
    i = args.index("--configfile")
    target = next(w for w in args[:i] if not w.startswith("-") and not w.isdigit())
    proc = smk(work, "-n", *args, check=False)
    assert proc.returncode == 0, _describe(proc)
    assert f"rule {target}:" in proc.stdout + proc.stderr, _describe(proc)
    wrong = [w for w in args if w != target] + [target]
    proc = smk(work, "-n", *wrong, check=False)
    assert proc.returncode != 0 and f"'{target}'" in proc.stdout + proc.stderr, _describe(proc)


# --- 8. lint -------------------------------------------------------------------------------------

def test_snakemake_lint_is_clean(tmp_path):
    work = copy_workflow(tmp_path / "lint")
    proc = smk(work, "--lint", check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, _describe(proc)
    assert "Lints for" not in out, f"snakemake --lint reports lints:\n{out}"


# --- 9. code-aware reruns: a library change reruns exactly the jobs that import it ---------------

@pytest.fixture(scope="module")
def code_copy(tiny_ref, tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The finished tiny run with its own copy of the library (src/, tests/) on PYTHONPATH."""
    work = copy_run(tiny_ref, tmp_path_factory.mktemp("code") / "w")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "src", work / "src", ignore=ignore)
    shutil.copytree(ROOT / "tests", work / "tests", ignore=ignore)
    env = _env()
    env["PYTHONPATH"] = str(work / "src")
    return work, env


ALL_RULES = {"audit_case", "audit", "babble", "scaling_babble", "learn", "backward",
             "forward_table", "backward_table", "anova", "forward_figures", "backward_figures",
             "summary", "replication"}


@pytest.mark.parametrize(("path", "edit", "expected"), [
    ("src/g2p/learning/controller.py", lambda s: s + "\nEXTRA_CONSTANT = 1\n",
     {"learn", "backward", "forward_table", "backward_table", "anova", "forward_figures",
      "backward_figures", "summary", "replication"}),
    # the audit job draws its posture figure with g2p.analysis.figures (its cases do not rerun)
    ("src/g2p/analysis/figures.py", lambda s: s + "\nEXTRA_CONSTANT = 1\n",
     {"forward_figures", "backward_figures", "audit"}),
    ("src/g2p/io.py", lambda s: s + "\nEXTRA_CONSTANT = 1\n", ALL_RULES),
    ("src/g2p/learning/controller.py",
     lambda s: s.replace('"""', '"""Edited docstring. ', 1), set()),
    ("src/g2p/learning/curriculum.py", lambda s: s + "\n# a comment\n", set()),
    ("tests/test_controller.py", lambda s: s + "\n\ndef test_extra():\n    assert 1\n", set()),
], ids=["controller", "figures", "io", "docstring", "comment", "test-edit"])
def test_code_change_dry_run_lists_exactly_its_jobs(code_copy, path, edit, expected):
    work, env = code_copy
    target = work / path
    original = target.read_text()
    target.write_text(edit(original))
    try:
        proc = smk(work, "-n", *TINY, env=env)
    finally:
        target.write_text(original)
    rules = {rule for rule, _ in dry_run_jobs(proc.stdout + proc.stderr)} - {"all"}
    assert rules == expected, f"{path}: dry run lists {sorted(rules)}\n{_describe(proc)}"
    if expected:
        assert "Params have changed" in proc.stdout + proc.stderr, _describe(proc)
    back = smk(work, "-n", *TINY, env=env)
    assert "Nothing to be done" in back.stdout + back.stderr, _describe(back)


def test_the_summary_prints_the_command_line_that_made_it(tiny_ref, tmp_path):
    """The command line in summary.md is the one typed (here ``--cores 1``), not rebuilt; and
    it is no rerun trigger: another command line finds the summary up to date."""
    work = copy_run(tiny_ref, tmp_path / "command")
    summary = TINY_ROOT / "summary.md"
    (work / summary).unlink()
    args = ("--cores", "1", *TINY, "--", str(summary))
    smk(work, *args, timeout=TINY_TIMEOUT)
    assert f"`{' '.join(('snakemake', *args))}`" in (work / summary).read_text()
    proc = smk(work, "-n", *CORES, *TINY)
    assert "Nothing to be done" in proc.stdout + proc.stderr, _describe(proc)


def test_provenance_records_the_jobs_code_hash(tiny_ref):
    from g2p.pipeline.codehash import script_hash

    scripts = ROOT / "workflow" / "scripts"
    runs = sorted((tiny_ref / TINY_ROOT / "runs").rglob("backward.parquet"))
    assert runs
    cases = {
        "babble.py": sorted((tiny_ref / TINY_ROOT / "babble").rglob("*.parquet")),
        "backward.py": runs,
        "learn.py": [p.with_name("forward.parquet") for p in runs],
        "concat_tables.py": [tiny_ref / TINY_ROOT / "tables" / "forward.parquet"],
        "anova.py": [tiny_ref / TINY_ROOT / "tables" / "anova.parquet"],
    }
    for script, files in cases.items():
        digest = script_hash(scripts / script).digest
        for p in files:
            assert read_meta(p)["code_hash"] == digest, f"{p}: {read_meta(p)}"
    assert f"`{script_hash(scripts / 'summary.py').digest}`" in (
        tiny_ref / TINY_ROOT / "summary.md").read_text()


# --- 10. cases outside the study change none of its jobs -------------------------------------

def test_a_case_outside_the_study_reruns_only_its_audit(tiny_ref, tmp_path):
    """Adding a case no curriculum of the study names (as the default config's weak and cut)
    lists only that case's audit (and the summary and replication, which state the config's
    hash): every
    learning, backward and table job is untouched."""
    work = copy_run(tiny_ref, tmp_path / "extra_case")
    extra = work / "config" / "test_extra_case.yaml"
    extra.write_text("cases:\n  moon: {fixed: false, floor: true, load_density: 500,"
                     " injury: {leg: lf, muscle: 0, fraction: 0.5}}\n")
    proc = smk(work, "-n", *TINY, "config/test_extra_case.yaml")
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    # the summary and the replication state the whole config's hash and the command: they are
    # rewritten from the same tables; no learning, backward or table job reruns
    assert sorted(r for r, _ in jobs) == ["all", "audit", "audit_case", "replication",
                                          "summary"], jobs
    assert [w for r, w in jobs if r == "audit_case"] == [{"case": "moon"}]


def test_a_cases_body_change_reruns_only_that_cases_jobs(tiny_ref, tmp_path):
    """A body change added to the tiny study's air case (cases.air.body) reruns air's babbling
    and audit and the curriculum's runs that walk it, not the floor's babbling nor the
    scaling babbling (on the floor): the other jobs hold air as it was."""
    work = copy_run(tiny_ref, tmp_path / "body_change")
    extra = work / "config" / "test_body_change.yaml"
    extra.write_text("cases:\n  air: {body: {legs: {rb: {thigh_damping: 0.2}}}}\n")
    proc = smk(work, "-n", *TINY, "config/test_body_change.yaml")
    jobs = dry_run_jobs(proc.stdout + proc.stderr)
    assert [w["case"] for r, w in jobs if r == "babble"] == ["air"], jobs
    assert [w for r, w in jobs if r == "audit_case"] == [{"case": "air"}], jobs
    assert "scaling_babble" not in {r for r, _ in jobs}, jobs
    assert {"learn", "backward"} <= {r for r, _ in jobs}, jobs


# --- 11. the injury study end to end ---------------------------------------------------------

INJURY_TINY = ("--configfile", "config/config.yaml", "config/injury.yaml",
               "config/injury_tiny.yaml")


@pytest.fixture(scope="module")
def injury_run(tmp_path_factory) -> Path:
    work = copy_workflow(tmp_path_factory.mktemp("injury_tiny"))
    smk(work, *CORES, *INJURY_TINY, timeout=QUICK_TIMEOUT)
    return work


def test_injury_tiny_end_to_end(injury_run):
    work = injury_run
    grid = study_grid(work, "config/config.yaml", "config/injury.yaml", "config/injury_tiny.yaml")
    root = work / grid["root"]
    n_seeds = len(grid["seeds"])
    # one configuration with both map forms: the tables have a row set for each
    forms = [c.activation for c in grid["configurations"]]
    assert forms == ["linear", "tanh"]
    n_confs = len(forms)
    fwd = pl.read_parquet(root / "tables" / "forward.parquet")
    stages = {c: fwd.filter(pl.col("curriculum") == c).select("stage", "case").unique()
              .sort("stage").rows() for c in ("injury", "injury_control")}
    assert stages["injury"] == [(0, "air"), (1, "floor"), (2, "weak"), (3, "cut")]
    assert stages["injury_control"] == [(0, "air"), (1, "floor"), (2, "floor"), (3, "floor")]
    # injury.refinements (3) from the onset on in both curricula, learn.refinements (1) before
    last = (fwd.group_by("curriculum", "stage").agg(pl.col("refinement").max())
            .sort("curriculum", "stage").rows())
    assert last == [(c, k, 2 if k < 2 else 4) for c in ("injury", "injury_control")
                    for k in range(4)]
    # the control's repeats babble anew: their own files, other data than the first floor
    first = pl.read_parquet(root / "babble" / "floor" / "seed0.parquet")
    again = pl.read_parquet(root / "babble" / "floor" / "repeat1" / "seed0.parquet")
    assert first.shape == again.shape and not first.equals(again)
    # every stage exported its map; the floor stage's was backward-tested on the same cases
    for *_, rdir in run_dirs(work, grid):
        assert len(list((rdir / "stages").glob("stage*-*/affine.npz"))) == 4
        final = pl.read_parquet(rdir / "backward.parquet")
        stage = pl.read_parquet(rdir / "backward_stage1.parquet")
        assert stage["case"].to_list() == final["case"].to_list()
        assert set(stage["stage"]) == {1} and set(stage["stage_case"]) == {"floor"}
    sb = pl.read_parquet(root / "tables" / "stage_backward.parquet")
    assert sorted(set(sb.filter(pl.col("curriculum") == "injury")["case"])) == [
        "air", "cut", "floor", "weak"]
    assert sorted(set(sb.filter(pl.col("curriculum") == "injury_control")["case"])) == [
        "air", "floor"]
    inj = root / "injury"
    rec = pl.read_parquet(inj / "recovery.parquet")
    assert rec.height == n_confs * 2 * 2 * n_seeds  # curricula x post-onset stages x seeds
    assert rec.filter(pl.col("recovered"))["refinements"].null_count() == 0
    eq = pl.read_parquet(inj / "equivalence.parquet")
    assert eq.height == n_confs * 2 * 2 and set(eq["n"]) == {n_seeds}
    assert eq["ratio"].is_finite().all()
    healthy = pl.read_parquet(inj / "healthy.parquet")
    assert sorted(healthy.select("activation", "curriculum", "case").rows()) == [
        (form, cur, case) for form in forms for cur in ("injury", "injury_control")
        for case in ("air", "floor")]
    surv = pl.read_parquet(inj / "survival.parquet")
    assert set(surv["followup"]) == {4}
    assert surv.height == n_confs * 2 * 2 * 5  # refinements 0 to 4
    assert (surv.group_by("activation", "curriculum", "stage").agg(pl.col("at_risk").first())[
        "at_risk"] == n_seeds).all()
    # the map's form is a column after ann, with both forms, in every injury table
    for name in ("recovery", "recovery_summary", "equivalence", "healthy", "survival"):
        t = pl.read_parquet(inj / f"{name}.parquet")
        assert t.columns.index("activation") == t.columns.index("ann") + 1, name
        assert sorted(set(t["activation"])) == forms, name
    for form in forms:  # each form's groups are its own seeds, not a pool of both
        assert rec.filter(pl.col("activation") == form).height == 2 * 2 * n_seeds
    assert (inj / "survival_cyclical.png").stat().st_size > 0
    summary = (inj / "summary.md").read_text()
    assert "**Verdict**" in summary and "**Verdict (injury_control)**" in summary
    assert "**Recovery (injury)**" in summary and "Brookmeyer-Crowley" in summary
    assert "`> 4`: not by refinement 4, the stage's last (the attempt after all of its 3 " \
        "refinements)" in summary
    # each form's rows: recovery and TOST (curricula x post-onset stages), healthy body
    # (curricula x healthy cases)
    for conf in ("fb1-tac0-multi", "fb1-tac0-multi-tanh"):
        assert summary.count(f"| {conf} |") == 2 * 2 + 2 * 2 + 2 * 2, conf
    assert (inj / "forward_cyclical.png").stat().st_size > 0
    # the docs' injury values (g2p docs) read this tree: every injured seed-stage of both
    # forms counted once, the ratio range that of the injured rows of equivalence.parquet
    from g2p.tools.docs.extensions import injury_ratio_range, injury_recovered
    from g2p.tools.docs.trees import Tree, TreeSpec

    spec = TreeSpec(grid["root"], ("config/config.yaml", "config/injury.yaml",
                                   "config/injury_tiny.yaml"))
    tree = Tree(spec, root, (work,))
    confs = ("fb1-tac0-multi", "fb1-tac0-multi-tanh")
    hurt = rec.filter(pl.col("curriculum") == "injury")
    assert injury_recovered(confs)([tree]) == f"{int(hurt['recovered'].sum())} of {hurt.height}"
    ratios = eq.filter(pl.col("curriculum") == "injury")["ratio"]
    assert injury_ratio_range(confs)([tree]) == f"{ratios.min():.1f}-{ratios.max():.1f}"
    # the map's form in the ANOVA, and the learnable ceiling on seed 0 only
    anova = pl.read_parquet(root / "tables" / "anova.parquet")
    assert "map_tanh_fb1-tac0-multi" in set(anova["comparison"])
    ceiling = pl.read_parquet(root / "tables" / "ceiling.parquet")
    assert set(ceiling["seed"]) == {0} and set(ceiling["activation"]) == set(forms)
    assert (ceiling["epochs"] >= 1).all() and ceiling["rmse_rad"].is_finite().all()
    assert len(list(root.glob("runs/*/*/*/seed0/ceiling.pt"))) == 2 * n_confs
    assert not list(root.glob("runs/*/*/*/seed1/ceiling.pt"))
    limits = pl.read_parquet(root / "tables" / "limits.parquet")
    assert set(limits["binds"]) <= {"form", "data"} and limits.height > 0
    assert "Which limit binds" in (root / "limits.md").read_text()
    audit = pl.read_parquet(root / "audit" / "body.parquet")
    cut = audit.filter(pl.col("case") == "cut").row(0, named=True)
    assert cut["injured_leg"] == "rb" and 0 <= cut["injured_leg_static_coverage"] <= 1
    proc = smk(work, "-n", *INJURY_TINY)
    assert not dry_run_jobs(proc.stdout + proc.stderr), "a finished injury run is not up to date"


# --- a body from an MJCF file (MyoSuite's finger) end to end --------------------------------------

FINGER_TINY = ("--configfile", "config/config.yaml", "config/myofinger.yaml",
               "config/myofinger_tiny.yaml")


def test_mjcf_finger_runs_every_stage_with_its_own_columns_and_claims(tmp_path):
    """The tiny finger preset through every stage: its records name the finger's joints and
    muscles, its ANOVA holds only the comparisons a one-limb body without touch can have, and
    the summary says why the others are untested."""
    work = copy_workflow(tmp_path / "finger")
    smk(work, *CORES, *FINGER_TINY, timeout=TINY_TIMEOUT)
    res = work / "results" / "myofinger_tiny"
    t = tables(work, Path("results") / "myofinger_tiny")
    assert t["backward"].height == 2 * 2 * 2  # seeds x configurations x cases
    assert set(t["backward"]["case"]) == {"air", "light"}
    assert set(t["anova"]["comparison"]) == {"feedback", "best_vs_worst"}
    babbling = pl.read_parquet(res / "babble" / "light" / "seed0.parquet")
    assert [c for c in babbling.columns if c.startswith("q_")] == [
        "q_IFadb", "q_IFmcp", "q_IFpip", "q_IFdip"]
    assert [c for c in babbling.columns if c.startswith("act_")] == [
        "act_extn", "act_adabR", "act_adabL", "act_mflx", "act_dflx"]
    assert not [c for c in babbling.columns if c.startswith("touch_")]
    summary = (res / "summary.md").read_text()
    assert "Claim 2 (multi beats single): untested on this body (the body has one limb" in summary
    assert "Claim 3 (tactile helps" in summary and "no touch sensors" in summary
    assert (res / "audit" / "body.parquet").is_file()
    assert sorted(p.stem for p in (res / "figures" / "backward").glob("*.png")) == [
        "cyclical_tiny_backward_best_vs_worst", "cyclical_tiny_backward_feedback"]


# --- the map's form as a factor: a nonlinear configuration beside linear ones ------------------

def test_nonlinear_twins_beside_a_finished_study_run_only_their_own_jobs(tiny_ref, tmp_path):
    """The tiny study's configurations with a tanh twin each (``config/nonlinear_tiny.yaml``'s
    study, into the tiny study's own results root): the dry run schedules the twins' learning
    and backward jobs and the analysis, never a linear run's (a nonlinear configuration beside
    them changes none of their inputs, params or code)."""
    work = copy_run(tiny_ref, tmp_path / "twins")
    extra = work / "config" / "twins.yaml"
    twins = yaml.safe_load((work / "config" / "nonlinear_tiny.yaml").read_text())
    extra.write_text(yaml.safe_dump({"study": twins["study"], "ann": twins["ann"]}))
    proc = smk(work, "-n", *TINY, "config/twins.yaml")
    jobs = dry_run_jobs(proc.stdout)
    run_jobs = {(rule, w.get("configuration")) for rule, w in jobs
                if rule in ("learn", "backward", "babble", "scaling_babble")}
    assert run_jobs == {(r, c) for r in ("learn", "backward")
                        for c in ("fb0-tac0-multi-tanh", "fb1-tac0-multi-tanh")}, run_jobs
    assert {"forward_table", "backward_table", "anova"} <= {rule for rule, _ in jobs}


# --- the data policy as a factor: window and decay twins beside keep_all runs --------------------

def test_policy_twins_run_only_their_own_jobs_and_their_numbers_rerun_only_them(tiny_ref,
                                                                                 tmp_path):
    """The tiny study's feedback configuration with a window and a decay twin: the dry run
    schedules only the twins' learning and backward jobs (the keep_all runs' params are as
    they were); once made, a changed window reruns the window twin's learning alone, not
    the decay twin's nor a keep_all run's."""
    work = copy_run(tiny_ref, tmp_path / "policies")
    study = yaml.safe_load((work / "config" / "tiny.yaml").read_text())["study"]
    fb1 = {"feedback": True, "tactile": False, "ann": "multi"}
    study["configurations"] += [{**fb1, "data": "window"}, {**fb1, "data": "decay"}]

    def overlay(name: str, window_rows: int) -> str:
        (work / "config" / name).write_text(yaml.safe_dump({
            "study": study,
            "learn": {"data": {"policy": "keep_all", "window_rows": window_rows,
                               "half_life_rows": 800.0}}}))
        return f"config/{name}"

    def run_jobs(proc: subprocess.CompletedProcess) -> set:
        return {(rule, w.get("configuration")) for rule, w in dry_run_jobs(proc.stdout)
                if rule in ("learn", "backward", "babble", "scaling_babble")}

    twins = overlay("policies.yaml", 1500)
    assert run_jobs(smk(work, "-n", *TINY, twins)) == {
        (r, c) for r in ("learn", "backward")
        for c in ("fb1-tac0-multi-window", "fb1-tac0-multi-decay")}
    smk(work, *CORES, *TINY, twins, timeout=TINY_TIMEOUT)
    backward = pl.read_parquet(work / TINY_ROOT / "tables" / "backward.parquet")
    assert set(backward["data"]) == {"keep_all", "window", "decay"}
    assert run_jobs(smk(work, "-n", *TINY, overlay("window.yaml", 1400))) == {
        ("learn", "fb1-tac0-multi-window"), ("backward", "fb1-tac0-multi-window")}
