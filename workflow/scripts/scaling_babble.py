from g2p.jobs import job_log, scaling_babble_job

with job_log(snakemake.log[0]):
    scaling_babble_job(snakemake.params.cfg, snakemake.wildcards.curriculum,
                       int(snakemake.wildcards.seed), snakemake.output[0],
                       code=snakemake.params.code)
