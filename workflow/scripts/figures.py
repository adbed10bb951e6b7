from g2p.jobs import figures_job, job_log

with job_log(snakemake.log[0]):
    figures_job(snakemake.input.forward, snakemake.input.backward, snakemake.input.anova,
                snakemake.output[0])
