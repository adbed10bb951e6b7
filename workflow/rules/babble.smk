# Motor babbling: per case and seed (shared by every configuration, task and curriculum),
# and the scaling babbling that measures the input spreads, per curriculum and seed.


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
