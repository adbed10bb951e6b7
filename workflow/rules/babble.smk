# Motor babbling: per case and seed (shared by every configuration, task and curriculum), a
# case's repetitions in a curriculum (babble_repeat: streams of their own), and the scaling
# babbling that measures the input spreads, per curriculum and seed.


rule babble:
    output:
        results("babble/{case}/seed{seed}.parquet"),
    params:
        code=code("babble.py"),
        cfg=lambda w: sections("body", "cases", "babble"),
    log:
        logs("babble/{case}/seed{seed}.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/babble.py"


rule babble_repeat:
    output:
        results("babble/{case}/repeat{repeat}/seed{seed}.parquet"),
    params:
        code=code("babble_repeat.py"),
        cfg=lambda w: sections("body", "cases", "babble"),
    log:
        logs("babble/{case}/repeat{repeat}/seed{seed}.log"),
    wildcard_constraints:
        repeat=r"[1-9]\d*",
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/babble_repeat.py"


rule scaling_babble:
    output:
        results("scaling/{curriculum}/seed{seed}.parquet"),
    params:
        code=code("scaling_babble.py"),
        cfg=lambda w: sections("body", "cases", "babble", "learn", curriculum=w.curriculum),
    log:
        logs("scaling/{curriculum}/seed{seed}.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/scaling_babble.py"
