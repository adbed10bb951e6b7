# Backward generalization: a frozen map of a run attempts every case of its curriculum, each
# once (Settings.backward_cases): the final map, and (stage_backward) the map a run had at the
# end of one stage, on the same targets. As for learning, one job tests a chunk of seeds in
# turn (SEED_CHUNKS); outputs and logs stay per run.


for CHUNK in SEED_CHUNKS:

    rule:
        name:
            chunk_rule("backward", CHUNK[0], SEEDS_PER_JOB)
        input:
            affine=chunk_paths(f"{RUN}/affine.npz", CHUNK),
            # a nonlinear net has no affine map: the test runs the net of its checkpoint
            model=lambda w, chunk=CHUNK: (
                [p.format(**dict(w.items())) for p in chunk_paths(f"{RUN}/model.pt", chunk)]
                if is_nonlinear(w.configuration)
                else []
            ),
        output:
            errors=chunk_paths(f"{RUN}/backward.parquet", CHUNK),
            trials=chunk_paths(f"{RUN}/backward_trials.parquet", CHUNK),
        params:
            seeds=CHUNK,
            code=code("backward.py"),
            cfg=lambda w: sections(
                "body", "cases", "task", "feedback", "learn", curriculum=w.curriculum
            ),
        log:
            chunk_paths(logs("backward/{curriculum}/{task}/{configuration}/seed{seed}.log"), CHUNK),
        group:
            "run"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=750,  # a job of 7 seeds peaked at 412 MiB in the full study (2026-12-18)
            runtime=5 * len(CHUNK),
        script:
            "../scripts/backward.py"

    rule:
        name:
            chunk_rule("stage_backward", CHUNK[0], SEEDS_PER_JOB)
        input:
            stages=chunk_paths(f"{RUN}/stages", CHUNK),
        output:
            errors=chunk_paths(f"{RUN}/backward_stage{{stage}}.parquet", CHUNK),
            trials=chunk_paths(f"{RUN}/backward_stage{{stage}}_trials.parquet", CHUNK),
        params:
            seeds=CHUNK,
            code=code("stage_backward.py"),
            cfg=lambda w: sections(
                "body", "cases", "task", "feedback", "learn", curriculum=w.curriculum
            ),
        log:
            chunk_paths(
                logs(
                    "backward_stage/{curriculum}/{task}/{configuration}/seed{seed}/stage{stage}.log"
                ),
                CHUNK,
            ),
        wildcard_constraints:
            stage=r"\d+",
        group:
            "run"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=750,  # as the backward rule's (not run by the default study: unmeasured)
            runtime=5 * len(CHUNK),
        script:
            "../scripts/stage_backward.py"
