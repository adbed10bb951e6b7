# Backward generalization: a frozen map of a run attempts every case of its curriculum, each
# once (Settings.backward_cases): the final map, and (rule stage_backward) the map a run had at
# the end of one stage, on the same targets.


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


rule stage_backward:
    input:
        stages=f"{RUN}/stages",
    output:
        errors=f"{RUN}/backward_stage{{stage}}.parquet",
        trials=f"{RUN}/backward_stage{{stage}}_trials.parquet",
    params:
        code=code("stage_backward.py"),
        cfg=lambda w: sections("body", "cases", "task", "feedback", "learn", curriculum=w.curriculum),
    log:
        logs("backward_stage/{curriculum}/{task}/{configuration}/seed{seed}/stage{stage}.log"),
    wildcard_constraints:
        stage=r"\d+",
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/stage_backward.py"
