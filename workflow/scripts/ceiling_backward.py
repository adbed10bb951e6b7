from g2p.pipeline.jobs import ceiling_backward_job, job_log

# One run after another for the job's chunk of ceiling seeds, each logging to its own file.
w, inp, out = snakemake.wildcards, snakemake.input, snakemake.output
for i, seed in enumerate(snakemake.params.seeds):
    with job_log(snakemake.log[i]):
        ceiling_backward_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, seed,
                             inp.model[i], out.errors[i], code=snakemake.params.code)
