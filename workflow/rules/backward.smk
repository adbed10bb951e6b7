# Backward generalization: the frozen final map of a run attempts every case of its curriculum.


rule backward:
    input:
        affine=f"{RUN}/affine.npz",
    output:
        errors=f"{RUN}/backward.parquet",
        trials=f"{RUN}/backward_trials.parquet",
    params:
        code=code("backward.py"),
        cfg=lambda w: sections("body", "cases", "task", "feedback", "learn", curriculum=w.curriculum),
    log:
        logs("backward/{curriculum}/{task}/{configuration}/seed{seed}.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/backward.py"
