# Learning: one job per run (curriculum, task, configuration, seed) walks the curriculum's
# cases in order; each stage writes its own checkpoint and trial dataset under stages/.


rule learn:
    input:
        scaling=results("scaling/{curriculum}/seed{seed}.parquet"),
        babble=lambda w: stage_babblings(w.curriculum, w.seed),
    output:
        forward=f"{RUN}/forward.parquet",
        model=f"{RUN}/model.pt",
        affine=f"{RUN}/affine.npz",
        stages=directory(f"{RUN}/stages"),
    params:
        code=code("learn.py"),
        cfg=lambda w: sections(
            "body", "cases", "task", "babble", "ann", "feedback", "learn", curriculum=w.curriculum
        ),
    log:
        logs("learn/{curriculum}/{task}/{configuration}/seed{seed}.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1500,
        runtime=10,
    script:
        "../scripts/learn.py"
