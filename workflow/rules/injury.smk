# The injury study (config/injury.yaml): the backward test of the last healthy stage's
# checkpoint, and the recovery, equivalence and healthy-body tables, the attempts to recover
# as survival curves, figures and summary.
# Defined only when the config has an `injury:` section (the default study has none).

if "injury" in config:
    from g2p import settings as g2p_settings

    _s = g2p_settings.from_config({k: config[k] for k in ("injury", "curricula", "cases")})
    INJURY = g2p_settings.injury_plan(_s.injury, _s.curricula, _s.cases)
    INJURY_CURRICULA = [INJURY.curriculum, INJURY.control]
    INJURY_TARGETS = [
        results("injury/recovery.parquet"),
        results("injury/equivalence.parquet"),
        results("injury/healthy.parquet"),
        results("injury/survival.parquet"),
        results("injury/summary.md"),
        *expand(results("injury/forward_{task}.png"), task=TASKS),
        *expand(results("injury/survival_{task}.png"), task=TASKS),
    ]

    rule stage_backward_table:
        input:
            expand(
                os.path.join(RUN, f"backward_stage{INJURY.baseline_stage}.parquet"),
                curriculum=INJURY_CURRICULA,
                task=TASKS,
                configuration=CONFIGURATIONS,
                seed=SEEDS,
            ),
        output:
            results("tables/stage_backward.parquet"),
        params:
            code=code("concat_tables.py"),
        log:
            logs("tables/stage_backward.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1000,
            runtime=5,
        script:
            "../scripts/concat_tables.py"

    rule injury_tables:
        input:
            forward=results("tables/forward.parquet"),
            backward=results("tables/backward.parquet"),
            stage_backward=results("tables/stage_backward.parquet"),
        output:
            recovery=results("injury/recovery.parquet"),
            recovery_summary=results("injury/recovery_summary.parquet"),
            equivalence=results("injury/equivalence.parquet"),
            healthy=results("injury/healthy.parquet"),
        params:
            code=code("injury_tables.py"),
            cfg=lambda w: sections("cases", "curricula", "injury"),
        log:
            logs("injury/tables.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1000,
            runtime=5,
        script:
            "../scripts/injury_tables.py"

    # Kaplan-Meier per configuration and post-onset stage of the recovery times, the median
    # and its Brookmeyer-Crowley interval (g2p.analysis.injury.survival).
    rule injury_survival:
        input:
            recovery=results("injury/recovery.parquet"),
        output:
            results("injury/survival.parquet"),
        params:
            code=code("injury_survival.py"),
            cfg=lambda w: sections("cases", "curricula", "injury"),
        log:
            logs("injury/survival.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=5,
        script:
            "../scripts/injury_survival.py"

    rule injury_survival_figures:
        input:
            survival=results("injury/survival.parquet"),
        output:
            png=expand(results("injury/survival_{task}.png"), task=TASKS),
            svg=expand(results("injury/survival_{task}.svg"), task=TASKS),
        params:
            code=code("injury_survival_figures.py"),
            tasks=TASKS,
        log:
            logs("injury/survival_figures.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1500,
            runtime=10,
        script:
            "../scripts/injury_survival_figures.py"

    rule injury_figures:
        input:
            forward=results("tables/forward.parquet"),
        output:
            png=expand(results("injury/forward_{task}.png"), task=TASKS),
            svg=expand(results("injury/forward_{task}.svg"), task=TASKS),
        params:
            code=code("injury_figures.py"),
            cfg=lambda w: sections("cases", "curricula", "injury"),
            tasks=TASKS,
        log:
            logs("injury/figures.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=1500,
            runtime=10,
        script:
            "../scripts/injury_figures.py"

    rule injury_summary:
        input:
            recovery_summary=results("injury/recovery_summary.parquet"),
            equivalence=results("injury/equivalence.parquet"),
            healthy=results("injury/healthy.parquet"),
            survival=results("injury/survival.parquet"),
        output:
            results("injury/summary.md"),
        params:
            code=code("injury_summary.py"),
            cfg=lambda w: sections("cases", "curricula", "injury"),
            command=COMMAND,
        log:
            logs("injury/summary.log"),
        threads: 1
        conda:
            "../envs/g2p.yaml"
        resources:
            mem_mb=500,
            runtime=5,
        script:
            "../scripts/injury_summary.py"

else:
    INJURY_TARGETS = []
