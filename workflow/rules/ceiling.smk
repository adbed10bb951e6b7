# The learnable-ceiling reference (g2p.learning.ceiling) of the runs of `ceiling.seeds`: the learning
# job trains it on the run's final rows (ceiling.pt, learn.smk); here its backward test, the
# table of those tests, and per cell which limit binds, the map's form or the data (g2p.analysis.limits)
# (tables/limits.parquet, limits.md). Nothing runs when `ceiling.seeds` is empty.

CEILING_TARGETS = (
    [results("tables/ceiling.parquet"), results("tables/limits.parquet"), results("limits.md")]
    if CEILING_SEEDS
    else []
)


for CHUNK, JOB in SEED_JOBS:
    CEILING_CHUNK = [s for s in CHUNK if s in CEILING_SEEDS]
    CEILING_JOB = [s for s in JOB if s in CEILING_SEEDS]
    if not CEILING_JOB:
        continue

    rule:
        name:
            seed_job_rule("ceiling_backward", CHUNK, JOB, SEEDS_PER_JOB)
        input:
            model=chunk_paths(f"{RUN}/ceiling.pt", CEILING_JOB),
            **chunk_rest(
                lambda w, seed: [f"{RUN}/ceiling.pt".format(**dict(w.items()), seed=seed)],
                CEILING_CHUNK,
                CEILING_JOB,
            ),
        output:
            errors=chunk_paths(f"{RUN}/ceiling_backward.parquet", CEILING_JOB),
        params:
            **seed_params(CEILING_CHUNK, CEILING_JOB),
            code=code("ceiling_backward.py"),
            cfg=lambda w: sections(
                "body", "cases", "task", "feedback", "learn", curriculum=w.curriculum
            ),
        log:
            chunk_paths(
                logs("ceiling_backward/{curriculum}/{task}/{configuration}/seed{seed}.log"),
                CEILING_JOB,
            ),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=750,  # as the backward rule's
            runtime=5 * len(CEILING_JOB),
        script:
            "../scripts/ceiling_backward.py"


rule ceiling_table:
    input:
        expand(
            os.path.join(RUN, "ceiling_backward.parquet"),
            curriculum=CURRICULA,
            task=TASKS,
            configuration=CONFIGURATIONS,
            seed=CEILING_SEEDS,
        ),
    output:
        results("tables/ceiling.parquet"),
    params:
        code=code("concat_tables.py"),
    log:
        logs("tables/ceiling.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/concat_tables.py"


rule limits:
    input:
        backward=results("tables/backward.parquet"),
        ceiling=results("tables/ceiling.parquet"),
    output:
        table=results("tables/limits.parquet"),
        md=report(results("limits.md"), caption="../report/limits.rst", category="Summary"),
    params:
        code=code("limits.py"),
        best=BEST_CONFIGURATIONS,
    log:
        logs("report/limits.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/limits.py"
