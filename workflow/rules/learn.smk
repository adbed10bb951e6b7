# Learning: a run (curriculum, task, configuration, seed) walks the curriculum's cases in
# order; each stage writes its own checkpoint and trial dataset under stages/. One job runs the
# runs of a chunk of seeds in turn (`jobs.seeds_per_job`, SEED_JOBS), in one process: the
# process start-up (torch alone about 1.4 s) is paid once per chunk, not per run. Outputs and
# logs stay per run. A run asked for by its file (README) runs alone, in a job of its own
# (`learn_seed3`) whose params equal its chunk's (seed_params).


for CHUNK, JOB in SEED_JOBS:

    rule:
        name:
            seed_job_rule("learn", CHUNK, JOB, SEEDS_PER_JOB)
        input:
            scaling=chunk_paths(results("scaling/{curriculum}/seed{seed}.parquet"), JOB),
            babble=lambda w, seeds=JOB: [
                p for seed in seeds for p in stage_babblings(w.curriculum, seed)
            ],
            **chunk_rest(
                lambda w, seed: [
                    results(f"scaling/{w.curriculum}/seed{seed}.parquet"),
                    *stage_babblings(w.curriculum, seed),
                ],
                CHUNK,
                JOB,
            ),
        output:
            forward=chunk_paths(f"{RUN}/forward.parquet", JOB),
            model=chunk_paths(f"{RUN}/model.pt", JOB),
            affine=chunk_paths(f"{RUN}/affine.npz", JOB),
            stages=[directory(p) for p in chunk_paths(f"{RUN}/stages", JOB)],
            # the learnable-ceiling reference of the chunk's ceiling seeds (g2p.learning.ceiling)
            ceiling=chunk_paths(f"{RUN}/ceiling.pt", [s for s in JOB if s in CEILING_SEEDS]),
        params:
            **seed_params(CHUNK, JOB),
            code=code("learn.py"),
            cfg=lambda w, chunk=CHUNK: {
                **sections(
                    "body",
                    "cases",
                    "task",
                    "babble",
                    "feedback",
                    "learn",
                    curriculum=w.curriculum,
                ),
                "learn": learn_section(w.configuration),  # its place in the subset kept
                "ann": ann_section(w.configuration),
                **refinement_budget(w.curriculum),
                **(
                    {"ceiling": config["ceiling"]}
                    if set(chunk) & set(CEILING_SEEDS)
                    else {}
                ),
            },
        log:
            chunk_paths(logs("learn/{curriculum}/{task}/{configuration}/seed{seed}.log"), JOB),
        group:
            "run"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1500,
            runtime=10 * len(JOB),
        script:
            "../scripts/learn.py"
