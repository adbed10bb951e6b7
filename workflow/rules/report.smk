# Statistics (one-way ANOVA per comparison and case), figures and the written summary.


rule anova:
    input:
        forward=results("tables/forward.parquet"),
        backward=results("tables/backward.parquet"),
    output:
        report(results("tables/anova.parquet"), caption="../report/anova.rst", category="Statistics"),
    params:
        code=code("anova.py"),
    log:
        logs("report/anova.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/anova.py"


rule figures:
    input:
        forward=results("tables/forward.parquet"),
        backward=results("tables/backward.parquet"),
        anova=results("tables/anova.parquet"),
    output:
        report(
            directory(results("figures")),
            patterns=["{name}.png"],
            caption="../report/figures.rst",
            category="Figures",
        ),
    params:
        code=code("figures.py"),
    log:
        logs("report/figures.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1500,
        runtime=10,
    script:
        "../scripts/figures.py"


rule summary:
    input:
        forward=results("tables/forward.parquet"),
        backward=results("tables/backward.parquet"),
        anova=results("tables/anova.parquet"),
    output:
        report(results("summary.md"), caption="../report/summary.rst", category="Summary"),
    params:
        code=code("summary.py"),
        paper=config["paper"],
        config_hash=g2pcfg.config_hash(config),
        command="snakemake --cores 2 --configfile "
        + " ".join(dict.fromkeys(os.path.relpath(f) for f in workflow.configfiles)),
    log:
        logs("report/summary.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/summary.py"
