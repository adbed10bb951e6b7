from g2p.jobs import job_log, learn_job

w = snakemake.wildcards
with job_log(snakemake.log[0]):
    learn_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, int(w.seed),
              snakemake.input.scaling, list(snakemake.input.babble), snakemake.output.forward,
              snakemake.output.model, snakemake.output.affine, snakemake.output.stages,
              code=snakemake.params.code)
