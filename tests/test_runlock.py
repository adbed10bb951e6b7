"""The run lock: one executing run per results root, its root's stale Snakemake locks cleared by
whoever holds it (other roots' left alone), released by the kernel however the holder dies."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from g2p.pipeline import runlock


@pytest.mark.parametrize(("argv", "expected"), [
    (["--cores", "2"], True),
    (["--cores", "2", "--configfile", "config/config.yaml", "config/tiny.yaml"], True),
    (["--profile", "profiles/slurm", "--touch"], True),
    (["-n"], False),
    (["--cores", "2", "--dry-run"], False),
    (["-pn", "--cores", "2"], False),
    (["--lint"], False),
    (["--lint=json"], False),
    (["--unlock"], False),
    (["--report", "results/report.html"], False),
    (["--list-params-changes"], False),
    (["--configfile", "n.yaml", "--cores", "2"], True),
])
def test_which_command_lines_execute(argv, expected):
    assert runlock.executes(argv) is expected


def test_second_holder_of_a_root_fails_naming_the_first(tmp_path):
    first = runlock.hold("results/tiny", tmp_path)
    try:
        with pytest.raises(runlock.RunBusyError,
                           match=f"of {tmp_path / 'results' / 'tiny'} .*pid {os.getpid()} on "):
            runlock.hold("results/tiny", tmp_path)
    finally:
        os.close(first.fd)
    os.close(runlock.hold("results/tiny", tmp_path).fd)  # released: free again


def test_locks_of_different_roots_coexist(tmp_path):
    """Two presets' roots, one nested in the other's, each held by its own run."""
    outer = runlock.hold("results", tmp_path)
    inner = runlock.hold("results/tiny", tmp_path)
    other = runlock.hold(tmp_path / "elsewhere", tmp_path)
    for lock in (outer, inner, other):
        os.close(lock.fd)


def _snakemake_lock(workdir, name: str, *files: str):
    locks = workdir / ".snakemake" / "locks"
    locks.mkdir(parents=True, exist_ok=True)
    (locks / name).write_text("".join(f"{f}\n" for f in files))
    return locks / name


def test_holding_clears_only_the_stale_snakemake_locks_of_its_root(tmp_path):
    """A killed run of results/tiny left its locks; a live run of results (the root around it)
    and one of another preset hold theirs: taking results/tiny's run lock removes its own
    dead run's locks only."""
    live_outer = runlock.hold("results", tmp_path)
    live_other = runlock.hold("results/quick", tmp_path)
    try:
        dead = [_snakemake_lock(tmp_path, "0.input.lock", "results/tiny/babble/air/seed0.parquet",
                                "assets/floor.xml"),
                _snakemake_lock(tmp_path, "0.output.lock", "results/tiny/runs/x/seed0/model.pt",
                                "results/tiny/tables/forward.parquet")]
        live = [_snakemake_lock(tmp_path, "1.output.lock", "results/tables/forward.parquet"),
                _snakemake_lock(tmp_path, "2.output.lock", "results/quick/summary.md"),
                _snakemake_lock(tmp_path, "3.input.lock", "results/quick/tables/forward.parquet",
                                "results/tiny/tables/forward.parquet")]  # reads tiny's: kept
        lock = runlock.hold("results/tiny", tmp_path)
        os.close(lock.fd)
        assert not any(p.exists() for p in dead)
        assert all(p.exists() for p in live)
    finally:
        os.close(live_outer.fd)
        os.close(live_other.fd)


def test_a_killed_holder_releases_the_lock(tmp_path):
    code = ("import sys, time\nfrom g2p.pipeline import runlock\n"
            "lock = runlock.hold(sys.argv[1])\n"
            "print('held', flush=True)\ntime.sleep(600)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(runlock.RunBusyError, match=f"pid {proc.pid} "):
            runlock.hold(tmp_path)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while True:
            try:
                lock = runlock.hold(tmp_path)
                break
            except runlock.RunBusyError:
                assert time.monotonic() < deadline, "the lock outlived its killed holder"
                time.sleep(0.05)
        os.close(lock.fd)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        proc.stdout.close()
