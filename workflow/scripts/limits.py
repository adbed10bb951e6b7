import datetime

from g2p.io import git_commit
from g2p.pipeline.analysis_jobs import limits_job
from g2p.pipeline.jobs import job_log

with job_log(snakemake.log[0]):
    limits_job(snakemake.input.backward, snakemake.input.ceiling, snakemake.output.table,
               snakemake.output.md, snakemake.params.best,
               {"date": datetime.date.today().isoformat(), "commit": git_commit(),
                "code_hash": snakemake.params.code}, code=snakemake.params.code)
