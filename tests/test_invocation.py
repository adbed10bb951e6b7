"""The command line a page prints: the head process's, handed to its job processes."""

from __future__ import annotations

from g2p.pipeline.invocation import COMMAND_ENV, Command, command_line


def test_the_head_records_its_argv_and_jobs_read_it(monkeypatch):
    monkeypatch.delenv(COMMAND_ENV, raising=False)
    assert str(command_line(["/venv/bin/snakemake", "--cores", "1", "a b.parquet"])) == (
        "snakemake --cores 1 'a b.parquet'")
    job = command_line(["python", "-m", "snakemake", "--target-jobs", "x:"], main_process=False)
    assert job == Command("snakemake --cores 1 'a b.parquet'")
    assert not isinstance(job, str)  # Snakemake's params rerun trigger leaves it out
