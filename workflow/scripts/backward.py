from g2p.pipeline.jobs import backward_job, job_log

# One run after another for the job's chunk of seeds, each logging to its own file.
w, inp, out = snakemake.wildcards, snakemake.input, snakemake.output
models = list(inp.model) or [None] * len(snakemake.params.seeds)  # a linear map: its export
for i, seed in enumerate(snakemake.params.seeds):
    with job_log(snakemake.log[i]):
        backward_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, seed,
                     inp.affine[i], out.errors[i], out.trials[i], code=snakemake.params.code,
                     model=models[i])
