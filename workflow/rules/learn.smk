# Learning: a run (curriculum, task, configuration, seed) walks the curriculum's cases in
# order; each stage writes its own checkpoint and trial dataset under stages/. One job runs the
# runs of a chunk of seeds in turn (`jobs.seeds_per_job`, SEED_CHUNKS), in one process: the
# process start-up (torch alone about 1.4 s) is paid once per chunk, not per run. Outputs and
# logs stay per run.


for CHUNK in SEED_CHUNKS:

    rule:
        name:
            chunk_rule("learn", CHUNK[0], SEEDS_PER_JOB)
        input:
            scaling=chunk_paths(results("scaling/{curriculum}/seed{seed}.parquet"), CHUNK),
            babble=lambda w, chunk=CHUNK: [
                p for seed in chunk for p in stage_babblings(w.curriculum, seed)
            ],
        output:
            forward=chunk_paths(f"{RUN}/forward.parquet", CHUNK),
            model=chunk_paths(f"{RUN}/model.pt", CHUNK),
            affine=chunk_paths(f"{RUN}/affine.npz", CHUNK),
            stages=[directory(p) for p in chunk_paths(f"{RUN}/stages", CHUNK)],
            # the learnable-ceiling reference of the chunk's ceiling seeds (g2p.learning.ceiling)
            ceiling=chunk_paths(f"{RUN}/ceiling.pt", [s for s in CHUNK if s in CEILING_SEEDS]),
        params:
            seeds=CHUNK,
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
                "ann": ann_section(w.configuration),
                **refinement_budget(w.curriculum),
                **(
                    {"ceiling": config["ceiling"]}
                    if set(chunk) & set(CEILING_SEEDS)
                    else {}
                ),
            },
        log:
            chunk_paths(logs("learn/{curriculum}/{task}/{configuration}/seed{seed}.log"), CHUNK),
        group:
            "run"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1500,
            runtime=10 * len(CHUNK),
        script:
            "../scripts/learn.py"
