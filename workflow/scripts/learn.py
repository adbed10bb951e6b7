from g2p.pipeline.jobs import job_log, learn_job

# One run after another for the job's chunk of seeds, each logging to its own file.
w, inp, out = snakemake.wildcards, snakemake.input, snakemake.output
seeds = snakemake.params.seeds
per_run = len(inp.babble) // len(seeds)  # one babbling per stage
# the learnable-ceiling nets of the chunk's ceiling seeds, in seed order (learn.smk)
ceiling_seeds = [s for s in seeds if s in snakemake.params.cfg.get("ceiling", {}).get("seeds", [])]
ceiling = dict(zip(ceiling_seeds, out.ceiling, strict=True))
for i, seed in enumerate(seeds):
    with job_log(snakemake.log[i]):
        learn_job(snakemake.params.cfg, w.curriculum, w.task, w.configuration, seed,
                  inp.scaling[i], list(inp.babble[i * per_run:(i + 1) * per_run]),
                  out.forward[i], out.model[i], out.affine[i], out.stages[i],
                  code=snakemake.params.code, out_ceiling=ceiling.get(seed))
