from g2p.jobs import job_log, stage_backward_job

w = snakemake.wildcards
with job_log(snakemake.log[0]):
    stage_backward_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, int(w.seed),
                       int(w.stage), snakemake.input.stages, snakemake.output.errors,
                       snakemake.output.trials, code=snakemake.params.code)
