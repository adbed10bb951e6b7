# Statistics (one-way ANOVA per comparison and case), figures and the written summary.


rule anova:
    input:
        forward=results("tables/forward.parquet"),
        backward=results("tables/backward.parquet"),
    output:
        report(results("tables/anova.parquet"), caption="../report/anova.rst", category="ANOVA"),
    params:
        code=code("anova.py"),
        body=BODY_FACTS,
    log:
        logs("report/anova.log"),
    priority: 1
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/anova.py"


# Figures in two jobs: the forward curves need only the forward table, so they are drawn while
# the backward tests run; the backward box plots wait for the ANOVA's stars. The ANOVA and the
# backward figures end every run, one after the other: they go before any other job ready with
# them (priority), so the figures and summary that do not wait for them fill the other core.
rule forward_figures:
    input:
        forward=results("tables/forward.parquet"),
    output:
        report(
            directory(results("figures/forward")),
            patterns=["{name}.png"],
            caption="../report/figures.rst",
            category="Figures",
        ),
    params:
        code=code("forward_figures.py"),
        body=BODY_FACTS,
    log:
        logs("report/forward_figures.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1500,
        runtime=10,
    script:
        "../scripts/forward_figures.py"


rule backward_figures:
    input:
        backward=results("tables/backward.parquet"),
        anova=results("tables/anova.parquet"),
    output:
        report(
            directory(results("figures/backward")),
            patterns=["{name}.png"],
            caption="../report/figures.rst",
            category="Figures",
        ),
    params:
        code=code("backward_figures.py"),
        body=BODY_FACTS,
    log:
        logs("report/backward_figures.log"),
    priority: 1
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=1500,
        runtime=10,
    script:
        "../scripts/backward_figures.py"


rule summary:
    input:
        forward=results("tables/forward.parquet"),
        backward=results("tables/backward.parquet"),
        anova=results("tables/anova.parquet"),
    output:
        report(results("summary.md"), caption="../report/summary.rst", category="Summary"),
    params:
        code=code("summary.py"),
        body=BODY_FACTS,
        paper=config["paper"],
        config_hash=g2pcfg.config_hash(config),
        command=COMMAND,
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


# Our median per cell (95 % bootstrap interval) beside the authors' medians, with a verdict.
rule replication:
    input:
        backward=results("tables/backward.parquet"),
    output:
        table=results("tables/replication.parquet"),
        md=report(results("replication.md"), caption="../report/replication.rst",
                  category="Summary"),
    params:
        code=code("replication.py"),
        cfg=sections("paper"),
        config_hash=g2pcfg.config_hash(config),
        command=COMMAND,
    log:
        logs("report/replication.log"),
    threads: 1
    conda:
        "../envs/g2p.yaml"
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/replication.py"
