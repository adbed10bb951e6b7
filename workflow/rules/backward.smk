# Backward generalization: a frozen map of a run attempts every case of its curriculum, each
# once (Settings.backward_cases): the final map, and (stage_backward) the map a run had at the
# end of one stage, on the same targets. As for learning, one job tests a chunk of seeds in
# turn (SEED_JOBS); outputs and logs stay per run.


for CHUNK, JOB in SEED_JOBS:

    rule:
        name:
            seed_job_rule("backward", CHUNK, JOB, SEEDS_PER_JOB)
        input:
            affine=chunk_paths(f"{RUN}/affine.npz", JOB),
            # a nonlinear net has no affine map: the test runs the net of its checkpoint
            model=lambda w, seeds=JOB: (
                [p.format(**dict(w.items())) for p in chunk_paths(f"{RUN}/model.pt", seeds)]
                if is_nonlinear(w.configuration)
                else []
            ),
            **chunk_rest(
                lambda w, seed: [
                    p.format(**dict(w.items()), seed=seed)
                    for p in (
                        [f"{RUN}/affine.npz", f"{RUN}/model.pt"]
                        if is_nonlinear(w.configuration)
                        else [f"{RUN}/affine.npz"]
                    )
                ],
                CHUNK,
                JOB,
            ),
        output:
            errors=chunk_paths(f"{RUN}/backward.parquet", JOB),
            trials=chunk_paths(f"{RUN}/backward_trials.parquet", JOB),
        params:
            **seed_params(CHUNK, JOB),
            code=code("backward.py"),
            cfg=lambda w: sections(
                "body", "cases", "task", "feedback", "learn", curriculum=w.curriculum
            ),
        log:
            chunk_paths(logs("backward/{curriculum}/{task}/{configuration}/seed{seed}.log"), JOB),
        group:
            "run"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=750,  # a job of 7 seeds peaked at 412 MiB in the full study (2026-12-18)
            runtime=5 * len(JOB),
        script:
            "../scripts/backward.py"

    rule:
        name:
            seed_job_rule("stage_backward", CHUNK, JOB, SEEDS_PER_JOB)
        input:
            stages=chunk_paths(f"{RUN}/stages", JOB),
            **chunk_rest(
                lambda w, seed: [f"{RUN}/stages".format(**dict(w.items()), seed=seed)],
                CHUNK,
                JOB,
            ),
        output:
            errors=chunk_paths(f"{RUN}/backward_stage{{stage}}.parquet", JOB),
            trials=chunk_paths(f"{RUN}/backward_stage{{stage}}_trials.parquet", JOB),
        params:
            **seed_params(CHUNK, JOB),
            code=code("stage_backward.py"),
            cfg=lambda w: sections(
                "body", "cases", "task", "feedback", "learn", curriculum=w.curriculum
            ),
        log:
            chunk_paths(
                logs(
                    "backward_stage/{curriculum}/{task}/{configuration}/seed{seed}/stage{stage}.log"
                ),
                JOB,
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
            runtime=5 * len(JOB),
        script:
            "../scripts/stage_backward.py"
