# Motor babbling: per case and seed (shared by every configuration, task and curriculum), a
# case's repetitions in a curriculum (babble_repeat: streams of their own), and the scaling
# babbling that measures the input spreads, per curriculum and seed. As for learning, one job
# babbles a chunk of seeds in turn (SEED_CHUNKS: a babbling takes about half a second, its
# process start-up about as long); outputs and logs stay per seed.


for CHUNK in SEED_CHUNKS:

    rule:
        name:
            chunk_rule("babble", CHUNK[0], SEEDS_PER_JOB)
        output:
            chunk_paths(results("babble/{case}/seed{seed}.parquet"), CHUNK),
        params:
            seeds=CHUNK,
            code=code("babble.py"),
            cfg=lambda w: sections("body", "cases", "babble"),
        log:
            chunk_paths(logs("babble/{case}/seed{seed}.log"), CHUNK),
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(CHUNK),
        script:
            "../scripts/babble.py"

    rule:
        name:
            chunk_rule("babble_repeat", CHUNK[0], SEEDS_PER_JOB)
        output:
            chunk_paths(results("babble/{case}/repeat{repeat}/seed{seed}.parquet"), CHUNK),
        params:
            seeds=CHUNK,
            code=code("babble_repeat.py"),
            cfg=lambda w: sections("body", "cases", "babble"),
        log:
            chunk_paths(logs("babble/{case}/repeat{repeat}/seed{seed}.log"), CHUNK),
        wildcard_constraints:
            repeat=r"[1-9]\d*",
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(CHUNK),
        script:
            "../scripts/babble_repeat.py"

    rule:
        name:
            chunk_rule("scaling_babble", CHUNK[0], SEEDS_PER_JOB)
        output:
            chunk_paths(results("scaling/{curriculum}/seed{seed}.parquet"), CHUNK),
        params:
            seeds=CHUNK,
            code=code("scaling_babble.py"),
            cfg=lambda w: sections("body", "cases", "babble", "learn", curriculum=w.curriculum),
        log:
            chunk_paths(logs("scaling/{curriculum}/seed{seed}.log"), CHUNK),
        group:
            "babbling"
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=2 * len(CHUNK),
        script:
            "../scripts/scaling_babble.py"
