# The aggregated tables users load: forward learning and backward generalization.


rule forward_table:
    input:
        run_paths("forward.parquet"),
    output:
        results("tables/forward.parquet"),
    params:
        code=code("concat_tables.py"),
    log:
        logs("tables/forward.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/concat_tables.py"


rule backward_table:
    input:
        run_paths("backward.parquet"),
    output:
        results("tables/backward.parquet"),
    params:
        code=code("concat_tables.py"),
    log:
        logs("tables/backward.log"),
    priority: 1  # the serial tail: backward table, ANOVA, backward figures (report.smk)
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/concat_tables.py"
