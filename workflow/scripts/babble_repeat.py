from g2p.jobs import babble_job, job_log

w = snakemake.wildcards
with job_log(snakemake.log[0]):
    babble_job(snakemake.params.cfg, w.case, int(w.seed), snakemake.output[0], int(w.repeat),
               code=snakemake.params.code)
