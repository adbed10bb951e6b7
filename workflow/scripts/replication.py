import datetime

from g2p.io import git_commit
from g2p.pipeline.analysis_jobs import replication_job
from g2p.pipeline.jobs import job_log

with job_log(snakemake.log[0]):
    replication_job(snakemake.params.cfg, snakemake.input.backward, snakemake.output.table,
                    snakemake.output.md, {
                        "date": datetime.date.today().isoformat(),
                        "command": str(snakemake.params.command),
                        "config_hash": snakemake.params.config_hash,
                        "commit": git_commit(),
                    }, code=snakemake.params.code)
