from g2p.jobs import babble_job, job_log

with job_log(snakemake.log[0]):
    babble_job(snakemake.params.cfg, snakemake.wildcards.case, int(snakemake.wildcards.seed),
               snakemake.output[0], code=snakemake.params.code)
