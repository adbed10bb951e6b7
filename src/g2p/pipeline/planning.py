"""Which seeds each babbling, learning and backward job runs: its chunk, or one seed alone.

A job runs a chunk of seeds in turn (``jobs.seeds_per_job``, :func:`g2p.pipeline.jobs.seed_chunks`)
so that the process start-up is paid once per chunk. Asking for one run's file would then plan
the runs of its whole chunk; a seed whose files the command line names runs alone instead, in
jobs of its own (``learn_seed3``). Read by ``workflow/rules/common.smk`` at parse time only:
no job imports this module, so it is part of no job's code hash.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence

from g2p.pipeline.jobs import chunk_rule, seed_chunks

#: A per-seed file under a results root: a run's (``runs/.../seed3/...``), a babbling's or a
#: scaling babbling's (``babble/air/seed3.parquet``), a video's.
_SEED_PATH = re.compile(r"(?:^|/)seed(\d+)(?:/|\.parquet$)")
#: How Snakemake's head process tells its job processes (cluster and group jobs re-parse the
#: Snakefile with other arguments) which seeds it runs alone: they must define the same rules.
ALONE_ENV = "G2P_ALONE_SEEDS"


def alone_seeds(argv: Sequence[str], root: str, main_process: bool = True) -> set[int]:
    """The seeds a Snakemake command line asks for one file at a time: those of its targets
    that are one seed's files under ``root`` (a run's ``backward.parquet``). Their jobs then
    run that seed alone (:func:`seed_jobs`), so asking for one run plans that run, not its
    chunk's seven. The head process finds them and leaves them in the environment
    (``ALONE_ENV``) for its job processes, which read them from there."""
    if not main_process:
        return {int(s) for s in os.environ.get(ALONE_ENV, "").split(",") if s}
    prefix = os.path.normpath(root) + os.sep
    seeds = set()
    for arg in argv:
        path = os.path.normpath(os.path.relpath(arg) if os.path.isabs(arg) else arg)
        m = _SEED_PATH.search(path[len(prefix) - 1:]) if path.startswith(prefix) else None
        if m:
            seeds.add(int(m.group(1)))
    os.environ[ALONE_ENV] = ",".join(map(str, sorted(seeds)))
    return seeds


def seed_jobs(seeds: list[int], per_job: int, alone: set[int] = frozenset()
              ) -> list[tuple[list[int], list[int]]]:
    """(chunk, the seeds its job runs) of each babbling, learning or backward job: a chunk of
    :func:`seed_chunks` is one job, except that each seed of ``alone`` in it gets a job of its
    own and the chunk's other seeds share one."""
    jobs = []
    for chunk in seed_chunks(seeds, per_job):
        apart = [s for s in chunk if s in alone]
        rest = [s for s in chunk if s not in alone]
        if not apart or not rest and len(apart) == 1:
            jobs.append((chunk, chunk))
            continue
        jobs += [(chunk, [s]) for s in apart]
        if rest:
            jobs.append((chunk, rest))
    return jobs


def seed_job_rule(stage: str, chunk: list[int], seeds: list[int], per_job: int) -> str:
    """The rule name of the job running ``seeds`` of ``chunk``: the chunk's
    (:func:`chunk_rule`), or ``learn_seed3`` for a seed run alone."""
    if len(seeds) == 1 and seeds != chunk:
        return f"{stage}_seed{seeds[0]}"
    return chunk_rule(stage, chunk[0], per_job)
