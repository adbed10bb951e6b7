# Motor babbling: per case and seed (shared by every configuration, task and curriculum), a
# case's repetitions in a curriculum (babble_repeat: streams of their own), and the scaling
# babbling that measures the input spreads, per curriculum and seed. As for learning, one job
# babbles a chunk of seeds in turn (SEED_JOBS: a babbling takes about half a second, its
# process start-up about as long); outputs and logs stay per seed.


for CHUNK, JOB in SEED_JOBS:

    rule:
        name:
            seed_job_rule("babble", CHUNK, JOB, SEEDS_PER_JOB)
        output:
            chunk_paths(results("babble/{case}/seed{seed}.parquet"), JOB),
        params:
            **seed_params(CHUNK, JOB),
            code=code("babble.py"),
            cfg=lambda w: sections("body", "cases", "babble", case=w.case),
        log:
            chunk_paths(logs("babble/{case}/seed{seed}.log"), JOB),
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(JOB),
        script:
            "../scripts/babble.py"

    rule:
        name:
            seed_job_rule("babble_repeat", CHUNK, JOB, SEEDS_PER_JOB)
        output:
            chunk_paths(results("babble/{case}/repeat{repeat}/seed{seed}.parquet"), JOB),
        params:
            **seed_params(CHUNK, JOB),
            code=code("babble_repeat.py"),
            cfg=lambda w: sections("body", "cases", "babble", case=w.case),
        log:
            chunk_paths(logs("babble/{case}/repeat{repeat}/seed{seed}.log"), JOB),
        wildcard_constraints:
            repeat=r"[1-9]\d*",
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(JOB),
        script:
            "../scripts/babble_repeat.py"

    rule:
        name:
            seed_job_rule("scaling_babble", CHUNK, JOB, SEEDS_PER_JOB)
        output:
            chunk_paths(results("scaling/{curriculum}/seed{seed}.parquet"), JOB),
        params:
            **seed_params(CHUNK, JOB),
            code=code("scaling_babble.py"),
            cfg=lambda w: sections(
                "body",
                "cases",
                "babble",
                "learn",
                curriculum=w.curriculum,
                case=config["learn"]["scaling_case"],
            ),
        log:
            chunk_paths(logs("scaling/{curriculum}/seed{seed}.log"), JOB),
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(JOB),
        script:
            "../scripts/scaling_babble.py"
