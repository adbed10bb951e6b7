from g2p.jobs import backward_job, job_log

w = snakemake.wildcards
with job_log(snakemake.log[0]):
    backward_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, int(w.seed),
                 snakemake.input.affine, snakemake.output.errors, snakemake.output.trials,
                 code=snakemake.params.code)
