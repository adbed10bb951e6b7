import datetime

from g2p.io import git_commit
from g2p.pipeline.analysis_jobs import injury_summary_job
from g2p.pipeline.jobs import job_log

i = snakemake.input
with job_log(snakemake.log[0]):
    injury_summary_job(snakemake.params.cfg, i.recovery_summary, i.equivalence, i.healthy,
                       i.survival, snakemake.output[0], {"date": datetime.date.today().isoformat(),
                                             "command": str(snakemake.params.command),
                                             "commit": git_commit(),
                                             "code hash": snakemake.params.code})
