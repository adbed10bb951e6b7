import datetime

from g2p.io import git_commit
from g2p.pipeline.analysis_jobs import summary_job
from g2p.pipeline.jobs import job_log

with job_log(snakemake.log[0]):
    summary_job(snakemake.input.forward, snakemake.input.backward, snakemake.input.anova,
                snakemake.output[0], {
                    "date": datetime.date.today().isoformat(),
                    "command": str(snakemake.params.command),
                    "config_hash": snakemake.params.config_hash,
                    "code_hash": snakemake.params.code,
                    "commit": git_commit(),
                }, snakemake.params.paper["authors_median_deg"],
                snakemake.params.body)
